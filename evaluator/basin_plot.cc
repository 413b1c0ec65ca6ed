#include "evaluator/basin_plot.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include "common/atomic_file.h"
#include "common/basins/basin_grid.h"
#include "common/basins/basin_model.h"
#include "common/errors.h"
#include "common/format.h"
#include "common/integrator.h"
#include "common/proto_convert.h"
#include "common/systems.h"
#include "evaluator/gnuplot.h"

namespace attractor {
namespace {

const char* kColours[] = {"#4477aa", "#ee6677", "#228833", "#ccbb44", "#66ccee", "#aa3377"};

}  // namespace

void RunBasinsPlot(const BasinsPlotCommand& command, std::ostream& out) {
  if (command.slices < 1 || command.slices > 16)
    throw InputError("slices must be in [1, 16], got " + std::to_string(command.slices));
  if (command.resolution < 2 || command.resolution > 2000)
    throw InputError("resolution must be in [2, 2000], got " + std::to_string(command.resolution));
  if (command.out_path.empty()) throw InputError("--out PNG is required");
  SystemPtr system = BuildSystem(command.system);
  const pb::SystemSpec expected = ToProto(*system, system->DefaultDomain());
  const pb::BasinModel model = LoadBasinModel(command.path, &expected);
  if (system->Dim() != 2)
    throw InputError("basins plot needs a system with a 2-d state; " + system->Name() + " has " +
                     std::to_string(system->Dim()) + " variables");
  const std::string gnuplot = FindGnuplot(command.gnuplot);
  CheckWritableDirectory(command.out_path);
  std::filesystem::path csv_path = command.csv_path;
  if (csv_path.empty())
    csv_path = std::filesystem::path(command.out_path).replace_extension(".csv");
  CheckWritableDirectory(csv_path.string());

  auto classifier = MakeClassifier(model);
  const AttractorSet& set = classifier->attractors();
  const GridSpec grid = GridFromProto(model.grid());
  const Interval& xi = grid.domain[0];
  const Interval& vi = grid.domain[1];
  // An autonomous system has no phase: one slice.
  const bool forced = system->Forced();
  const int od = system->ObsDim(), slices = forced ? command.slices : 1;
  const Interval pi = forced ? grid.domain[2] : Interval{"phi", 0.0, 0.0, true};
  const std::vector<std::string> vars = system->Variables();
  const int n = command.resolution, k = static_cast<int>(set.attractors.size());
  TempDir tmp;

  // Raster, one data file per slice ("x v label", blank line per x row).
  std::string csv = (forced ? "phi," : "") + vars[0] + "," + vars[1] + ",label,name\n";
  std::vector<double> obs(static_cast<size_t>(n) * n * od);
  std::vector<int> labels(static_cast<size_t>(n) * n);
  std::vector<double> phis;
  for (int s = 0; s < slices; ++s) {
    const double phi = pi.lo + (pi.hi - pi.lo) * s / slices;
    phis.push_back(phi);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        double* o = &obs[(static_cast<size_t>(i) * n + j) * od];
        o[0] = xi.lo + (xi.hi - xi.lo) * i / (n - 1);
        o[1] = vi.lo + (vi.hi - vi.lo) * j / (n - 1);
        if (forced) o[2] = phi;
      }
    classifier->Classify(obs, labels);
    std::ofstream data(tmp / ("slice" + std::to_string(s) + ".dat"));
    char line[160];
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        const double* o = &obs[(static_cast<size_t>(i) * n + j) * od];
        const int l = labels[static_cast<size_t>(i) * n + j];
        std::snprintf(line, sizeof line, "%.6g %.6g %d\n", o[0], o[1], l);
        data << line;
        if (forced) csv += Printf("%.6g,", phi);
        csv += Printf("%.6g,%.6g,%d,%s\n", o[0], o[1], l,
                      l == kUndecided ? "undecided" : set.attractors[l].name.c_str());
      }
      data << "\n";
    }
    if (!data) throw std::runtime_error("cannot write the plot data");
  }

  // Orbits: each attractor from its stroboscopic points (phase 0) over its
  // period, sampled finely (line) and at every slice phase (dots).
  const double omega = system->ForcingFrequency();
  const double period = system->SamplingPeriod();
  BatchIntegrator integrator(system);
  const int samples = 200;
  for (int a = 0; a < k; ++a) {
    const Attractor& att = set.attractors[a];
    std::ofstream line_file(tmp / ("orbit" + std::to_string(a) + ".dat"));
    std::vector<std::ofstream> dots;
    for (int s = 0; s < slices; ++s)
      dots.emplace_back(tmp / ("dots" + std::to_string(a) + "_" + std::to_string(s) + ".dat"));
    std::vector<double> x = att.points[0];
    const double zero = 0.0;
    auto advance = [&](std::vector<double>& state, double phase, double duration) {
      integrator.Advance(state, std::span<const double>(&phase, 1),
                         std::span<const double>(&zero, 1), duration);
    };
    // Per forcing period (each starting at phase 0): the samples, then the
    // points at the slice phases in order.
    // A limit cycle (autonomous): its sampled loop; its first point as the dot.
    if (att.cycle_time > 0.0) {
      for (const auto& q : att.points) line_file << q[0] << " " << q[1] << "\n";
      line_file << x[0] << " " << x[1] << "\n";
      for (auto& d : dots) d << x[0] << " " << x[1] << "\n";
      continue;
    }
    // A fixed point (period 0): the point itself, at every slice.
    if (att.period == 0) {
      line_file << x[0] << " " << x[1] << "\n";
      for (auto& d : dots) d << x[0] << " " << x[1] << "\n";
    }
    for (int p = 0; p < att.period; ++p) {
      const std::vector<double> start = x;
      for (int i = 0; i < samples; ++i) {
        line_file << x[0] << " " << x[1] << "\n";
        advance(x, 2.0 * M_PI * i / samples, period / samples);
      }
      std::vector<double> y = start;
      double t = 0.0;
      for (int s = 0; s < slices; ++s) {
        const double target = forced ? (phis[s] - pi.lo) / omega : 0.0;
        if (target > t) advance(y, omega * t, target - t);
        t = target;
        dots[s] << y[0] << " " << y[1] << "\n";
      }
    }
    line_file << x[0] << " " << x[1] << "\n";
  }

  // Script: a grid of slices, one legend entry per attractor.
  const int cols = static_cast<int>(std::ceil(std::sqrt(slices)));
  const int rows = (slices + cols - 1) / cols;
  const std::string png_tmp = command.out_path + ".tmp." + std::to_string(getpid()) + ".png";
  std::ostringstream gp;
  gp << "set terminal pngcairo size " << 520 * cols << "," << 480 * rows
     << " font 'sans,10'\nset output " << GnuplotQuoted(png_tmp) << "\n"
     << "set palette defined (-1 '#bbbbbb'";
  for (int a = 0; a < k; ++a) gp << ", " << a << " '" << kColours[a % 6] << "'";
  gp << ")\nset cbrange [-1:" << std::max(k - 1, 0) << "]\nunset colorbox\n"
     << "set xrange [" << xi.lo << ":" << xi.hi << "]\nset yrange [" << vi.lo << ":" << vi.hi
     << "]\nset xlabel " << GnuplotQuoted(vars[0]) << "\nset ylabel "
     << GnuplotQuoted(vars[1] == "v" ? "x'" : vars[1]) << "\nset key top right opaque\n"
     << "set multiplot layout " << rows << "," << cols << " title "
     << GnuplotQuoted("basins of attraction (" + model.classifier_kind() + " classifier)") << "\n";
  for (int s = 0; s < slices; ++s) {
    const std::string title = forced ? Printf("phi = %.3f", phis[s]) : system->Name();
    gp << "set title " << GnuplotQuoted(title) << "\nplot "
       << GnuplotQuoted(tmp / ("slice" + std::to_string(s) + ".dat")) << " with image notitle";
    for (int a = 0; a < k; ++a) {
      gp << ", " << GnuplotQuoted(tmp / ("orbit" + std::to_string(a) + ".dat"))
         << " with lines lw 1 lc rgb '#000000' notitle, "
         << GnuplotQuoted(tmp / ("dots" + std::to_string(a) + "_" + std::to_string(s) + ".dat"))
         << " with points pt 7 ps 2.2 lc rgb '#000000' notitle, "
         << GnuplotQuoted(tmp / ("dots" + std::to_string(a) + "_" + std::to_string(s) + ".dat"))
         << " with points pt 7 ps 1.3 lc rgb '" << kColours[a % 6] << "' title "
         << GnuplotQuoted(set.attractors[a].name + " basin; orbit, point at this phase");
    }
    gp << "\n";
  }
  gp << "unset multiplot\nset output\n";
  RunGnuplot(gnuplot, gp.str(), tmp, png_tmp, command.out_path);
  WriteFileAtomically(csv_path.string(), csv);
  out << "wrote '" << command.out_path << "' (" << slices << " slices, " << n << "x" << n
      << " " << model.classifier_kind() << " raster) and '" << csv_path.string() << "'\n";
}

}  // namespace attractor
