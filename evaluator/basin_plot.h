// `basins plot`: x-x' slices of a basin model at several phases, coloured by
// the model's classifier on a raster, with the attractors drawn on top (each
// attractor's orbit over its period as a thin line and, as dots, the orbit's
// points at the slice's phase), rendered by gnuplot (pngcairo terminal) run as
// a subprocess. The raster is also written as CSV "phi,x,v,label,name".
// Thread safety: none needed (one call at a time); uses a temporary directory
// of its own, removed afterwards.
#pragma once

#include <iosfwd>
#include <string>

#include "common/config.h"

namespace attractor {

struct BasinsPlotCommand {
  SystemConfig system;
  std::string path;      // model file
  std::string out_path;  // PNG, written atomically (temp name, rename)
  // CSV of the raster; empty: out_path with its extension replaced by ".csv".
  std::string csv_path;
  int slices = 4;        // phases 2 pi k / slices, k in [0, slices)
  int resolution = 300;  // raster points per axis of each slice
  std::string gnuplot = "gnuplot";  // program, looked up on PATH
};
// Throws InputError on bad options, a model that does not load, or a missing
// gnuplot (one line, naming the package); std::runtime_error when gnuplot
// fails (with its first error line).
void RunBasinsPlot(const BasinsPlotCommand& command, std::ostream& out);

}  // namespace attractor
