// The Python module's C++ part, attractor_selection._core (pybind11): thin
// bindings over common/ and the learner's command line; the Python package
// (attractor_selection/__init__.py) adds docstrings, spaces and keyword
// arguments. Long calls release the GIL. InputError becomes ValueError.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <iostream>
#include <mutex>
#include <sstream>
#include <streambuf>

#include "common/basins/basin_model.h"
#include "common/basins/build.h"
#include "common/basins/reward_basins.h"
#include "common/cli/run_main.h"
#include "common/config.h"
#include "common/errors.h"
#include "common/labeler.h"
#include "common/rollout/vector_env.h"
#include "common/run/run_dir.h"
#include "common/systems.h"
#include "evaluator/commands.h"
#include "learner/learner_cli.h"

namespace py = pybind11;
using namespace attractor;

namespace {

using Array = py::array_t<double, py::array::c_style>;

// The system of a name or file with parameter overrides.
SystemConfig SystemOf(const std::string& system, const std::map<std::string, double>& params) {
  SystemConfig c;
  c.name = system;
  c.params = params;
  return c;
}

// arr as a C-contiguous float64 array of shape (rows, cols) (a 1-d array of
// rows values when cols is 1), or ValueError naming what and the shape found.
Array Checked(const py::array& arr, const char* what, py::ssize_t rows, py::ssize_t cols) {
  const char kind = arr.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw py::value_error(std::string(what) + ": expected a real number array, got dtype " +
                          std::string(py::str(arr.dtype())));
  const bool ok = (cols == 1 && arr.ndim() == 1 && arr.shape(0) == rows) ||
                  (arr.ndim() == 2 && arr.shape(0) == rows && arr.shape(1) == cols) ||
                  (rows < 0 && arr.ndim() == 2 && arr.shape(1) == cols);
  if (!ok) {
    std::string shape = "(";
    for (py::ssize_t d = 0; d < arr.ndim(); ++d)
      shape += (d ? ", " : "") + std::to_string(arr.shape(d));
    shape += arr.ndim() == 1 ? ",)" : ")";
    const std::string n = rows < 0 ? "n" : std::to_string(rows);
    throw py::value_error(std::string(what) + ": expected shape (" + n +
                          (cols == 1 && rows >= 0 ? ",)" : ", " + std::to_string(cols) + ")") +
                          ", got " + shape);
  }
  return Array::ensure(arr);
}

// A copy of v as a new numpy array.
template <class T, class S>
py::array_t<T> Copy(std::span<const S> v) {
  py::array_t<T> out(static_cast<py::ssize_t>(v.size()));
  T* p = out.mutable_data();
  for (size_t i = 0; i < v.size(); ++i) p[i] = static_cast<T>(v[i]);
  return out;
}

// The Python VectorEnv's C++ object: the environment plus what the reward
// and verification need (kept alive with it).
class PyVectorEnv {
 public:
  PyVectorEnv(const std::string& system, const std::map<std::string, double>& params, int n,
              double bound, const std::string& source, const std::string& target, uint64_t seed,
              const std::string& reward, const std::string& basin_model, double dt, double t1,
              double t2, std::optional<double> impulse_budget,
              const std::vector<std::string>& state_limits, double limit_penalty,
              std::optional<double> slew_limit, const std::string& bound_schedule,
              const std::string& autoreset) {
    if (n < 1 || n > 1000000)
      throw InputError("num_envs must be in [1, 1000000], got " + std::to_string(n));
    if (autoreset != "next-step" && autoreset != "disabled")
      throw InputError("autoreset must be next-step or disabled, got '" + autoreset + "'");
    const SystemConfig sc = SystemOf(system, params);
    SystemPtr sys = BuildSystem(sc);
    EpisodeConfig ep;
    ep.bound = bound;
    ep.dt = dt;
    ep.t1 = t1;
    ep.t2 = t2;
    ep.domain = ResolveDomain(*sys, sc);
    ep.reward = reward == "model" ? "" : reward;
    Constraints& c = ep.constraints;
    c.impulse_budget = impulse_budget;
    c.slew_limit = slew_limit;
    c.limit_penalty = limit_penalty;
    for (const std::string& text : state_limits) c.state_limits.push_back(ParseStateLimit(text));
    if (!bound_schedule.empty()) c.bound_schedule = ParseBoundSchedule(bound_schedule);
    Validate(c, *sys);
    basins_ = std::make_unique<RewardBasins>(PrepareRewardBasins(sc, basin_model));
    const AttractorSet& set = basins_->classifier->attractors();
    ep.from = set.Require(source, "initial");
    ep.to = set.Require(target, "target");
    Validate(ep, *sys, set);
    for (const Attractor& a : set.attractors) names_.push_back(a.name);
    for (const Interval& iv : ep.domain) obs_names_.push_back(iv.name);
    env_ = std::make_unique<VectorEnv>(
        sys, basins_->For(ep.reward), ep, n, seed,
        autoreset == "next-step" ? AutoReset::kNextStep : AutoReset::kDisabled, sc.integrator);
  }

