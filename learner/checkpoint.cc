#include "learner/checkpoint.h"

#include <optional>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/proto_convert.h"
#include "learner/critic_proto.h"

namespace attractor::learner {
namespace {

pb::AdamState ToProto(const Adam& a) {
  pb::AdamState s;
  s.mutable_m()->Add(a.m().data(), a.m().data() + a.m().size());
  s.mutable_v()->Add(a.v().data(), a.v().data() + a.v().size());
  s.set_step(a.step());
  return s;
}

void FromProto(const pb::AdamState& s, Adam* a, const char* which) {
  if (s.m_size() != a->m().size() || s.v_size() != a->v().size())
    throw InputError(std::string("checkpoint ") + which + " optimizer has " +
                     std::to_string(s.m_size()) + " parameters, the network " +
                     std::to_string(a->m().size()));
  Vector<Scalar> m = Eigen::Map<const Vector<Scalar>>(s.m().data(), s.m_size());
  Vector<Scalar> v = Eigen::Map<const Vector<Scalar>>(s.v().data(), s.v_size());
  a->SetState(m, v, s.step());
}

pb::Checkpoint Base(const std::string& algorithm, const pb::SystemSpec& system,
                    const RunPosition& at, Rng& rng) {
  pb::Checkpoint c;
  c.set_schema_version(kCheckpointSchema);
  c.set_algorithm(algorithm);
  *c.mutable_system() = system;
  c.set_stage(at.stage);
  c.set_episode(at.episode);
  c.set_env_steps(at.env_steps);
  c.set_incarnation(at.incarnation);
  for (uint64_t w : rng.State()) c.add_rng_state(w);
  return c;
}

RunPosition Position(const pb::Checkpoint& c, Rng& rng) {
  if (c.rng_state_size() != 4) throw InputError("checkpoint RNG state is not 4 words");
  rng.SetState({c.rng_state(0), c.rng_state(1), c.rng_state(2), c.rng_state(3)});
  return {c.stage(), c.episode(), c.env_steps(), c.incarnation()};
}

void CheckAlgorithm(const pb::Checkpoint& c, const std::string& algorithm) {
  if (c.algorithm() != algorithm)
    throw InputError("checkpoint is of algorithm '" + c.algorithm() + "', this run is '" +
                     algorithm + "'");
}

}  // namespace

pb::Checkpoint MakeCheckpoint(CemLearner& cem, const pb::SystemSpec& system,
                              const RunPosition& at) {
  pb::Checkpoint c = Base("cem", system, at, cem.rng());
  c.set_policy_version(cem.version());
  *c.mutable_actor() = ToProto(cem.policy());
  *c.mutable_actor_optimizer() = ToProto(cem.optimizer());
  c.set_stale(cem.stale());
  c.set_rejected(cem.rejected());
  return c;
}

pb::Checkpoint MakeCheckpoint(DdpgLearner& d, const pb::SystemSpec& system, const RunPosition& at) {
  pb::Checkpoint c = Base("ddpg", system, at, d.rng());
  Ddpg& n = d.ddpg();
  c.set_policy_version(d.version());
  *c.mutable_actor() = ToProto(n.actor());
  *c.mutable_critic() = ToProto(n.critic());
  *c.mutable_target_actor() = ToProto(n.target_actor());
  *c.mutable_target_critic() = ToProto(n.target_critic());
  *c.mutable_actor_optimizer() = ToProto(n.actor_optimizer());
  *c.mutable_critic_optimizer() = ToProto(n.critic_optimizer());
  const std::vector<Scalar> rows = d.replay().Rows();
  c.mutable_replay_rows()->Add(rows.begin(), rows.end());
  c.set_replay_row_size(d.replay().row_size());
  c.set_replay_added(d.replay().added());
  c.set_rejected(d.rejected());
  c.set_refused_updates(d.refused_updates());
  return c;
}

RunPosition Restore(const pb::Checkpoint& c, CemLearner* cem) {
  CheckAlgorithm(c, "cem");
  FromProto(c.actor(), &cem->mutable_policy());
  FromProto(c.actor_optimizer(), &cem->optimizer(), "policy");
  cem->SetCounters(c.policy_version(), c.stale(), c.rejected());
  return Position(c, cem->rng());
}

RunPosition Restore(const pb::Checkpoint& c, DdpgLearner* d) {
  CheckAlgorithm(c, "ddpg");
  Ddpg& n = d->ddpg();
  FromProto(c.actor(), &n.actor());
  FromProto(c.critic(), &n.critic());
  FromProto(c.target_actor(), &n.target_actor());
  FromProto(c.target_critic(), &n.target_critic());
  FromProto(c.actor_optimizer(), &n.actor_optimizer(), "actor");
  FromProto(c.critic_optimizer(), &n.critic_optimizer(), "critic");
  if (c.replay_row_size() != static_cast<uint32_t>(d->replay().row_size()))
    throw InputError("checkpoint replay rows have " + std::to_string(c.replay_row_size()) +
                     " values, this learner's " + std::to_string(d->replay().row_size()));
  try {
    d->replay().Restore(std::vector<Scalar>(c.replay_rows().begin(), c.replay_rows().end()),
                        c.replay_added());
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("checkpoint replay buffer: ") + e.what());
  }
  n.SetCounters(static_cast<int64_t>(c.policy_version()), c.refused_updates());
  d->SetRejected(c.rejected());
  return Position(c, d->rng());
}

