#include "learner/network_proto.h"

#include <cmath>
#include <string>
#include <vector>

#include "common/errors.h"

namespace attractor::learner {
namespace {

std::string Join(const std::vector<int>& v) {
  std::string s = "{";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + std::to_string(v[i]);
  return s + "}";
}

void FillValues(const Vector<Scalar>& p, pb::NetworkParams* msg) {
  msg->set_schema_version(kNetworkParamsSchemaVersion);
  msg->mutable_values()->Assign(p.data(), p.data() + p.size());
}

// Checks the parts common to both kinds.
void CheckCommon(const pb::NetworkParams& msg, const std::string& kind, Eigen::Index num_params) {
  if (msg.kind() != kind)
    throw InputError("network params: kind '" + msg.kind() + "', expected '" + kind + "'");
  if (msg.schema_version() != kNetworkParamsSchemaVersion)
    throw InputError("network params: schema version " + std::to_string(msg.schema_version()) +
                     ", expected " + std::to_string(kNetworkParamsSchemaVersion));
  if (msg.values_size() != num_params)
    throw InputError("network params: " + std::to_string(msg.values_size()) +
                     " values, the network has " + std::to_string(num_params));
  for (int i = 0; i < msg.values_size(); ++i)
    if (!std::isfinite(msg.values(i)))
      throw InputError("network params: value " + std::to_string(i) + " is not finite");
}

void CopyValues(const pb::NetworkParams& msg, Vector<Scalar>* p) {
  for (int i = 0; i < msg.values_size(); ++i) (*p)(i) = msg.values(i);
}

}  // namespace

pb::NetworkParams ToProto(const Mlp& net) {
  pb::NetworkParams msg;
  msg.set_kind("mlp");
  for (int s : net.sizes()) msg.add_layer_sizes(s);
  msg.set_output_activation(ActivationName(net.output_activation()));
  FillValues(net.params(), &msg);
  return msg;
}

pb::NetworkParams ToProto(const Critic& net) {
  pb::NetworkParams msg;
  msg.set_kind("critic");
  for (int s : {net.state_dim(), net.hidden1(), net.hidden2(), 1}) msg.add_layer_sizes(s);
  msg.set_action_dim(net.action_dim());
  msg.set_output_activation("identity");
  FillValues(net.params(), &msg);
  return msg;
}

void FromProto(const pb::NetworkParams& msg, Mlp* net) {
  // Shapes first: a size mismatch is reported as such, not as a value count.
  const std::vector<int> sizes(msg.layer_sizes().begin(), msg.layer_sizes().end());
  if (msg.kind() == "mlp" && sizes != net->sizes())
    throw InputError("network params: layer sizes " + Join(sizes) + ", the network has " +
                     Join(net->sizes()));
  CheckCommon(msg, "mlp", net->num_params());
  if (msg.output_activation() != ActivationName(net->output_activation()))
    throw InputError("network params: output activation '" + msg.output_activation() +
                     "', the network has '" + ActivationName(net->output_activation()) + "'");
  CopyValues(msg, &net->params());
}

void FromProto(const pb::NetworkParams& msg, Critic* net) {
  const std::vector<int> expected{net->state_dim(), net->hidden1(), net->hidden2(), 1};
  const std::vector<int> sizes(msg.layer_sizes().begin(), msg.layer_sizes().end());
  if (msg.kind() == "critic" && sizes != expected)
    throw InputError("network params: critic layer sizes " + Join(sizes) + ", the network has " +
                     Join(expected));
  if (msg.kind() == "critic" && static_cast<int>(msg.action_dim()) != net->action_dim())
    throw InputError("network params: critic action_dim " + std::to_string(msg.action_dim()) +
                     ", the network has " + std::to_string(net->action_dim()));
  CheckCommon(msg, "critic", net->num_params());
  CopyValues(msg, &net->params());
}

Mlp MlpFromProto(const pb::NetworkParams& msg) {
  if (msg.kind() != "mlp")
    throw InputError("network params: kind '" + msg.kind() + "', expected 'mlp'");
  if (msg.layer_sizes_size() < 2 || msg.layer_sizes_size() > 16)
    throw InputError("network params: " + std::to_string(msg.layer_sizes_size()) +
                     " layer sizes, expected 2..16");
  std::vector<int> sizes;
  for (uint32_t n : msg.layer_sizes()) {
    if (n < 1 || n > 4096)
      throw InputError("network params: layer size " + std::to_string(n) + " not in 1..4096");
    sizes.push_back(static_cast<int>(n));
  }
  Mlp net(sizes, ParseActivation(msg.output_activation()));
  FromProto(msg, &net);
  return net;
}

}  // namespace attractor::learner
