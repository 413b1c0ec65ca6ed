// Errors raised on bad user input (flags, config files, parameter values,
// files). Executables catch InputError, print its one-line message and exit 2.
#pragma once

#include <stdexcept>
#include <string>

namespace attractor {

class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace attractor
