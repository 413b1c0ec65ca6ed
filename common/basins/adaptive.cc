#include "common/basins/adaptive.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/basins/build.h"
#include "common/basins/knn_classifier.h"
#include "common/errors.h"
#include "common/format.h"
#include "common/rng.h"

namespace attractor {

void Validate(const AdaptiveOptions& o) {
  if (o.initial < 1) throw InputError("adaptive: the initial sample must be >= 1");
  if (o.batch < 1) throw InputError("adaptive: the batch must be >= 1");
  if (o.held_out < 1) throw InputError("adaptive: the held-out sample must be >= 1");
  if (!(o.target_accuracy > 0.0 && o.target_accuracy < 1.0))
    throw InputError("--target-accuracy must be in (0, 1), got " +
                     ShortestNumber(o.target_accuracy));
  if (static_cast<int64_t>(o.max_labels) < static_cast<int64_t>(o.initial) + o.held_out)
    throw InputError("--max-labels " + std::to_string(o.max_labels) +
                     " is below the initial sample plus the held-out states (" +
                     std::to_string(o.initial) + " + " + std::to_string(o.held_out) + ")");
  if (o.max_labels > kMaxAdaptiveLabels)
    throw InputError("--max-labels " + std::to_string(o.max_labels) + " is above the limit " +
                     std::to_string(kMaxAdaptiveLabels));
  if (!(o.explore >= 0.0 && o.explore <= 1.0))
    throw InputError("adaptive: explore must be in [0, 1]");
  if (o.k < 1 || o.k > KnnClassifier::kMaxNeighbors)
    throw InputError("adaptive: k must be in [1, " + std::to_string(KnnClassifier::kMaxNeighbors) +
                     "]");
}

namespace {

// The i-th prime (i >= 0), by trial division (i is an axis index: small).
uint64_t Prime(size_t i) {
  uint64_t c = 1;
  for (size_t found = 0; found <= i;) {
    ++c;
    bool prime = true;
    for (uint64_t p = 2; p * p <= c && prime; ++p) prime = c % p != 0;
    found += prime;
  }
  return c;
}

double RadicalInverse(uint64_t i, uint64_t base) {
  double f = 1.0, r = 0.0;
  while (i > 0) {
    f /= static_cast<double>(base);
    r += f * static_cast<double>(i % base);
    i /= base;
  }
  return r;
}

// The held-out states' accuracy of classifier.
AdaptiveRound Estimate(KnnClassifier& classifier, const AdaptiveSample& s, uint64_t labels) {
  AdaptiveRound r;
  r.labels = labels;
  r.held_out = static_cast<int>(s.held_out_labels.size());
  std::vector<int> got(s.held_out_labels.size());
  classifier.Classify(s.held_out_states, got);
  for (size_t i = 0; i < got.size(); ++i) r.correct += got[i] == s.held_out_labels[i];
  r.estimated_accuracy = r.held_out > 0 ? static_cast<double>(r.correct) / r.held_out : 0.0;
  const ProportionInterval ci = WilsonInterval(r.correct, r.held_out);
  r.ci_lo = ci.lo;
  r.ci_hi = ci.hi;
  return r;
}

// A boundary pair: stored points i and j of the classifier, their distance.
struct Pair {
  float length;
  uint32_t i, j;
};

// The next batch: states between pairs across a boundary, longest first,
// then Halton states (from *halton on) for the explore share and whatever
// the pairs do not fill.
std::vector<double> NextBatch(const KnnClassifier& knn, size_t labeled, const Domain& domain,
                              const AdaptiveOptions& o, int size, Rng& rng, uint64_t* halton) {
  const size_t dim = domain.size();
  std::vector<Pair> pairs;
  uint32_t index[kPairNeighbors + 1];
  float d2[kPairNeighbors + 1];
  for (size_t i = 0; i < labeled; ++i) {
    const size_t found = knn.Nearest(knn.UnitPoint(i), kPairNeighbors + 1, index, d2);
    for (size_t m = 0; m < found; ++m) {
      const uint32_t j = index[m];
      // Each pair once: the other end is a ghost or a later point.
      if (knn.LabelOf(j) == knn.LabelOf(i) || (j < labeled && j <= i)) continue;
      pairs.push_back({std::sqrt(d2[m]), static_cast<uint32_t>(i), j});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
    return a.length != b.length ? a.length > b.length : (a.i != b.i ? a.i < b.i : a.j < b.j);
  });
  const int boundary = std::min<int>(static_cast<int>(std::lround(size * (1.0 - o.explore))),
                                     static_cast<int>(pairs.size()));
  std::vector<double> batch(static_cast<size_t>(size) * dim);
  for (int b = 0; b < boundary; ++b) {
    const Pair& p = pairs[b];
    const float* u = knn.UnitPoint(p.i);
    const float* w = knn.UnitPoint(p.j);
    const double t = rng.Uniform(0.25, 0.75);
    for (size_t a = 0; a < dim; ++a) {
      double c = u[a] + t * (w[a] - u[a]) + 0.25 * p.length * rng.Normal();
      if (domain[a].periodic) {
        c -= std::floor(c);
      } else {
        c = std::clamp(c, 0.0, 1.0);
      }
      batch[b * dim + a] = domain[a].lo + c * (domain[a].hi - domain[a].lo);
    }
  }
  for (int b = boundary; b < size; ++b) HaltonState(domain, o.seed, (*halton)++, &batch[b * dim]);
  return batch;
}

}  // namespace

KnnClassifier Classifier(const Domain& domain, const AttractorSet& attractors,
                         const AdaptiveSample& sample, int k) {
  const KnnClassifier::Labeled parts[] = {{sample.states, sample.labels},
                                          {sample.path_states, sample.path_labels}};
  return KnnClassifier(domain, parts, attractors, k);
}

void HaltonState(const Domain& domain, uint64_t seed, uint64_t i, double* state) {
  Rng shift(seed ^ 0x4861746f6e5eedULL);
  for (size_t a = 0; a < domain.size(); ++a) {
    double u = RadicalInverse(i + 1, Prime(a)) + shift.Uniform();
    u -= std::floor(u);
    state[a] = domain[a].lo + u * (domain[a].hi - domain[a].lo);
  }
}

AdaptiveSample SampleAdaptively(const Domain& domain, const AttractorSet& attractors,
                                const AdaptiveOptions& o, const StateLabeler& label,
                                const std::function<void(const AdaptiveRound&)>& on_round) {
  Validate(o);
  const size_t dim = domain.size();
  AdaptiveSample s;
  Rng rng(o.seed);

  // Held-out uniform random states, then the space-filling sample.
  s.held_out_states.resize(static_cast<size_t>(o.held_out) * dim);
  for (size_t i = 0; i < s.held_out_states.size(); ++i)
    s.held_out_states[i] = rng.Uniform(domain[i % dim].lo, domain[i % dim].hi);
  LabeledStates got;
  if (!label(s.held_out_states, got)) return s;
  s.held_out_labels = got.labels;
  uint64_t halton = 0;
  s.states.resize(static_cast<size_t>(o.initial) * dim);
  for (int i = 0; i < o.initial; ++i) HaltonState(domain, o.seed, halton++, &s.states[i * dim]);
  auto learn = [&s, &label](std::span<const double> states) {
    LabeledStates got;
    if (!label(states, got)) return false;
    s.labels.insert(s.labels.end(), got.labels.begin(), got.labels.end());
    s.path_states.insert(s.path_states.end(), got.path_states.begin(), got.path_states.end());
    s.path_labels.insert(s.path_labels.end(), got.path_labels.begin(), got.path_labels.end());
    return true;
  };
  if (!learn(s.states)) return s;

  while (true) {
    const uint64_t used = s.labels.size() + s.held_out_labels.size();
    KnnClassifier knn = Classifier(domain, attractors, s, o.k);
    const AdaptiveRound r = Estimate(knn, s, used);
    s.rounds.push_back(r);
    if (on_round) on_round(r);
    if (r.ci_lo >= o.target_accuracy) {
      s.reached_target = true;
      break;
    }
    if (used >= static_cast<uint64_t>(o.max_labels)) break;
    const int size =
        static_cast<int>(std::min<uint64_t>(static_cast<uint64_t>(o.batch), o.max_labels - used));
    const size_t labeled = static_cast<size_t>(
        std::count_if(s.labels.begin(), s.labels.end(), [](int8_t l) { return l != kUndecided; }));
    const std::vector<double> batch = NextBatch(knn, labeled, domain, o, size, rng, &halton);
    s.states.insert(s.states.end(), batch.begin(), batch.end());
    if (!learn(batch)) {
      s.states.resize(s.labels.size() * dim);
      return s;
    }
  }
  s.complete = true;
  return s;
}

}  // namespace attractor
