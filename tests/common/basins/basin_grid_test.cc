#include "common/basins/basin_grid.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "common/errors.h"
#include "common/systems.h"

namespace attractor {
namespace {

TEST(BasinGrid, DefaultIsThePapersGrid) {
  auto sys = MakeSystem("duffing");
  const GridSpec g = MakeGrid(*sys, 50);
  ASSERT_EQ(g.sizes.size(), 3u);
  EXPECT_EQ(GridPoints(g), 125000u);
  EXPECT_DOUBLE_EQ(GridCoordinate(g, 0, 0), -10.0);
  EXPECT_DOUBLE_EQ(GridCoordinate(g, 0, 49), 10.0);
  EXPECT_DOUBLE_EQ(GridCoordinate(g, 1, 49), 15.0);
  // The phase wraps: points at 2 pi k / N, never at 2 pi.
  EXPECT_DOUBLE_EQ(GridCoordinate(g, 2, 0), 0.0);
  EXPECT_DOUBLE_EQ(GridCoordinate(g, 2, 25), M_PI);
  EXPECT_LT(GridCoordinate(g, 2, 49), 2 * M_PI - 0.1);
  EXPECT_NO_THROW(Validate(g, *sys));
}

TEST(BasinGrid, LastAxisFastest) {
  auto sys = MakeSystem("duffing");
  const GridSpec g = MakeGrid(*sys, 4);
  double obs[3];
  GridPoint(g, 1 * 16 + 2 * 4 + 3, obs);
  EXPECT_DOUBLE_EQ(obs[0], GridCoordinate(g, 0, 1));
  EXPECT_DOUBLE_EQ(obs[1], GridCoordinate(g, 1, 2));
  EXPECT_DOUBLE_EQ(obs[2], GridCoordinate(g, 2, 3));
}

TEST(BasinGrid, RefusesBadSizes) {
  auto sys = MakeSystem("duffing");
  EXPECT_THROW(Validate(MakeGrid(*sys, 1), *sys), InputError);
  GridSpec g = MakeGrid(*sys, 10);
  g.sizes.pop_back();
  EXPECT_THROW(Validate(g, *sys), InputError);
  try {
    Validate(MakeGrid(*sys, 1000), *sys);
    FAIL() << "1000^3 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("GiB"), std::string::npos) << e.what();
  }
}

TEST(BasinGrid, ProtoRoundTrip) {
  auto sys = MakeSystem("duffing");
  GridSpec g = MakeGrid(*sys, 7);
  g.sizes[1] = 9;
  g.domain[0].lo = -3;
  const GridSpec back = GridFromProto(ToProto(g));
  EXPECT_EQ(back.sizes, g.sizes);
  ASSERT_EQ(back.domain.size(), 3u);
  EXPECT_EQ(back.domain[0].lo, -3);
  EXPECT_TRUE(back.domain[2].periodic);
}

class Labeling : public ::testing::Test {
 protected:
  void SetUp() override {
    sys_ = MakeSystem("duffing");
    set_ = DiscoverAttractors(sys_);
    grid_ = MakeGrid(*sys_, 12);
    options_.chunk = 64;  // 27 chunks
  }
  std::vector<int8_t> Fresh() const { return std::vector<int8_t>(GridPoints(grid_), kNotLabeled); }

  SystemPtr sys_;
  AttractorSet set_;
  GridSpec grid_;
  LabelingOptions options_;
};

TEST_F(Labeling, InterruptedAndResumedEqualsUninterrupted) {
  std::vector<int8_t> whole = Fresh();
  ASSERT_TRUE(LabelGrid(sys_, set_, grid_, options_, whole));
  for (int8_t l : whole) EXPECT_NE(l, kNotLabeled);

  std::vector<int8_t> parts = Fresh();
  LabelingOptions o = options_;
  o.max_chunks = 5;
  EXPECT_FALSE(LabelGrid(sys_, set_, grid_, o, parts));
  EXPECT_EQ(std::count(parts.begin(), parts.end(), kNotLabeled),
            static_cast<long>(GridPoints(grid_) - 5 * 64));
  o.max_chunks = 7;
  o.threads = 1;
  EXPECT_FALSE(LabelGrid(sys_, set_, grid_, o, parts));
  o.max_chunks = -1;
  o.threads = 2;
  EXPECT_TRUE(LabelGrid(sys_, set_, grid_, o, parts));
  EXPECT_EQ(parts, whole);
}

TEST_F(Labeling, StopFlagStopsBetweenChunks) {
  std::atomic<bool> stop{true};
  options_.stop = &stop;
  std::vector<int8_t> labels = Fresh();
  EXPECT_FALSE(LabelGrid(sys_, set_, grid_, options_, labels));
  EXPECT_EQ(std::count(labels.begin(), labels.end(), kNotLabeled),
            static_cast<long>(labels.size()));
}

TEST_F(Labeling, ReportsProgressAndSaves) {
  options_.progress_every = 1e-6;
  options_.save_every = 1e-6;
  uint64_t last_done = 0, saves = 0;
  options_.on_progress = [&](const LabelingProgress& p) {
    EXPECT_GE(p.done, last_done);
    EXPECT_EQ(p.total, GridPoints(grid_));
    last_done = p.done;
  };
  options_.on_save = [&](std::span<const int8_t> s) {
    EXPECT_EQ(s.size(), GridPoints(grid_));
    ++saves;
  };
  std::vector<int8_t> labels = Fresh();
  EXPECT_TRUE(LabelGrid(sys_, set_, grid_, options_, labels));
  EXPECT_EQ(last_done, GridPoints(grid_));
  EXPECT_GT(saves, 0u);
}

TEST_F(Labeling, CallbackErrorIsRethrown) {
  options_.save_every = 1e-6;
  options_.on_save = [](std::span<const int8_t>) { throw InputError("disk full"); };
  std::vector<int8_t> labels = Fresh();
  EXPECT_THROW(LabelGrid(sys_, set_, grid_, options_, labels), InputError);
}

}  // namespace
}  // namespace attractor
