// attractor-basin-efficiency: accuracy of basin models against the number of
// labeled simulations they cost, for adaptive sampling, uniform
// (space-filling) sampling and the grid, all measured on one independent
// ground-truth test set (README "Adaptive basins"). Writes a CSV and a PNG.
//
// The test set: --test-states uniform random states of the reference
// model's domain and as many "near the boundary" (in a cell of the reference
// model's grid whose corners it labels differently), labeled by the ground
// truth with the reference model's labeler settings. Adaptive and uniform
// models are made by BuildBasinModel (the `basins build --method adaptive`
// path; uniform = every batch space-filling, explore 1); grid models are
// N^d grids labeled by the ground truth with the fast classifier (no
// refinement), N^d <= the budget.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "common/basins/basin_model.h"
#include "common/basins/build.h"
#include "common/basins/fast_classifier.h"
#include "common/basins/grid_refinement.h"
#include "common/cli/system_flags.h"
#include "common/config.h"
#include "common/errors.h"
#include "common/format.h"
#include "common/proto_convert.h"
#include "common/rng.h"
#include "evaluator/gnuplot.h"

using namespace attractor;

namespace {

struct Row {
  std::string method;
  uint64_t labels = 0;
  double random = 0, boundary = 0, seconds = 0;
};

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("Basin model accuracy against labeled simulations: adaptive, uniform, grid");
  std::string reference, csv = "basin_efficiency.csv", png = "basin_efficiency.png";
  std::vector<int> budgets{5000, 10000, 25000, 50000};
  int test_states = 4000, threads = 2;
  const BasinBuildOptions defaults;
  int path_samples = defaults.path_samples_per_period, path_periods = defaults.path_periods;
  uint64_t seed = 1;
  app.add_option("--reference", reference,
                 "a grid basin model (e.g. the cached default): its system, attractors, labeler "
                 "and the cells that define 'near the boundary'")
      ->required();
  app.add_option("--budgets", budgets, "labeled-simulation budgets")->delimiter(',');
  app.add_option("--test-states", test_states, "test states of each kind")->capture_default_str();
  app.add_option("--threads", threads)->capture_default_str();
  app.add_option("--path-samples", path_samples,
                 "adaptive and uniform: as basins build (-1: its default)")
      ->capture_default_str();
  app.add_option("--path-periods", path_periods, "adaptive and uniform: as basins build")
      ->capture_default_str();
  app.add_option("--seed", seed)->capture_default_str();
  app.add_option("--csv", csv)->capture_default_str();
  app.add_option("--figure", png)->capture_default_str();
  cli::SystemFlags flags;
  cli::AddSystemFlags(&app, flags);
  CLI11_PARSE(app, argc, argv);
  try {
    const SystemConfig system_config = cli::Resolve(flags);
    SystemPtr system = BuildSystem(system_config);
    const pb::SystemSpec expected = ToProto(*system, system->DefaultDomain());
    const pb::BasinModel ref = LoadBasinModel(reference, &expected);
    const AttractorSet set = AttractorsFromProto(ref.attractors(), system->Dim());
    const GridSpec ref_grid = GridFromProto(ref.grid());
    const Domain& domain = ref_grid.domain;
    const size_t axes = domain.size();
    LabelingOptions labeling;
    labeling.threads = threads;
    labeling.chunk = 256;
    labeling.labeler = LabelerFromProto(ref.labeler());

    // The test set.
    const FastClassifier cells(ref_grid,
                               std::vector<int8_t>(ref.labels().begin(), ref.labels().end()), set);
    Rng rng(seed ^ 0x7e57ULL);
    const size_t n = static_cast<size_t>(test_states);
    std::vector<double> test(2 * n * axes);
    auto draw = [&](double* o) {
      for (size_t a = 0; a < axes; ++a) o[a] = rng.Uniform(domain[a].lo, domain[a].hi);
    };
    for (size_t i = 0; i < n; ++i) draw(&test[i * axes]);
    for (size_t found = 0; found < n;) {
      double* o = &test[(n + found) * axes];
      draw(o);
      if (cells.OnBoundary(o)) ++found;
    }
    std::vector<int8_t> truth;
    auto t0 = std::chrono::steady_clock::now();
    LabelStates(system, set, test, labeling, truth);
    std::fprintf(stderr, "test set: %zu random + %zu near-boundary states labeled in %.1f s\n", n,
                 n, Since(t0));
    auto score = [&](BasinClassifier& c, Row& row) {
      std::vector<int> got(2 * n);
      c.Classify(test, got);
      size_t r = 0, b = 0;
      for (size_t i = 0; i < n; ++i) r += got[i] == truth[i];
      for (size_t i = n; i < 2 * n; ++i) b += got[i] == truth[i];
      row.random = static_cast<double>(r) / n;
      row.boundary = static_cast<double>(b) / n;
      std::printf("%-9s %7llu labels: random %.4f  boundary %.4f  (%.1f s)\n", row.method.c_str(),
                  static_cast<unsigned long long>(row.labels), row.random, row.boundary,
                  row.seconds);
      std::fflush(stdout);
    };

    std::vector<Row> rows;
    TempDir tmp;
    for (int budget : budgets) {
      // Adaptive and uniform: the basins build path.
      for (const char* method : {"adaptive", "uniform"}) {
        BasinBuildOptions o;
        o.method = "adaptive";
        o.out_path = tmp / "m.pb";
        o.adaptive.max_labels = budget;
        o.adaptive.target_accuracy = 0.99999;  // spend the budget
        o.adaptive.initial = std::min(o.adaptive.initial, budget / 4);
        o.adaptive.held_out = std::min(o.adaptive.held_out, budget / 10);
        if (std::string(method) == "uniform") o.adaptive.explore = 1.0;
        o.check_samples = 10;
        o.path_samples_per_period = path_samples;
        o.path_periods = path_periods;
        o.threads = threads;
        o.seed = seed;
        o.progress = false;
        o.system = system_config;
        for (const Interval& d : domain)
          o.domain.push_back(d.name + "=" + ShortestNumber(d.lo) + ":" + ShortestNumber(d.hi));
        std::ostringstream said;
        t0 = std::chrono::steady_clock::now();
        if (BuildBasinModel(o, said, said) != 0) throw InputError("build failed: " + said.str());
        Row row{method, static_cast<uint64_t>(budget), 0, 0, Since(t0)};
        const pb::BasinModel m = LoadBasinModel(o.out_path, nullptr);
        std::unique_ptr<BasinClassifier> c = MakeClassifier(m);
        score(*c, row);
        rows.push_back(row);
      }
      // The grid with N^d <= budget.
      GridSpec grid;
      grid.domain = domain;
      const int side = static_cast<int>(std::floor(std::pow(budget, 1.0 / axes) + 1e-9));
      grid.sizes.assign(axes, side);
      std::vector<int8_t> labels(GridPoints(grid), kNotLabeled);
      t0 = std::chrono::steady_clock::now();
      LabelGrid(system, set, grid, labeling, labels);
      Row row{"grid", GridPoints(grid), 0, 0, Since(t0)};
      FastClassifier c(grid, labels, set);
      score(c, row);
      rows.push_back(row);
    }
    // The reference itself (the grid with its refinement).
    {
      std::unique_ptr<BasinClassifier> c = MakeClassifier(ref);
      Row row{"reference", GridPoints(ref_grid) + static_cast<uint64_t>(ref.refined_points_size()),
              0, 0, 0};
      score(*c, row);
      rows.push_back(row);
    }

    std::ofstream out(csv);
    out << "method,labels,accuracy_random,accuracy_boundary,build_seconds\n";
    for (const Row& r : rows)
      out << r.method << "," << r.labels << "," << r.random << "," << r.boundary << "," << r.seconds
          << "\n";
    out.close();
    if (!out) throw InputError("cannot write '" + csv + "'");

    const std::string data = tmp / "data.csv";
    std::ofstream d(data);
    for (const char* method : {"adaptive", "uniform", "grid", "reference"}) {
      for (const Row& r : rows)
        if (r.method == method) d << r.labels << " " << r.random << " " << r.boundary << "\n";
      d << "\n\n";
    }
    d.close();
    const std::string tmp_png = png + ".tmp";
    std::ostringstream gp;
    gp << "set terminal pngcairo size 1100,480 font 'sans,10'\nset output "
       << GnuplotQuoted(tmp_png) << "\nset multiplot layout 1,2 title "
       << GnuplotQuoted("basin model accuracy against labeled simulations (" + ref.system().name() +
                        ", independent ground truth)")
       << "\nset logscale x\nset xlabel 'labeled simulations'\nset grid\nset key bottom right\n";
    const char* titles[2] = {"uniform random states", "states near the boundary"};
    for (int panel = 0; panel < 2; ++panel) {
      gp << "set title " << GnuplotQuoted(titles[panel]) << "\nset ylabel 'accuracy'\n"
         << "plot " << GnuplotQuoted(data) << " index 0 using 1:" << 2 + panel
         << " with linespoints lw 2 pt 7 title 'adaptive', '' index 1 using 1:" << 2 + panel
         << " with linespoints lw 2 pt 5 title 'uniform (space-filling)', '' index 2 using 1:"
         << 2 + panel
         << " with linespoints lw 2 pt 9 title 'grid', '' index 3 using 1:" << 2 + panel
         << " with points pt 3 ps 2 title 'grid + refinement (default fast)'\n";
    }
    gp << "unset multiplot\nset output\n";
    RunGnuplot(FindGnuplot(), gp.str(), tmp, tmp_png, png);
    std::printf("wrote '%s' and '%s'\n", csv.c_str(), png.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "attractor-basin-efficiency: %s\n", e.what());
    return 1;
  }
  return 0;
}
