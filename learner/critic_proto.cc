#include "learner/critic_proto.h"

#include <string>
#include <vector>

#include "common/errors.h"

namespace attractor::learner {

pb::NetworkParams ToProto(const Critic& net) {
  pb::NetworkParams msg;
  msg.set_kind("critic");
  for (int s : {net.state_dim(), net.hidden1(), net.hidden2(), 1}) msg.add_layer_sizes(s);
  msg.set_action_dim(net.action_dim());
  msg.set_output_activation("identity");
  network_params::Fill(net.params(), &msg);
  return msg;
}

void FromProto(const pb::NetworkParams& msg, Critic* net) {
  const std::vector<int> expected{net->state_dim(), net->hidden1(), net->hidden2(), 1};
  const std::vector<int> sizes(msg.layer_sizes().begin(), msg.layer_sizes().end());
  if (msg.kind() == "critic" && sizes != expected)
    throw InputError("network params: critic layer sizes " + network_params::SizesText(sizes) +
                     ", the network has " + network_params::SizesText(expected));
  if (msg.kind() == "critic" && static_cast<int>(msg.action_dim()) != net->action_dim())
    throw InputError("network params: critic action_dim " + std::to_string(msg.action_dim()) +
                     ", the network has " + std::to_string(net->action_dim()));
  network_params::Check(msg, "critic", net->num_params());
  network_params::Copy(msg, &net->params());
}

}  // namespace attractor::learner
