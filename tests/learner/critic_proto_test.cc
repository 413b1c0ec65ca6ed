#include "learner/critic_proto.h"

#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "common/errors.h"
#include "testing/expect_refused.h"

namespace attractor::learner {
namespace {

using attractor::testing::ExpectRefused;

TEST(CriticProto, RoundTripIsExact) {
  Critic a;
  a.Init(2);
  pb::NetworkParams msg;
  ASSERT_TRUE(msg.ParseFromString(ToProto(a).SerializeAsString()));
  EXPECT_EQ(msg.kind(), "critic");
  EXPECT_EQ(msg.action_dim(), 1u);
  Critic b;
  FromProto(msg, &b);
  EXPECT_EQ(a.params(), b.params());
}

TEST(CriticProto, RefusesMismatches) {
  Critic net;
  net.Init(1);
  const pb::NetworkParams good = ToProto(net);
  {
    Critic other(3, 1, 64, 64);
    ExpectRefused(good, &other, "critic layer sizes");
  }
  {
    Critic other(3, 2, 128, 128);
    ExpectRefused(good, &other, "action_dim 1");
  }
  Mlp actor({3, 128, 128, 1}, Activation::kTanh);
  ExpectRefused(good, &actor, "kind 'critic', expected 'mlp'");
  pb::NetworkParams m = good;
  m.set_values(5, -std::numeric_limits<float>::infinity());
  ExpectRefused(m, &net, "value 5 is not finite");
}

}  // namespace
}  // namespace attractor::learner
