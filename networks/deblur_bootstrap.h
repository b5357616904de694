#pragma once
// Ng's "bootstrap" render input (DeepDeblurRF's procedure): one radiance field per training
// scene fitted to N0's outputs, whose renders of the training views Ng is trained with.
// Internal to networks/.

#include <cstdint>
#include <string>

#include "core/json_config.h"
#include "engine/trainer/train_options.h"
#include "networks/deblur_data.h"
#include "networks/deblur_training.h"
#include "networks/nafnet.h"

namespace wsnerf::deblur {

// The bootstrap_trainer JSON over TrainerOptions' defaults, checked.
TrainerOptions BootstrapTrainerOptions(const Json& json);

// Fits one radiance field per training scene to N0's outputs and stores the renders of its
// training views in DeblurView::render; each scene's renders are cached under OUT/bootstrap/.
// Returns results.json's record per scene (render PSNR against the GT, cache file, sha256).
Json BootstrapRenders(DeblurData* data, NafNetImpl& n0, const DeblurTrainingOptions& o,
                      uint64_t seed, const std::string& dir, double* seconds);

}  // namespace wsnerf::deblur
