#include "common/randomization.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <stdexcept>

#include "common/errors.h"
#include "common/expression.h"
#include "common/format.h"
#include "common/integrator.h"
#include "common/rng.h"
#include "common/system_file.h"
#include "common/systems.h"

namespace attractor {
namespace {

constexpr char kFlag[] = "--randomize";

double Number(const std::string& text, const std::string& whole) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0')
    throw InputError(std::string(kFlag) + " '" + whole + "': '" + text + "' is not a number");
  if (!std::isfinite(v))
    throw InputError(std::string(kFlag) + " '" + whole + "': '" + text +
                     "' is not a finite number");
  return v;
}

// "NAME=[*]LO:HI" split; *relative set when the '*' is there.
ParamRange Split(const std::string& text, bool* relative) {
  if (text.empty()) throw InputError(std::string(kFlag) + ": an empty item (expected NAME=LO:HI)");
  const size_t eq = text.find('=');
  if (eq == 0 || eq == std::string::npos)
    throw InputError(std::string(kFlag) + " '" + text +
                     "': expected NAME=LO:HI (absolute) or NAME=*LO:HI (factors of the nominal)");
  size_t start = eq + 1;
  *relative = start < text.size() && text[start] == '*';
  if (*relative) ++start;
  const size_t colon = text.find(':', start);
  if (colon == std::string::npos)
    throw InputError(std::string(kFlag) + " '" + text +
                     "': expected NAME=LO:HI (absolute) or NAME=*LO:HI (factors of the nominal)");
  ParamRange r;
  r.name = text.substr(0, eq);
  r.lo = Number(text.substr(start, colon - start), text);
  r.hi = Number(text.substr(colon + 1), text);
  if (r.lo > r.hi) throw InputError(std::string(kFlag) + " '" + text + "': LO > HI");
  return r;
}

std::string Where(const std::vector<Param>& values) {
  std::string s;
  for (const Param& p : values)
    s += (s.empty() ? "" : ", ") + p.name + "=" + ShortestNumber(p.value);
  return s;
}

double ClosestDistance(const Attractor& a, const Attractor& b, int dim) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& p : a.points)
    for (const auto& q : b.points) best = std::min(best, StateDistance(p.data(), q.data(), dim));
  return best;
}

}  // namespace

ParamRange ParseParamRange(const std::string& text, const DynamicalSystem& nominal) {
  bool relative = false;
  ParamRange r = Split(text, &relative);
  const Param* found = nullptr;
  std::vector<std::string> names;
  for (const Param& p : nominal.Params()) {
    names.push_back(p.name);
    if (p.name == r.name) found = &p;
  }
  if (!found) {
    const std::string near = ClosestName(r.name, names);
    std::string known;
    for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
    throw InputError(
        std::string(kFlag) + " '" + text + "': unknown parameter '" + r.name + "'" +
        (near.empty() ? " (known: " + known + ")" : " (did you mean '" + near + "'?)"));
  }
  if (relative) {
    const double lo = r.lo * found->value, hi = r.hi * found->value;
    r.lo = std::min(lo, hi);  // a negative nominal value reverses the factors
    r.hi = std::max(lo, hi);
  }
  return r;
}

ParamRange ParseAbsoluteParamRange(const std::string& text) {
  bool relative = false;
  ParamRange r = Split(text, &relative);
  if (relative)
    throw InputError(std::string(kFlag) + " '" + text + "': expected absolute NAME=LO:HI here");
  return r;
}

std::string FormatParamRange(const ParamRange& r) {
  return r.name + "=" + ShortestNumber(r.lo) + ":" + ShortestNumber(r.hi);
}

std::vector<Param> DrawParams(const std::vector<ParamRange>& ranges, uint64_t seed) {
  Rng rng(seed ^ kRandomizeSalt);
  std::vector<Param> out;
  out.reserve(ranges.size());
  for (const ParamRange& r : ranges) {
    const double u = rng.Uniform();
    out.push_back({r.name, r.lo == r.hi ? r.lo : std::min(r.hi, r.lo + (r.hi - r.lo) * u), ""});
  }
  return out;
}

SystemPtr WithParams(const DynamicalSystem& nominal, const std::vector<Param>& values) {
  std::map<std::string, double> params;
  for (const Param& p : nominal.Params()) params[p.name] = p.value;
  for (const Param& p : values) params[p.name] = p.value;
  const std::string definition = nominal.Definition();
  return definition.empty() ? MakeSystem(nominal.Name(), params)
                            : SystemFromDefinition(definition, params);
}

