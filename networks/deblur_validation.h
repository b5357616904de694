#pragma once
// train-deblur's validation: PSNR of N0 and Ng on the held-out training views, with Ng fed a
// fixed proxy, the blurry image and (bootstrap) the field's render. Internal to networks/.

#include <cstdint>

#include "core/json_config.h"
#include "networks/deblur_data.h"
#include "networks/deblur_training.h"
#include "networks/nafnet.h"

namespace wsnerf::deblur {

// results.json's "validation": the rule, the columns, their means overall and per split, and
// one row per view.
Json Validate(const DeblurData& data, NafNetImpl& n0, NafNetImpl& ng,
              const DeblurTrainingOptions& o, uint64_t seed, double* seconds);

}  // namespace wsnerf::deblur
