// train-deblur's options, their JSON and the request (networks/deblur_training.h).
#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/error.h"
#include "networks/deblur_common.h"
#include "networks/deblur_training.h"

namespace wsnerf {
namespace fs = std::filesystem;
using deblur::CheckNonNegative;

RenderInput ParseRenderInput(const std::string& name, const std::string& context) {
  return ParseEnum<RenderInput>(name, context);
}

const char* RenderInputName(RenderInput input) { return EnumName(input); }

void DeblurTrainingOptions::Check() const {
  n0.Check();
  ng.Check();
  WSNERF_USER_CHECK(n0.in_channels == 3, "n0.in_channels must be 3 (the blurry image), got ",
                    n0.in_channels);
  WSNERF_USER_CHECK(ng.in_channels == 6, "ng.in_channels must be 6 ([blurry, render]), got ",
                    ng.in_channels);
  WSNERF_USER_CHECK(n0_steps >= 1 && ng_steps >= 1, "n0_steps and ng_steps must be >= 1");
  WSNERF_USER_CHECK(batch_size >= 1 && batch_size <= 1024, "batch_size must be in [1, 1024]");
  const int64_t multiple = std::max(n0.PadMultiple(), ng.PadMultiple());
  WSNERF_USER_CHECK(crop_size >= multiple && crop_size % multiple == 0,
                    "crop_size must be a positive multiple of ", multiple,
                    " (2^levels of the networks), got ", crop_size);
  WSNERF_USER_CHECK(
      std::isfinite(lr) && lr > 0 && std::isfinite(lr_floor) && lr_floor >= 0 && lr_floor <= lr,
      "need lr > 0 and 0 <= lr_floor <= lr");
  CheckNonNegative(weight_decay, "weight_decay");
  WSNERF_USER_CHECK(beta1 >= 0 && beta1 < 1 && beta2 >= 0 && beta2 < 1,
                    "beta1/beta2 must be in [0, 1)");
  CheckNonNegative(grad_clip_norm, "grad_clip_norm");
  WSNERF_USER_CHECK(validation_every >= 2, "validation_every must be >= 2");
  proxy.Check();
  WSNERF_USER_CHECK(bootstrap_trainer.is_object(), "bootstrap_trainer must be an object");
  WSNERF_USER_CHECK(checkpoint_every >= 0 && log_every >= 1,
                    "checkpoint_every must be >= 0 and log_every >= 1");
  WSNERF_USER_CHECK(progress_interval_s >= 0, "progress_interval_s must be >= 0");
  WSNERF_USER_CHECK(device == "cpu" || device == "cuda", "device must be 'cpu' or 'cuda'");
}

Json DeblurTrainingOptionsToJson(const DeblurTrainingOptions& o) {
  const ProxyRenderOptions& p = o.proxy;
  return Json{{"n0", NafNetOptionsToJson(o.n0)},
              {"ng", NafNetOptionsToJson(o.ng)},
              {"n0_steps", o.n0_steps},
              {"ng_steps", o.ng_steps},
              {"batch_size", o.batch_size},
              {"crop_size", o.crop_size},
              {"lr", o.lr},
              {"lr_floor", o.lr_floor},
              {"weight_decay", o.weight_decay},
              {"beta1", o.beta1},
              {"beta2", o.beta2},
              {"grad_clip_norm", o.grad_clip_norm},
              {"augment", o.augment},
              {"validation_every", o.validation_every},
              {"render_input", RenderInputName(o.render_input)},
              {"proxy",
               {{"blur_sigma_max", p.blur_sigma_max},
                {"shift_max", p.shift_max},
                {"warp_max", p.warp_max},
                {"gain_max", p.gain_max},
                {"noise_std_max", p.noise_std_max}}},
              {"bootstrap_trainer", o.bootstrap_trainer},
              {"checkpoint_every", o.checkpoint_every},
              {"log_every", o.log_every},
              {"progress_interval_s", o.progress_interval_s},
              {"device", o.device}};
}

void ReadDeblurTrainingOptions(const Json& json, const std::string& context,
                               DeblurTrainingOptions* o) {
  JsonObjectReader reader(json, context);
  if (reader.Has("n0")) ReadNafNetOptions(json.at("n0"), context + ": n0", &o->n0);
  if (reader.Has("ng")) ReadNafNetOptions(json.at("ng"), context + ": ng", &o->ng);
  reader.Skip("n0");
  reader.Skip("ng");
  reader.Read("n0_steps", &o->n0_steps);
  reader.Read("ng_steps", &o->ng_steps);
  reader.Read("batch_size", &o->batch_size);
  reader.Read("crop_size", &o->crop_size);
  reader.Read("lr", &o->lr);
  reader.Read("lr_floor", &o->lr_floor);
  reader.Read("weight_decay", &o->weight_decay);
  reader.Read("beta1", &o->beta1);
  reader.Read("beta2", &o->beta2);
  reader.Read("grad_clip_norm", &o->grad_clip_norm);
  reader.Read("augment", &o->augment);
  reader.Read("validation_every", &o->validation_every);
  {
    std::string input = RenderInputName(o->render_input);
    reader.Read("render_input", &input);
    o->render_input = ParseRenderInput(input, context + ": render_input");
  }
  {
    JsonObjectReader proxy = reader.Child("proxy");
    proxy.Read("blur_sigma_max", &o->proxy.blur_sigma_max);
    proxy.Read("shift_max", &o->proxy.shift_max);
    proxy.Read("warp_max", &o->proxy.warp_max);
    proxy.Read("gain_max", &o->proxy.gain_max);
    proxy.Read("noise_std_max", &o->proxy.noise_std_max);
    proxy.Finish();
  }
  if (reader.Has("bootstrap_trainer")) o->bootstrap_trainer = json.at("bootstrap_trainer");
  reader.Skip("bootstrap_trainer");
  reader.Read("checkpoint_every", &o->checkpoint_every);
  reader.Read("log_every", &o->log_every);
  reader.Read("progress_interval_s", &o->progress_interval_s);
  reader.Read("device", &o->device);
  reader.Finish();
}

void TrainDeblurRequest::Check() const {
  WSNERF_USER_CHECK(!data_dir.empty(), "train-deblur: --data is required");
  WSNERF_USER_CHECK(!out_dir.empty(), "train-deblur: --out is required");
  WSNERF_USER_CHECK(fs::is_directory(data_dir), data_dir, ": data folder not found");
  DeblurPreset(preset);
  if (!render_input.empty()) ParseRenderInput(render_input, "train-deblur: --render-input");
}

}  // namespace wsnerf
