#pragma once
// The one spelling of an external method's name: "external:<name>" runs the official code of
// <name> through baselines_adapters/. Shared by the matrix, the runner, the tables and the
// adapters (which may not be built: hence here, not in baselines_adapters/).

#include <string>

#include "core/error.h"

namespace wsnerf {

inline constexpr const char* kExternalPrefix = "external:";

inline bool IsExternalMethod(const std::string& method) {
  return method.rfind(kExternalPrefix, 0) == 0;
}

// "external:<name>" -> <name>; UserError unless the method is external:<name>.
inline std::string ExternalAdapterName(const std::string& method) {
  const size_t prefix = std::string(kExternalPrefix).size();
  WSNERF_USER_CHECK(IsExternalMethod(method) && method.size() > prefix, "'", method,
                    "' is not an external method (expected external:<name>)");
  return method.substr(prefix);
}

}  // namespace wsnerf
