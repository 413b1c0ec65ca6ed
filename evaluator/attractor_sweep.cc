#include "evaluator/attractor_sweep.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <tuple>

#include "common/errors.h"
#include "common/format.h"

namespace attractor {
namespace {

// A whole token as a double ('+' allowed in front), or false.
bool ParseDouble(const std::string& s, double& v) {
  const char* first = s.data();
  const char* last = first + s.size();
  if (last - first > 1 && *first == '+' && first[1] != '-') ++first;
  const auto [end, ec] = std::from_chars(first, last, v);
  return !s.empty() && ec == std::errc() && end == last;
}

// Euclidean norm of the attractor's max |value| per variable: its scale.
double Scale(const Attractor& a) {
  double s = 0.0;
  for (double m : a.max_abs) s += m * m;
  return std::sqrt(s);
}

// Same kind (fixed point, limit cycle, forced orbit) and period.
bool SameKind(const Attractor& a, const Attractor& b) {
  return (a.cycle_time > 0.0) == (b.cycle_time > 0.0) && a.period == b.period;
}

// Max over a's points of the distance to b.
double DirectedDistance(const Attractor& a, const Attractor& b) {
  double d = 0.0;
  for (const auto& p : a.points) d = std::max(d, DistanceTo(p.data(), b));
  return d;
}

// The order the naming rule (OrderAndName) puts attractors in, as indices
// into them, and the names it gives them in that order. The attractors are
// told apart after ordering by their points (distinct within one set).
void RuleOrder(const std::vector<const Attractor*>& attractors, bool forced,
               std::vector<int>& order, std::vector<std::string>& names) {
  AttractorSet set;
  for (const Attractor* a : attractors) set.attractors.push_back(*a);
  OrderAndName(set, forced);
  order.clear();
  names.clear();
  std::vector<bool> used(attractors.size(), false);
  for (const Attractor& sorted : set.attractors) {
    for (size_t i = 0; i < attractors.size(); ++i)
      if (!used[i] && attractors[i]->points == sorted.points) {
        used[i] = true;
        order.push_back(static_cast<int>(i));
        names.push_back(sorted.name);
        break;
      }
  }
}

}  // namespace

SweepSpec ParseSweepSpec(const std::string& text) {
  const std::string bad = "bad sweep '" + text + "': ";
  const size_t eq = text.find('=');
  std::vector<std::string> parts;
  if (eq != std::string::npos) {
    size_t start = eq + 1;
    for (size_t colon; (colon = text.find(':', start)) != std::string::npos; start = colon + 1)
      parts.push_back(text.substr(start, colon - start));
    parts.push_back(text.substr(start));
  }
  if (eq == std::string::npos || eq == 0 || parts.size() != 3)
    throw InputError(bad + "expected NAME=LO:HI:N");
  SweepSpec spec;
  spec.parameter = text.substr(0, eq);
  const char* what[] = {"LO", "HI"};
  double* bound[] = {&spec.lo, &spec.hi};
  for (int k = 0; k < 2; ++k)
    if (!ParseDouble(parts[k], *bound[k]) || !std::isfinite(*bound[k]))
      throw InputError(bad + what[k] + " '" + parts[k] + "' is not a finite number");
  const std::string& n = parts[2];
  const auto [end, ec] = std::from_chars(n.data(), n.data() + n.size(), spec.count);
  if (n.empty() || end != n.data() + n.size() ||
      (ec != std::errc() && ec != std::errc::result_out_of_range))
    throw InputError(bad + "N '" + n + "' is not an integer");
  if (ec == std::errc::result_out_of_range || spec.count < 2 || spec.count > kMaxSweepValues)
    throw InputError(bad + "N must be in [2, " + std::to_string(kMaxSweepValues) + "], got " + n);
  if (!(spec.lo < spec.hi))
    throw InputError(bad + "LO must be < HI, got LO " + ShortestNumber(spec.lo) + ", HI " +
                     ShortestNumber(spec.hi));
  return spec;
}

std::vector<double> SweepValues(const SweepSpec& spec) {
  const int n = spec.count;
  std::vector<double> values(n);
  for (int i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / (n - 1);
    const double v = spec.lo * (1.0 - t) + spec.hi * t;
    // Rounding removes floating-point noise only (never a real difference).
    const double r = std::strtod(Printf("%.12g", v).c_str(), nullptr);
    values[i] = std::abs(r - v) <= 1e-9 * (spec.hi - spec.lo) ? r : v;
  }
  values.front() = spec.lo;
  values.back() = spec.hi;
  return values;
}

double AttractorDistance(const Attractor& a, const Attractor& b) {
  return std::max(DirectedDistance(a, b), DirectedDistance(b, a));
}

Continuation ContinueAttractors(const std::vector<AttractorSet>& sets, bool forced,
                                double match_tol) {
  if (!std::isfinite(match_tol) || !(match_tol > 0.0))
    throw std::invalid_argument("match_tol must be a finite number > 0");
  const int values = static_cast<int>(sets.size());
  // Branches in order of creation; raw[v][i]: the branch of attractor i at v.
  std::vector<Branch> made;
  std::vector<std::vector<int>> raw(values);
  for (int v = 0; v < values; ++v) {
    const auto& now = sets[v].attractors;
    raw[v].assign(now.size(), -1);
    if (v > 0) {
      // Candidate pairs (distance, index at v-1, index at v), nearest first.
      const auto& before = sets[v - 1].attractors;
      std::vector<std::tuple<double, int, int>> pairs;
      for (size_t i = 0; i < before.size(); ++i)
        for (size_t j = 0; j < now.size(); ++j) {
          if (!SameKind(before[i], now[j])) continue;
          const double d = AttractorDistance(before[i], now[j]);
          const double limit = match_tol * std::max({1.0, Scale(before[i]), Scale(now[j])});
          if (d <= limit) pairs.emplace_back(d, static_cast<int>(i), static_cast<int>(j));
        }
      std::sort(pairs.begin(), pairs.end());
      std::vector<bool> taken(before.size(), false);
      for (const auto& [d, i, j] : pairs) {
        if (taken[i] || raw[v][j] >= 0) continue;
        taken[i] = true;
        raw[v][j] = raw[v - 1][i];
        made[raw[v][j]].last = v;
      }
    }
    // Unmatched: new branches.
    for (size_t j = 0; j < now.size(); ++j)
      if (raw[v][j] < 0) {
        raw[v][j] = static_cast<int>(made.size());
        made.push_back({"", v, v});
      }
  }

  // The attractor of branch b at value v (b present there).
  auto at = [&](int b, int v) {
    for (size_t i = 0; i < raw[v].size(); ++i)
      if (raw[v][i] == b) return &sets[v].attractors[i];
    return static_cast<const Attractor*>(nullptr);
  };

  // Naming: the branches at the first value with the most attractors by the
  // naming rule, then the others by first value and the rule's order there.
  int widest = 0;
  for (int v = 0; v < values; ++v)
    if (sets[v].attractors.size() > sets[widest].attractors.size()) widest = v;
  std::vector<int> final_order;  // branch indices (into made) in naming order
  std::vector<std::string> names;
  if (values > 0) {
    std::vector<const Attractor*> there;
    std::vector<int> ids;
    for (size_t i = 0; i < raw[widest].size(); ++i) {
      there.push_back(&sets[widest].attractors[i]);
      ids.push_back(raw[widest][i]);
    }
    std::vector<int> order;
    RuleOrder(there, forced, order, names);
    for (int k : order) final_order.push_back(ids[k]);
  }
  const size_t named = final_order.size();
  for (int v = 0; v < values; ++v) {
    std::vector<const Attractor*> starting;
    std::vector<int> ids;
    for (int b = 0; b < static_cast<int>(made.size()); ++b)
      if (made[b].first == v && std::find(final_order.begin(), final_order.begin() + named, b) ==
                                    final_order.begin() + named) {
        starting.push_back(at(b, v));
        ids.push_back(b);
      }
    if (starting.empty()) continue;
    std::vector<int> order;
    std::vector<std::string> unused;
    RuleOrder(starting, forced, order, unused);
    for (int k : order) {
      final_order.push_back(ids[k]);
      names.push_back("A" + std::to_string(final_order.size()));
    }
  }

  Continuation c;
  std::vector<int> index_of(made.size(), -1);
  for (size_t k = 0; k < final_order.size(); ++k) {
    index_of[final_order[k]] = static_cast<int>(k);
    Branch b = made[final_order[k]];
    b.name = names[k];
    c.branches.push_back(b);
  }
  c.branch = raw;
  for (auto& row : c.branch)
    for (int& b : row) b = index_of[b];
  return c;
}

}  // namespace attractor
