// The DDPG critic's parameters to and from the protobuf schema
// (pb::NetworkParams kind "critic"), with the checks of
// common/policy/network_proto.h: loading throws InputError naming what
// differs and leaves the network unchanged.
#pragma once

#include "attractor.pb.h"
#include "common/policy/network_proto.h"
#include "learner/critic.h"

namespace attractor::learner {

pb::NetworkParams ToProto(const Critic& net);
void FromProto(const pb::NetworkParams& msg, Critic* net);

}  // namespace attractor::learner
