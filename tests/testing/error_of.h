// The message of the InputError a callable throws, "" if it throws none (the
// unit tests' way to assert on one-line errors).
#pragma once

#include <string>

#include "common/errors.h"

namespace attractor::testing {

template <typename F>
std::string ErrorOf(F f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace attractor::testing
