// Test helper of the policy export tests (not a user command):
//   policy_export_helper make --sizes 3,128,128,1 --seed S --out P.pb
//     writes a policy file (pb::NetworkParams, tanh output) with He/Glorot
//     weights and random biases;
//   policy_export_helper sample P.pb [system flags] --bound F --n N --seed S
//                        --obs OBS --actions ACT
//     writes N observations uniform over the system's domain widened by a
//     quarter of its width on each side, and the project's actions for them
//     (MlpPolicy::Act times F, clipped to [-F, F]), both raw little-endian
//     float64, row-major (N x obs_dim, N x 1).
#include <algorithm>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/atomic_file.h"
#include "common/cli/run_main.h"
#include "common/cli/system_flags.h"
#include "common/config.h"
#include "common/errors.h"
#include "common/policy/network_proto.h"
#include "common/rng.h"
#include "common/run/run_dir.h"

namespace {

using namespace attractor;

void WriteDoubles(const std::string& path, const std::vector<double>& v) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(v.size() * 8));
  if (!out) throw InputError("cannot write '" + path + "'");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Policy export test helper", "policy_export_helper"};
  app.require_subcommand(1);

  std::vector<int> sizes;
  uint64_t seed = 1;
  std::string out_path;
  CLI::App* make = app.add_subcommand("make", "write a random policy file");
  make->add_option("--sizes", sizes)->delimiter(',')->required();
  make->add_option("--seed", seed);
  make->add_option("--out", out_path)->required();

  std::string policy_path, obs_path, actions_path;
  double bound = 0.0;
  int n = 10000;
  cli::SystemFlags flags;
  CLI::App* sample = app.add_subcommand("sample", "write observations and the policy's actions");
  sample->add_option("POLICY", policy_path)->required();
  cli::AddSystemFlags(sample, flags, /*with_domain=*/true);
  sample->add_option("--bound", bound)->required();
  sample->add_option("--n", n);
  sample->add_option("--seed", seed);
  sample->add_option("--obs", obs_path)->required();
  sample->add_option("--actions", actions_path)->required();

  if (const int status = cli::Parse(app, argc, argv, "policy_export_helper"); status >= 0)
    return status;
  return cli::RunMain("policy_export_helper", [&] {
    if (make->parsed()) {
      Mlp net(sizes, Activation::kTanh);
      net.Init(seed);
      Rng rng(seed + 1);
      for (Eigen::Index i = 0; i < net.num_params(); ++i)
        net.params()(i) += static_cast<Scalar>(rng.Uniform(-0.05, 0.05));
      WriteFileAtomically(out_path, ToProto(net).SerializeAsString());
      return 0;
    }
    const SystemConfig config = cli::Resolve(flags);
    const SystemPtr system = BuildSystem(config);
    const Domain domain = ResolveDomain(*system, config);
    const MlpPolicy policy = LoadPolicyFor(policy_path, *system, domain);
    const int d = system->ObsDim();
    Rng rng(seed);
    std::vector<double> obs(static_cast<size_t>(n) * d), actions(n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < d; ++j) {
        const Interval& c = domain[j];
        const double margin = 0.25 * (c.hi - c.lo);
        obs[static_cast<size_t>(i) * d + j] = rng.Uniform(c.lo - margin, c.hi + margin);
      }
    policy.Act(obs, d, actions);
    for (double& a : actions) a = std::clamp(bound * a, -bound, bound);
    WriteDoubles(obs_path, obs);
    WriteDoubles(actions_path, actions);
    std::cout << d << "\n";
    return 0;
  });
}
