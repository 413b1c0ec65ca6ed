// Network parameters to and from the protobuf schema (attractor.pb.NetworkParams,
// idl/attractor.proto). Values are float32 (the learner's Scalar).
// Loading checks the message against the network it is loaded into and throws
// attractor::InputError, naming what differs, on a wrong kind, schema version,
// shape, activation or value count, or on a non-finite value; the network is
// unchanged when it throws. Thread safety: as the networks'.
#pragma once

#include "attractor.pb.h"
#include "learner/critic.h"
#include "learner/mlp.h"

namespace attractor::learner {

inline constexpr uint32_t kNetworkParamsSchemaVersion = 1;

pb::NetworkParams ToProto(const Mlp& net);
pb::NetworkParams ToProto(const Critic& net);
void FromProto(const pb::NetworkParams& msg, Mlp* net);
// An MLP of the message's shape with its values (kind "mlp"; at most 16
// layers of at most 4096 units, so a hostile sample cannot exhaust memory).
Mlp MlpFromProto(const pb::NetworkParams& msg);
void FromProto(const pb::NetworkParams& msg, Critic* net);

}  // namespace attractor::learner
