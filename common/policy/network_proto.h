// Network parameters to and from the protobuf schema (attractor.pb.NetworkParams,
// idl/attractor.proto). Values are float32 (the learner's Scalar).
// Loading checks the message against the network it is loaded into and throws
// attractor::InputError, naming what differs, on a wrong kind, schema version,
// shape, activation or value count, or on a non-finite value; the network is
// unchanged when it throws. Thread safety: as the networks'.
#pragma once

#include <string>
#include <vector>

#include "attractor.pb.h"
#include "common/policy/mlp.h"

namespace attractor {

inline constexpr uint32_t kNetworkParamsSchemaVersion = 1;

pb::NetworkParams ToProto(const Mlp& net);
void FromProto(const pb::NetworkParams& msg, Mlp* net);
// An MLP of the message's shape with its values (kind "mlp"; at most 16
// layers of at most 4096 units, so a hostile sample cannot exhaust memory).
Mlp MlpFromProto(const pb::NetworkParams& msg);

// The parts every network kind shares (the learner's critic uses them too).
namespace network_params {
// "{a,b,c}"
std::string SizesText(const std::vector<int>& sizes);
// Sets the schema version and the values.
void Fill(const Vector<Scalar>& params, pb::NetworkParams* msg);
// Checks kind, schema version, value count and that every value is finite.
void Check(const pb::NetworkParams& msg, const std::string& kind, Eigen::Index num_params);
// Copies the values (Check first).
void Copy(const pb::NetworkParams& msg, Vector<Scalar>* params);
}  // namespace network_params

}  // namespace attractor