  py::tuple Reset(std::optional<uint64_t> seed) {
    {
      py::gil_scoped_release release;
      env_->Reset(seed ? &*seed : nullptr);
    }
    return py::make_tuple(Observations(), Info());
  }

  py::tuple Step(const py::array& actions) {
    const Array a = Checked(actions, "actions", env_->size(), 1);
    {
      py::gil_scoped_release release;
      env_->Step(std::span<const double>(a.data(), env_->size()));
    }
    return py::make_tuple(Observations(), Copy<double>(env_->rewards()),
                          Copy<bool>(env_->terminated()), Copy<bool>(env_->truncated()), Info());
  }

  // Ground truth of the current observations (the verification).
  py::array_t<int> Verify() {
    std::vector<int> labels(env_->size());
    {
      py::gil_scoped_release release;
      basins_->truth->Classify(env_->observations(), labels);
    }
    return Copy<int>(std::span<const int>(labels));
  }

  int size() const { return env_->size(); }
  int obs_dim() const { return env_->obs_dim(); }
  const EpisodeConfig& config() const { return env_->config(); }
  const std::vector<std::string>& attractor_names() const { return names_; }
  const std::vector<std::string>& observation_names() const { return obs_names_; }
  const std::string& basin_model_path() const { return basins_->path; }

 private:
  py::array_t<double> Observations() const {
    py::array_t<double> out({env_->size(), env_->obs_dim()});
    std::copy(env_->observations().begin(), env_->observations().end(), out.mutable_data());
    return out;
  }
  py::dict Info() const {
    const EnvBatch& b = env_->batch();
    const int n = env_->size();
    std::vector<double> applied(n), impulse(n);
    std::vector<uint8_t> reached(n), violated(n);
    std::vector<int> steps(n);
    for (int i = 0; i < n; ++i) {
      applied[i] = b.applied_action(i);
      impulse[i] = b.impulse(i);
      reached[i] = b.reached(i);
      violated[i] = b.limit_violated(i);
      steps[i] = b.steps(i);
    }
    py::dict info;
    info["episode_seed"] = Copy<uint64_t>(env_->episode_seeds());
    info["applied_action"] = Copy<double>(std::span<const double>(applied));
    info["impulse"] = Copy<double>(std::span<const double>(impulse));
    info["reached"] = Copy<bool>(std::span<const uint8_t>(reached));
    info["limit_violated"] = Copy<bool>(std::span<const uint8_t>(violated));
    info["control_steps"] = Copy<int>(std::span<const int>(steps));
    return info;
  }

  std::unique_ptr<RewardBasins> basins_;
  std::unique_ptr<VectorEnv> env_;
  std::vector<std::string> names_, obs_names_;
};

// A basin model file and its classifier.
class PyBasinModel {
 public:
  explicit PyBasinModel(const std::string& path)
      : model_(LoadBasinModel(path, nullptr)), classifier_(MakeClassifier(model_)) {
    for (const Attractor& a : classifier_->attractors().attractors) names_.push_back(a.name);
  }
  py::array_t<int> Classify(const py::array& states) {
    const int d = model_.system().domain_size();
    const Array s = Checked(states, "states", -1, d);
    const py::ssize_t n = s.shape(0);
    std::vector<int> labels(n);
    {
      py::gil_scoped_release release;
      std::lock_guard lock(mutex_);  // classifiers are not thread-safe
      classifier_->Classify(std::span<const double>(s.data(), n * d), labels);
    }
    return Copy<int>(std::span<const int>(labels));
  }
  const std::vector<std::string>& attractor_names() const { return names_; }
  int dimension() const { return model_.system().domain_size(); }
  std::string system() const { return model_.system().name(); }

