// Construction of systems by name, the one place that knows every system.
// A second built-in system is a new file plus one line in systems.cc; any
// other system is a system file (common/system_file.h).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "common/dynamical_system.h"

namespace attractor {

// Names of the built-in systems accepted by MakeSystem.
std::vector<std::string> SystemNames();

// Builds the named built-in system, or loads a system file when
// IsSystemFile(name) (a path ending in .toml or containing '/'), with
// parameters overridden by name. Throws InputError on an unknown system, an
// unreadable or bad system file, an unknown parameter or a bad value.
SystemPtr MakeSystem(const std::string& name, const std::map<std::string, double>& params = {});

}  // namespace attractor
