// randomize_check RUN_DIR: reads RUN_DIR/config.toml's [randomize] ranges and
// every trajectory of RUN_DIR/trajectories.pb (attractor-learner
// --record-trajectories) and checks that each trajectory carries the ranges
// and its drawn parameters, in the ranges' order, inside them, and equal to
// the draw of its seed (common/randomization.h DrawParams). Prints the
// trajectories checked, the distinct draws and each parameter's drawn
// min/max. Exit 0: all hold and every range of nonzero width was drawn at
// two or more values; 1: a violation; 2: bad input.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "common/errors.h"
#include "common/proto_convert.h"
#include "common/randomization.h"
#include "common/run/run_dir.h"

int main(int argc, char** argv) {
  using namespace attractor;
  if (argc != 2) {
    std::fprintf(stderr, "usage: randomize_check RUN_DIR\n");
    return 2;
  }
  try {
    const std::string dir = argv[1];
    const RunConfig config = ReadRunConfig(RunFile(dir, "config.toml"));
    if (config.randomize.empty()) {
      std::fprintf(stderr, "randomize_check: config.toml has no [randomize] ranges\n");
      return 1;
    }
    const std::vector<pb::Trajectory> all = ReadTrajectories(RunFile(dir, "trajectories.pb"));
    const size_t n = config.randomize.size();
    std::vector<std::set<double>> values(n);
    std::set<std::vector<double>> draws;
    long bad = 0;
    for (size_t k = 0; k < all.size(); ++k) {
      const pb::Trajectory& t = all[k];
      auto fail = [&](const std::string& why) {
        if (++bad <= 5) std::fprintf(stderr, "trajectory %zu: %s\n", k, why.c_str());
      };
      if (RangesFromProto(t.episode()) != config.randomize) {
        fail("its episode does not carry config.toml's ranges");
        continue;
      }
      if (t.drawn_params_size() != static_cast<int>(n)) {
        fail("drawn parameters missing");
        continue;
      }
      const std::vector<Param> want = DrawParams(config.randomize, t.seed());
      std::vector<double> draw;
      for (size_t i = 0; i < n; ++i) {
        const auto& p = t.drawn_params(static_cast<int>(i));
        const ParamRange& r = config.randomize[i];
        if (p.name() != r.name) fail("parameter " + p.name() + " where " + r.name + " expected");
        if (!(p.value() >= r.lo && p.value() <= r.hi))
          fail(r.name + " = " + std::to_string(p.value()) + " outside " + FormatParamRange(r));
        if (p.value() != want[i].value) fail(r.name + " is not the draw of the trajectory's seed");
        values[i].insert(p.value());
        draw.push_back(p.value());
      }
      draws.insert(draw);
    }
    std::printf("%zu trajectories, %zu distinct draws\n", all.size(), draws.size());
    for (size_t i = 0; i < n; ++i) {
      const ParamRange& r = config.randomize[i];
      std::printf("%s: %zu values in [%.6g, %.6g] (range %s)\n", r.name.c_str(), values[i].size(),
                  values[i].empty() ? 0.0 : *values[i].begin(),
                  values[i].empty() ? 0.0 : *values[i].rbegin(), FormatParamRange(r).c_str());
      if (r.hi > r.lo && values[i].size() < 2) {
        std::fprintf(stderr, "%s was drawn at fewer than two values\n", r.name.c_str());
        ++bad;
      }
    }
    return bad == 0 && !all.empty() ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "randomize_check: %s\n", e.what());
    return 2;
  }
}
