#include "common/policy/network_proto.h"

#include <cmath>
#include <string>
#include <vector>

#include "common/errors.h"

namespace attractor {
namespace network_params {

std::string SizesText(const std::vector<int>& v) {
  std::string s = "{";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + std::to_string(v[i]);
  return s + "}";
}

void Fill(const Vector<Scalar>& p, pb::NetworkParams* msg) {
  msg->set_schema_version(kNetworkParamsSchemaVersion);
  msg->mutable_values()->Assign(p.data(), p.data() + p.size());
}

// Checks the parts common to both kinds.
void Check(const pb::NetworkParams& msg, const std::string& kind, Eigen::Index num_params) {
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

void Copy(const pb::NetworkParams& msg, Vector<Scalar>* p) {
  for (int i = 0; i < msg.values_size(); ++i) (*p)(i) = msg.values(i);
}

}  // namespace network_params

using network_params::Check;
using network_params::Copy;
using network_params::Fill;
using network_params::SizesText;

pb::NetworkParams ToProto(const Mlp& net) {
  pb::NetworkParams msg;
  msg.set_kind("mlp");
  for (int s : net.sizes()) msg.add_layer_sizes(s);
  msg.set_output_activation(ActivationName(net.output_activation()));
  Fill(net.params(), &msg);
  return msg;
}

void FromProto(const pb::NetworkParams& msg, Mlp* net) {
  // Shapes first: a size mismatch is reported as such, not as a value count.
  const std::vector<int> sizes(msg.layer_sizes().begin(), msg.layer_sizes().end());
  if (msg.kind() == "mlp" && sizes != net->sizes())
    throw InputError("network params: layer sizes " + SizesText(sizes) + ", the network has " +
                     SizesText(net->sizes()));
  Check(msg, "mlp", net->num_params());
  if (msg.output_activation() != ActivationName(net->output_activation()))
    throw InputError("network params: output activation '" + msg.output_activation() +
                     "', the network has '" + ActivationName(net->output_activation()) + "'");
  Copy(msg, &net->params());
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

}  // namespace attractor