AttractorSet ContinueAttractors(const SystemPtr& drawn, const AttractorSet& nominal,
                                const IntegratorOptions& integrator, int periods) {
  const int dim = drawn->Dim();
  AttractorSet out = nominal;
  std::vector<double> x, zeros;
  for (const Attractor& a : out.attractors)
    for (const auto& p : a.points) x.insert(x.end(), p.begin(), p.end());
  const size_t n = x.size() / static_cast<size_t>(dim);
  if (n == 0) return out;
  zeros.assign(n, 0.0);
  BatchIntegrator in(drawn, integrator);
  // Whole periods from phase 0 end at phase 0 (stroboscopic points stay
  // stroboscopic); a period-k orbit's points keep their order for k | periods
  // up to a shift, which the labeler does not mind.
  in.Advance(x, zeros, zeros, periods * drawn->SamplingPeriod());
  size_t k = 0;
  for (Attractor& a : out.attractors)
    for (auto& p : a.points) {
      for (int j = 0; j < dim; ++j) {
        p[j] = x[k * dim + j];
        if (!std::isfinite(p[j]))
          throw std::runtime_error("the continuation of attractor " + a.name + " is not finite");
      }
      ++k;
    }
  for (size_t i = 0; i < out.attractors.size(); ++i)
    for (size_t j = i + 1; j < out.attractors.size(); ++j) {
      const double before = ClosestDistance(nominal.attractors[i], nominal.attractors[j], dim);
      const double after = ClosestDistance(out.attractors[i], out.attractors[j], dim);
      if (!(after >= 0.1 * before))
        throw std::runtime_error("attractors " + out.attractors[i].name + " and " +
                                 out.attractors[j].name + " do not persist as two (they end " +
                                 Printf("%.3g", after) + " apart, nominal " +
                                 Printf("%.3g", before) + ")");
    }
  return out;
}

DrawnSystem MakeDrawnSystem(const SystemPtr& nominal, const AttractorSet& attractors,
                            const LabelerOptions& labeler, std::vector<Param> params) {
  DrawnSystem d;
  d.params = std::move(params);
  d.system = WithParams(*nominal, d.params);
  AttractorSet continued;
  try {
    continued = ContinueAttractors(d.system, attractors, labeler.integrator);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error("randomized system at " + Where(d.params) + ": " + e.what());
  }
  d.truth = std::make_shared<GroundTruthLabeler>(d.system, std::move(continued), labeler);
  return d;
}

DrawnSystem MakeDrawnSystem(const SystemPtr& nominal, const AttractorSet& attractors,
                            const Randomization& r, uint64_t seed) {
  return MakeDrawnSystem(nominal, attractors, r.labeler, DrawParams(r.ranges, seed));
}

void Validate(const std::vector<ParamRange>& ranges, const SystemPtr& nominal,
              const AttractorSet& attractors, const LabelerOptions& labeler) {
  std::vector<std::string> names;
  for (const Param& p : nominal->Params()) names.push_back(p.name);
  for (size_t i = 0; i < ranges.size(); ++i) {
    const ParamRange& r = ranges[i];
    const std::string item = std::string(kFlag) + " '" + FormatParamRange(r) + "'";
    if (std::find(names.begin(), names.end(), r.name) == names.end())
      throw InputError(item + ": unknown parameter '" + r.name + "'");
    if (!std::isfinite(r.lo) || !std::isfinite(r.hi))
      throw InputError(item + ": a bound is not a finite number");
    if (r.lo > r.hi) throw InputError(item + ": LO > HI");
    for (size_t j = 0; j < i; ++j)
      if (ranges[j].name == r.name) throw InputError(item + ": '" + r.name + "' given twice");
    for (double v : {r.lo, r.hi}) {
      try {
        WithParams(*nominal, {{r.name, v, ""}});
      } catch (const InputError& e) {
        throw InputError(item + ": the system refuses " + r.name + "=" + ShortestNumber(v) + ": " +
                         e.what());
      }
    }
  }
  if (ranges.empty() || ranges.size() > 10) return;
  // Every corner of the box: the attractors must persist there.
  for (uint32_t corner = 0; corner < (1u << ranges.size()); ++corner) {
    std::vector<Param> values;
    for (size_t i = 0; i < ranges.size(); ++i)
      values.push_back({ranges[i].name, (corner >> i) & 1 ? ranges[i].hi : ranges[i].lo, ""});
    try {
      ContinueAttractors(WithParams(*nominal, values), attractors, labeler.integrator);
    } catch (const InputError& e) {
      throw InputError(std::string(kFlag) + ": the system refuses " + Where(values) + ": " +
                       e.what());
    } catch (const std::runtime_error& e) {
      throw InputError(std::string(kFlag) + ": at " + Where(values) + " " + e.what());
    }
  }
}

}  // namespace attractor
