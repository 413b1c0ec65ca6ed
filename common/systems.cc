#include "common/systems.h"

#include "common/duffing.h"
#include "common/errors.h"
#include "common/system_file.h"

namespace attractor {

std::vector<std::string> SystemNames() { return {"duffing"}; }

SystemPtr MakeSystem(const std::string& name, const std::map<std::string, double>& params) {
  if (IsSystemFile(name)) return LoadSystemFile(name, params);
  if (name == "duffing") return std::make_shared<Duffing>(params);
  throw InputError("unknown system '" + name + "' (known: duffing, or a system file: a path "
                   "ending in .toml)");
}

}  // namespace attractor
