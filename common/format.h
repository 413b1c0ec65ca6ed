// Number formatting for messages and tables (header-only).
#pragma once

#include <charconv>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <string>

namespace attractor {

// printf-style formatting of one double, e.g. Fmt("%.4f", v).
inline std::string Fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

// printf-style formatting of any arguments (checked by the compiler), e.g.
// Printf("%-6s %6d", name, period).
[[gnu::format(printf, 1, 2)]] inline std::string Printf(const char* format, ...) {
  char buf[512];
  va_list args;
  va_start(args, format);
  std::vsnprintf(buf, sizeof buf, format, args);
  va_end(args);
  return buf;
}

// The shortest text that reads back as exactly v; "null" if v is not finite.
inline std::string ShortestNumber(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// "42 s", "3 min 5 s"; "?" if not finite.
inline std::string DurationText(double seconds) {
  if (!std::isfinite(seconds)) return "?";
  if (seconds < 60) return Fmt("%.0f s", seconds);
  return Fmt("%.0f min ", std::floor(seconds / 60)) + Fmt("%.0f s", std::fmod(seconds, 60));
}

}  // namespace attractor
