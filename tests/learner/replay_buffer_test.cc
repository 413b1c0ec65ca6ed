#include "learner/replay_buffer.h"

#include <gtest/gtest.h>

namespace attractor::learner {
namespace {

TEST(ReplayBuffer, KeepsTheNewestAndSamplesOnlyThem) {
  ReplayBuffer b(2, 3);
  for (int i = 0; i < 5; ++i) {
    const Scalar s[2] = {Scalar(i), Scalar(-i)}, s2[2] = {Scalar(i + 1), 0};
    b.Add(s, Scalar(0.1 * i), Scalar(i), s2, i == 4);
  }
  EXPECT_EQ(b.size(), 3);
  EXPECT_EQ(b.added(), 5);
  Rng rng(1);
  TransitionBatch batch;
  b.Sample(200, &rng, &batch);
  ASSERT_EQ(batch.s.cols(), 200);
  bool seen[5] = {};
  for (int i = 0; i < 200; ++i) {
    const int k = static_cast<int>(batch.s(0, i));
    ASSERT_GE(k, 2);  // 0 and 1 were overwritten
    seen[k] = true;
    EXPECT_EQ(batch.r(0, i), Scalar(k));
    EXPECT_EQ(batch.s2(0, i), Scalar(k + 1));
    EXPECT_EQ(batch.done(0, i), k == 4 ? 1 : 0);
  }
  EXPECT_TRUE(seen[2] && seen[3] && seen[4]);
}

TEST(ReplayBuffer, RowsRestoreTheSameBuffer) {
  ReplayBuffer a(3, 4), b(3, 4);
  for (int i = 0; i < 6; ++i) {
    const Scalar s[3] = {Scalar(i), 1, 2}, s2[3] = {3, 4, Scalar(i)};
    a.Add(s, 0.5, Scalar(-i), s2, false);
  }
  b.Restore(a.Rows(), a.added());
  EXPECT_EQ(b.Rows(), a.Rows());
  EXPECT_EQ(b.size(), 4);
  EXPECT_EQ(a.Rows()[0], Scalar(2));  // oldest first
  EXPECT_THROW(b.Restore(std::vector<Scalar>(5), 1), std::invalid_argument);
  ReplayBuffer empty(3, 4);
  Rng rng(1);
  TransitionBatch batch;
  EXPECT_THROW(empty.Sample(1, &rng, &batch), std::logic_error);
}

}  // namespace
}  // namespace attractor::learner
