#pragma once
// Where weight files come from (SPEC section 7): named on the command line or found in the
// models folder (--models DIR or $WSNERF_MODELS). Nothing is ever downloaded.

#include <optional>
#include <string>
#include <vector>

#include "core/json_config.h"

namespace wsnerf {

struct KnownWeight {
  const char* file_name;  // e.g. "lpips_alex.safetensors"
  const char* used_by;    // e.g. "LPIPS (alex)"
};
const std::vector<KnownWeight>& KnownWeights();

// `option` when non-empty, else $WSNERF_MODELS, else "".
std::string ResolveModelsDir(const std::string& option);
// Path of models_dir/file_name when that file exists.
std::optional<std::string> FindWeightFile(const std::string& models_dir,
                                          const std::string& file_name);

// What a result records about the weights a component used:
// {"file": path, "sha256": hex} or the strings "absent" / "random-init".
Json WeightsRecord(const std::optional<std::string>& path);
Json WeightsRecordRandomInit(uint64_t seed);

}  // namespace wsnerf