 private:
  pb::BasinModel model_;
  std::unique_ptr<BasinClassifier> classifier_;
  std::vector<std::string> names_;
  std::mutex mutex_;
};

// A policy file acting under bound: actions = clip(bound * network(scaled obs)).
class PyPolicy {
 public:
  PyPolicy(const std::string& path, const std::string& system,
           const std::map<std::string, double>& params, double bound)
      : bound_(bound) {
    const SystemConfig sc = SystemOf(system, params);
    SystemPtr sys = BuildSystem(sc);
    const Domain domain = ResolveDomain(*sys, sc);
    policy_ = std::make_unique<MlpPolicy>(LoadPolicyFor(path, *sys, domain));
    obs_dim_ = sys->ObsDim();
    if (!(std::isfinite(bound) && bound > 0))
      throw InputError("bound must be a finite number > 0, got " + std::to_string(bound));
  }
  py::array_t<double> Act(const py::array& obs) {
    const Array o = Checked(obs, "obs", -1, obs_dim_);
    const py::ssize_t n = o.shape(0);
    py::array_t<double> out(n);
    {
      py::gil_scoped_release release;
      std::lock_guard lock(mutex_);  // Act reuses the network's workspace
      std::span<double> a(out.mutable_data(), n);
      policy_->Act(std::span<const double>(o.data(), n * obs_dim_), obs_dim_, a);
      for (double& v : a) v = std::clamp(bound_ * v, -bound_, bound_);
    }
    return out;
  }
  double bound() const { return bound_; }
  int obs_dim() const { return obs_dim_; }
  std::vector<int> layer_sizes() const { return policy_->network().sizes(); }

 private:
  double bound_;
  int obs_dim_ = 0;
  std::unique_ptr<MlpPolicy> policy_;
  std::mutex mutex_;
};

// Ground-truth labels of states (n x ObsDim) of a system.
py::array_t<int> GroundTruthLabels(const std::string& system,
                                   const std::map<std::string, double>& params,
                                   const py::array& states) {
  const SystemConfig sc = SystemOf(system, params);
  SystemPtr sys = BuildSystem(sc);
  const int d = sys->ObsDim();
  const Array s = Checked(states, "states", -1, d);
  const py::ssize_t n = s.shape(0);
  std::vector<int> labels(n);
  {
    py::gil_scoped_release release;
    DiscoveryOptions discovery;
    discovery.integrator = sc.integrator;
    GroundTruthLabeler truth(sys, DiscoverAttractors(sys, discovery));
    truth.Classify(std::span<const double>(s.data(), n * d), labels);
  }
  return Copy<int>(std::span<const int>(labels));
}

// `attractor-evaluator attractors --json` as text.
std::string AttractorsJson(const std::string& system, const std::map<std::string, double>& params,
                           int samples, uint64_t seed) {
  AttractorsCommand command;
  command.system = SystemOf(system, params);
  command.samples = samples;
  command.seed = seed;
  command.json = true;
  std::ostringstream out;
  py::gil_scoped_release release;
  RunAttractors(command, out);
  return out.str();
}

// A stream buffer that writes through to another and keeps the last line.
class TeeLastLine : public std::streambuf {
 public:
  explicit TeeLastLine(std::streambuf* through) : through_(through) {}
  std::string last_line() const { return last_.empty() ? previous_ : last_; }

 protected:
  int overflow(int c) override {
    if (c == EOF) return 0;
    if (c == '\n') {
      if (!current_.empty()) previous_ = current_;
      last_ = current_;
      current_.clear();
    } else {
      current_ += static_cast<char>(c);
    }
    return through_->sputc(static_cast<char>(c));
  }
  int sync() override { return through_->pubsync(); }

