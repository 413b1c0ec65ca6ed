// Construction of systems by name, the one place that knows every system.
// A second system is a new file plus one line in systems.cc.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "common/dynamical_system.h"

namespace attractor {

// Names accepted by MakeSystem.
std::vector<std::string> SystemNames();

// Builds the named system with parameters overridden by name. Throws
// InputError on an unknown system, an unknown parameter or a bad value.
SystemPtr MakeSystem(const std::string& name, const std::map<std::string, double>& params = {});

}  // namespace attractor
