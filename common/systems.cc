#include "common/systems.h"

#include "common/duffing.h"
#include "common/errors.h"

namespace attractor {

std::vector<std::string> SystemNames() { return {"duffing"}; }

SystemPtr MakeSystem(const std::string& name, const std::map<std::string, double>& params) {
  if (name == "duffing") return std::make_shared<Duffing>(params);
  throw InputError("unknown system '" + name + "' (known: duffing)");
}

}  // namespace attractor
