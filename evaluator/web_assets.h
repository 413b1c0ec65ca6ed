// The dashboard's page, script, style and the vendored uPlot (evaluator/web/),
// compiled into the binary by evaluator/web/embed.cmake.
#pragma once

#include <cstddef>
#include <vector>

namespace attractor::dashboard {

struct WebAsset {
  const char* url;   // e.g. "/", "/app.js", "/vendor/uPlot.iife.min.js"
  const char* type;  // Content-Type
  const unsigned char* data;
  std::size_t size;
};
// Every embedded file.
const std::vector<WebAsset>& WebAssets();

}  // namespace attractor::dashboard