void SaveCheckpoint(const std::string& path, pb::Checkpoint c) {
  c.clear_content_hash();
  c.set_content_hash(Fnv1a64Bytes(c.SerializeAsString()));
  WriteFileAtomically(path, c.SerializeAsString());
}

namespace {
// The checkpoint of path, its hash and schema verified.
pb::Checkpoint ReadCheckpoint(const std::string& path) {
  const std::string bytes = ReadWholeFile(path);
  pb::Checkpoint c;
  if (!c.ParseFromString(bytes))
    throw InputError("checkpoint '" + path + "' is truncated or not a checkpoint");
  const std::string hash = c.content_hash();
  c.clear_content_hash();
  if (hash != Fnv1a64Bytes(c.SerializeAsString()))
    throw InputError("checkpoint '" + path + "' is corrupted or truncated (content hash mismatch)");
  if (c.schema_version() != kCheckpointSchema)
    throw InputError("checkpoint '" + path + "' has schema version " +
                     std::to_string(c.schema_version()) + ", this build reads " +
                     std::to_string(kCheckpointSchema));
  return c;
}
}  // namespace

pb::Checkpoint LoadCheckpoint(const std::string& path, const pb::SystemSpec& expected,
                              const std::string& algorithm) {
  pb::Checkpoint c = ReadCheckpoint(path);
  try {
    CheckSameSystem(expected, c.system());
  } catch (const InputError& e) {
    throw InputError("checkpoint '" + path + "' was " + e.what());
  }
  CheckAlgorithm(c, algorithm);
  return c;
}

void WarmStart(const std::string& policy_file, const std::string& critic_checkpoint,
               CemLearner* cem, DdpgLearner* ddpg) {
  if (!critic_checkpoint.empty() && !ddpg)
    throw InputError("--init-critic is for ddpg (cem has no critic)");
  // Everything is read and checked before the learner changes.
  std::optional<Mlp> policy;
  if (!policy_file.empty()) {
    const std::string what = "--init-policy '" + policy_file + "': ";
    pb::NetworkParams msg;
    try {
      if (!msg.ParseFromString(ReadWholeFile(policy_file)))
        throw InputError("does not parse as a policy (NetworkParams)");
      Mlp net = cem ? cem->policy() : ddpg->policy();
      FromProto(msg, &net);
      policy = std::move(net);
    } catch (const InputError& e) {
      throw InputError(what + e.what());
    }
  }
  std::optional<Critic> critic;
  if (!critic_checkpoint.empty()) {
    try {
      const pb::Checkpoint c = ReadCheckpoint(critic_checkpoint);
      CheckAlgorithm(c, "ddpg");
      Critic net = ddpg->ddpg().critic();
      FromProto(c.critic(), &net);
      critic = std::move(net);
    } catch (const InputError& e) {
      throw InputError("--init-critic '" + critic_checkpoint + "': " + e.what());
    }
  }
  if (policy && cem) cem->mutable_policy() = *policy;
  if (policy && ddpg) {
    ddpg->ddpg().actor() = *policy;
    ddpg->ddpg().target_actor() = *policy;
  }
  if (critic) {
    ddpg->ddpg().critic() = *critic;
    ddpg->ddpg().target_critic() = *critic;
  }
}

}  // namespace attractor::learner
