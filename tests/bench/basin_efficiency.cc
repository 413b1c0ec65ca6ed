// prototype
#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>

#include "common/basins/adaptive.h"
#include "common/basins/basin_model.h"
#include "common/basins/build.h"
#include "common/basins/fast_classifier.h"
#include "common/basins/grid_refinement.h"
#include "common/basins/knn_classifier.h"
#include "common/config.h"
#include "common/proto_convert.h"
#include "common/labeler.h"
#include "common/integrator.h"
#include "common/rng.h"

using namespace attractor;

int main(int argc, char** argv) {
  const std::string ref_path = argv[1];
  const int max_labels = argc > 2 ? std::atoi(argv[2]) : 25000;
  const int k = argc > 3 ? std::atoi(argv[3]) : 3;
  const int batch = argc > 4 ? std::atoi(argv[4]) : 1000;
  const int raster = argc > 5 ? std::atoi(argv[5]) : 150;
  const double explore = argc > 6 ? std::atof(argv[6]) : 0.1;
  const pb::BasinModel ref = LoadBasinModel(ref_path, nullptr);
  SystemPtr system = SystemFromProto(ref.system());
  const AttractorSet set = AttractorsFromProto(ref.attractors(), system->Dim());
  const GridSpec grid = GridFromProto(ref.grid());
  const Domain domain = grid.domain;
  const int axes = (int)domain.size();
  LabelingOptions lo;
  lo.threads = 2;
  lo.chunk = 256;
  lo.labeler = LabelerFromProto(ref.labeler());
  // test set
  FastClassifier cells(grid, std::vector<int8_t>(ref.labels().begin(), ref.labels().end()), set);
  Rng rng(12345);
  const int n = 5000;
  std::vector<double> test(2 * n * axes);
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < axes; ++a) test[i * axes + a] = rng.Uniform(domain[a].lo, domain[a].hi);
  for (int f = 0; f < n;) {
    double* o = &test[(n + f) * axes];
    for (int a = 0; a < axes; ++a) o[a] = rng.Uniform(domain[a].lo, domain[a].hi);
    if (cells.OnBoundary(o)) ++f;
  }
  std::vector<int8_t> truth;
  auto t0 = std::chrono::steady_clock::now();
  LabelStates(system, set, test, lo, truth);
  std::fprintf(stderr, "truth %.1f s\n",
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  auto score = [&](BasinClassifier& c) {
    std::vector<int> got(2 * n);
    c.Classify(test, got);
    int r = 0, b = 0;
    for (int i = 0; i < n; ++i) r += got[i] == truth[i];
    for (int i = n; i < 2 * n; ++i) b += got[i] == truth[i];
    return std::pair<double, double>(r / double(n), b / double(n));
  };
  AdaptiveOptions o;
  o.max_labels = max_labels;
  o.k = k;
  o.batch = batch;
  o.explore = explore;
  if (argc > 9) o.held_out = std::atoi(argv[9]);
  if (argc > 10) o.initial = std::atoi(argv[10]);
  o.target_accuracy = 0.9999;
  uint64_t sims = 0;
  const int path_m = argc > 7 ? std::atoi(argv[7]) : 0;
  const int path_p = argc > 8 ? std::atoi(argv[8]) : 0;
  BatchIntegrator integ(system, lo.labeler.integrator);
  StateLabeler label = [&](std::span<const double> s, LabeledStates& out) {
    sims += s.size() / axes;
    if (!LabelStates(system, set, s, lo, out.labels)) return false;
    if (path_m == 0) return true;
    const size_t m = out.labels.size();
    const int dim = system->Dim();
    std::vector<double> x(m * dim), ph(m), u(m, 0.0);
    for (size_t i = 0; i < m; ++i) {
      for (int j = 0; j < dim; ++j) x[i * dim + j] = s[i * axes + j];
      ph[i] = s[i * axes + axes - 1];
    }
    const double dt = system->SamplingPeriod() / path_m;
    for (int step = 1; step <= path_m * path_p; ++step) {
      integ.Advance(x, ph, u, dt);
      for (size_t i = 0; i < m; ++i) {
        ph[i] = AdvancePhase(ph[i], system->ForcingFrequency(), dt);
        if (out.labels[i] < 0) continue;
        bool in = true;
        for (int j = 0; j < dim; ++j) in = in && x[i * dim + j] >= domain[j].lo && x[i * dim + j] <= domain[j].hi;
        if (!in) continue;
        for (int j = 0; j < dim; ++j) out.path_states.push_back(x[i * dim + j]);
        out.path_states.push_back(ph[i]);
        out.path_labels.push_back(out.labels[i]);
      }
    }
    return true;
  };
  t0 = std::chrono::steady_clock::now();
  AdaptiveSample sample;
  sample = SampleAdaptively(domain, set, o, label, [&](const AdaptiveRound& r) {
    std::fprintf(stderr, "labels %llu est %.4f\n", (unsigned long long)r.labels, r.estimated_accuracy);
  });
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  KnnClassifier knn = Classifier(domain, set, sample, k);
  std::printf("path points %zu\n", sample.path_labels.size());
  auto [ra, ba] = score(knn);
  std::printf("adaptive labels %llu in %.1f s: knn random %.4f boundary %.4f\n",
              (unsigned long long)sims, secs, ra, ba);
  // raster
  t0 = std::chrono::steady_clock::now();
  GridSpec rg;
  rg.domain = domain;
  rg.sizes.assign(axes, raster);
  std::vector<int8_t> rl(GridPoints(rg));
  std::vector<double> ob(axes);
  for (uint64_t i = 0; i < rl.size(); ++i) {
    GridPoint(rg, i, ob);
    rl[i] = (int8_t)knn.VoteOf(ob.data()).label;
  }
  FastClassifier fc(rg, rl, set, argc > 11 ? std::atof(argv[11]) : 1.0);
  const double rsecs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  auto [fr, fb] = score(fc);
  std::printf("raster %d^%d in %.1f s: random %.4f boundary %.4f\n", raster, axes, rsecs, fr, fb);
  // latency
  t0 = std::chrono::steady_clock::now();
  int sink = 0;
  for (int rep = 0; rep < 10; ++rep)
    for (int i = 0; i < 2 * n; ++i) sink += knn.VoteOf(&test[i * axes]).label;
  std::printf("knn latency %.0f ns (%d)\n",
              1e9 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / (20.0 * n), sink);
  // reference
  auto fast = MakeClassifier(ref);
  auto [xr, xb] = score(*fast);
  std::printf("reference fast model: random %.4f boundary %.4f\n", xr, xb);
}
