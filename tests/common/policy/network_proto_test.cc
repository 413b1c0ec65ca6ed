#include "common/policy/network_proto.h"

#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "common/errors.h"
#include "testing/expect_refused.h"

namespace attractor {
namespace {

using attractor::testing::ExpectRefused;

TEST(NetworkProto, MlpRoundTripIsExact) {
  Mlp a({3, 128, 128, 1}, Activation::kTanh);
  a.Init(1);
  pb::NetworkParams msg;
  ASSERT_TRUE(msg.ParseFromString(ToProto(a).SerializeAsString()));
  EXPECT_EQ(msg.kind(), "mlp");
  EXPECT_EQ(msg.output_activation(), "tanh");
  EXPECT_EQ(msg.schema_version(), kNetworkParamsSchemaVersion);
  Mlp b({3, 128, 128, 1}, Activation::kTanh);
  FromProto(msg, &b);
  EXPECT_EQ(a.params(), b.params());
}

TEST(NetworkProto, MlpRefusesMismatches) {
  Mlp net({3, 64, 64, 1}, Activation::kTanh);
  net.Init(1);
  const pb::NetworkParams good = ToProto(net);
  {
    Mlp other({3, 128, 128, 1}, Activation::kTanh);
    ExpectRefused(good, &other, "layer sizes {3,64,64,1}, the network has {3,128,128,1}");
  }
  {
    Mlp other({3, 64, 64, 1}, Activation::kIdentity);
    ExpectRefused(good, &other, "output activation 'tanh'");
  }
  pb::NetworkParams m = good;
  m.set_kind("critic");
  ExpectRefused(m, &net, "kind 'critic', expected 'mlp'");
  m = good;
  m.set_schema_version(2);
  ExpectRefused(m, &net, "schema version 2");
  m = good;
  m.mutable_values()->RemoveLast();
  ExpectRefused(m, &net, "values, the network has");
  m = good;
  m.set_values(17, std::numeric_limits<float>::quiet_NaN());
  ExpectRefused(m, &net, "value 17 is not finite");
  m = good;
  m.set_values(0, std::numeric_limits<float>::infinity());
  ExpectRefused(m, &net, "value 0 is not finite");
}

// Actors build their policy network from the snapshot alone.
TEST(NetworkProto, MlpFromProtoTakesTheMessageShape) {
  Mlp a({3, 64, 64, 1}, Activation::kTanh);
  a.Init(2);
  const Mlp b = MlpFromProto(ToProto(a));
  EXPECT_EQ(b.sizes(), a.sizes());
  EXPECT_EQ(b.output_activation(), Activation::kTanh);
  EXPECT_EQ(b.params(), a.params());
  pb::NetworkParams huge = ToProto(a);
  huge.set_layer_sizes(1, 1u << 20);
  EXPECT_THROW(MlpFromProto(huge), InputError);
  pb::NetworkParams critic = ToProto(a);
  critic.set_kind("critic");
  EXPECT_THROW(MlpFromProto(critic), InputError);
}

}  // namespace
}  // namespace attractor
