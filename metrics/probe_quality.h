#pragma once
// The quality score Q of the WS-NeRF reward (SPEC 6 "Reward": R_t = Q(S_probe^t) - Q(S_probe^t-1))
// over a fixed set of probe views, oriented so that higher is better and deterministic (the same
// images give bit-identical Q: no sampling, no threads racing on a sum).
//   niqe       the 36 NIQE features of every block of every image are pooled into one mean and
//              covariance, Q = -distance to the pristine model. One 192x128 view holds only two
//              96-blocks (a rank-1 covariance); pooling several views, or a smaller block size
//              with a model fitted at that size (FitNiqeModel / `wsnerf niqe-fit --block-size`),
//              is what makes the covariance usable. With one image, Q = -Niqe(image).
//   arniqa     mean over the images of Arniqa::Score (already higher-is-better).
//   onnx:FILE  mean over the images of OnnxNriqa::Quality (the model's orientation applied).

#include <ATen/ATen.h>

#include <memory>
#include <string>
#include <vector>

#include "core/json_config.h"

namespace wsnerf {

struct ProbeQualityOptions {
  // "niqe" | "arniqa" | "onnx:FILE"
  std::string scorer = "niqe";
  // NIQE pristine model (.mat of the official release or a niqe-fit .json); "" = the official
  // niqe_modelparameters.mat from models_dir.
  std::string niqe_model;
  // Full-scale block side; must match the block size the model was fitted at (96 for the official
  // model; a niqe-fit JSON records its own, and its gray conversion, which is then used too).
  int niqe_block_size = 96;
  // Folder of weight files (niqe_modelparameters.mat, arniqa_koniq.onnx), already resolved.
  std::string models_dir;
  void Check() const;
};

class ProbeQuality {
 public:
  // Loads the scorer's model; UserError/FileError when it is missing or does not fit the options.
  explicit ProbeQuality(const ProbeQualityOptions& options);

  // images: HxWx3 sRGB in [0,1], all the same size, at least one. Throws UserError for images
  // NIQE cannot score (smaller than one block, constant, no block with defined features).
  double Score(const std::vector<at::Tensor>& images) const;

  // {"scorer", "orientation", "pooling", and per scorer: "model" {"file","sha256"},
  //  "block_size", "model_block_size", "gray" | the ARNIQA / ONNX record}
  Json record() const;

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
};

}  // namespace wsnerf