 private:
  std::streambuf* through_;
  std::string current_, last_, previous_;
};

// attractor-learner's command line in this process: (exit status, its
// stdout, its last stderr line). stderr goes on to the terminal as it comes;
// SIGINT stops the run as in the executable, and Python's handlers are back
// afterwards. One command at a time (std::cout is redirected meanwhile).
py::tuple RunLearner(const std::vector<std::string>& args) {
  static std::mutex mutex;
  std::vector<const char*> argv = {"attractor-learner"};
  for (const std::string& a : args) argv.push_back(a.c_str());
  std::ostringstream out;
  TeeLastLine err(std::cerr.rdbuf());
  int status = 0;
  {
    py::gil_scoped_release release;
    std::lock_guard lock(mutex);
    struct sigaction old_int {
    }, old_term{}, old_alarm{};
    sigaction(SIGINT, nullptr, &old_int);
    sigaction(SIGTERM, nullptr, &old_term);
    sigaction(SIGALRM, nullptr, &old_alarm);
    cli::ClearStopFlag();
    std::streambuf* cout_buf = std::cout.rdbuf(out.rdbuf());
    std::streambuf* cerr_buf = std::cerr.rdbuf(&err);
    status = learner::RunLearnerCommandLine(static_cast<int>(argv.size()), argv.data());
    std::cout.rdbuf(cout_buf);
    std::cerr.rdbuf(cerr_buf);
    cli::ClearStopFlag();  // no shutdown alarm left armed in Python
    sigaction(SIGINT, &old_int, nullptr);
    sigaction(SIGTERM, &old_term, nullptr);
    sigaction(SIGALRM, &old_alarm, nullptr);
  }
  return py::make_tuple(status, out.str(), err.last_line());
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "C++ core of attractor_selection (use the package, not this module)";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });

  py::class_<PyVectorEnv>(m, "VectorEnv")
      .def(py::init<const std::string&, const std::map<std::string, double>&, int, double,
                    const std::string&, const std::string&, uint64_t, const std::string&,
                    const std::string&, double, double, double, std::optional<double>,
                    const std::vector<std::string>&, double, std::optional<double>,
                    const std::string&, const std::string&>(),
           py::arg("system"), py::arg("params"), py::arg("num_envs"), py::arg("bound"),
           py::arg("source"), py::arg("target"), py::arg("seed"), py::arg("reward"),
           py::arg("basin_model"), py::arg("dt"), py::arg("t1"), py::arg("t2"),
           py::arg("impulse_budget"), py::arg("state_limits"), py::arg("limit_penalty"),
           py::arg("slew_limit"), py::arg("bound_schedule"), py::arg("autoreset"),
           py::call_guard<py::gil_scoped_release>())
      .def("reset", &PyVectorEnv::Reset, py::arg("seed") = py::none())
      .def("step", &PyVectorEnv::Step, py::arg("actions"))
      .def("verify", &PyVectorEnv::Verify)
      .def_property_readonly("num_envs", &PyVectorEnv::size)
      .def_property_readonly("obs_dim", &PyVectorEnv::obs_dim)
      .def_property_readonly("bound", [](const PyVectorEnv& e) { return e.config().bound; })
      .def_property_readonly("dt", [](const PyVectorEnv& e) { return e.config().dt; })
      .def_property_readonly("source", [](const PyVectorEnv& e) { return e.config().from; })
      .def_property_readonly("target", [](const PyVectorEnv& e) { return e.config().to; })
      .def_property_readonly("max_control_steps",
                             [](const PyVectorEnv& e) { return MaxControlSteps(e.config()); })
      .def_property_readonly("domain",
                             [](const PyVectorEnv& e) {
                               std::vector<std::pair<double, double>> d;
                               for (const Interval& iv : e.config().domain)
                                 d.emplace_back(iv.lo, iv.hi);
                               return d;
                             })
      .def_property_readonly("attractor_names", &PyVectorEnv::attractor_names)
      .def_property_readonly("observation_names", &PyVectorEnv::observation_names)
      .def_property_readonly("basin_model_path", &PyVectorEnv::basin_model_path);

  py::class_<PyBasinModel>(m, "BasinModel")
      .def(py::init<const std::string&>(), py::arg("path"),
           py::call_guard<py::gil_scoped_release>())
      .def("classify", &PyBasinModel::Classify, py::arg("states"))
      .def_property_readonly("attractor_names", &PyBasinModel::attractor_names)
      .def_property_readonly("dimension", &PyBasinModel::dimension)
      .def_property_readonly("system", &PyBasinModel::system);

  py::class_<PyPolicy>(m, "Policy")
      .def(py::init<const std::string&, const std::string&, const std::map<std::string, double>&,
                    double>(),
           py::arg("path"), py::arg("system"), py::arg("params"), py::arg("bound"),
           py::call_guard<py::gil_scoped_release>())
      .def("__call__", &PyPolicy::Act, py::arg("obs"))
      .def_property_readonly("bound", &PyPolicy::bound)
      .def_property_readonly("obs_dim", &PyPolicy::obs_dim)
      .def_property_readonly("layer_sizes", &PyPolicy::layer_sizes);

  m.def("policy_file_bound", [](const std::string& path) {
    const std::optional<double> bound = PolicyFileBound(path);
    if (!bound)
      throw InputError("'" + path +
                       "': no bound in the file name (policy-F<bound>.pb); give bound=");
    return *bound;
  });
  m.def("label", &GroundTruthLabels, py::arg("system"), py::arg("params"), py::arg("states"));
  m.def("attractors_json", &AttractorsJson, py::arg("system"), py::arg("params"),
        py::arg("samples"), py::arg("seed"));
  m.def("run_learner", &RunLearner, py::arg("args"));
}
