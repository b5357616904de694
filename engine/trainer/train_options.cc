#include "engine/trainer/train_options.h"

#include <cmath>

#include "core/error.h"

namespace wsnerf {
namespace {

void CheckPositive(double v, const char* name) {
  WSNERF_USER_CHECK(std::isfinite(v) && v > 0, "trainer.", name, " must be > 0, got ", v);
}

Json ToJson(const std::array<double, 3>& a) { return Json::array({a[0], a[1], a[2]}); }

void ReadArray3(JsonObjectReader& reader, const std::string& key, std::array<double, 3>* out) {
  std::vector<double> v(out->begin(), out->end());
  reader.Read(key, &v);
  WSNERF_USER_CHECK(v.size() == 3, reader.context(), ": '", key, "' needs 3 numbers");
  for (int i = 0; i < 3; ++i) (*out)[i] = v[i];
}

}  // namespace

TrainingImages ParseTrainingImages(const std::string& name, const std::string& context) {
  return ParseEnum<TrainingImages>(name, context);
}

const char* TrainingImagesName(TrainingImages images) {
  return EnumName(images);
}

void TrainerOptions::Check() const {
  WSNERF_USER_CHECK(iterations >= 1, "trainer.iterations must be >= 1, got ", iterations);
  sampler.Check();
  field.Check();
  render.Check();
  occupancy.Check();
  trajectory.Check();
  kernel.Check();
  WSNERF_USER_CHECK(!(blur_model && blur_kernel != BlurKernel::kNone),
                    "trainer.blur_model (BAD-NeRF trajectories) and trainer.blur_kernel '",
                    BlurKernelName(blur_kernel), "' are two blur models: choose one");
  WSNERF_USER_CHECK(eval_samples_per_ray >= 0, "trainer.eval_samples_per_ray must be >= 0");
  CheckPositive(lr_mlp_init, "lr_mlp_init");
  CheckPositive(lr_mlp_final, "lr_mlp_final");
  CheckPositive(lr_grid_init, "lr_grid_init");
  CheckPositive(lr_grid_final, "lr_grid_final");
  CheckPositive(lr_pose_init, "lr_pose_init");
  CheckPositive(lr_pose_final, "lr_pose_final");
  CheckPositive(lr_kernel_init, "lr_kernel_init");
  CheckPositive(lr_kernel_final, "lr_kernel_final");
  WSNERF_USER_CHECK(adam_beta1 >= 0 && adam_beta1 < 1 && adam_beta2 >= 0 && adam_beta2 < 1,
                    "trainer.adam_beta1/2 must be in [0, 1)");
  CheckPositive(adam_eps, "adam_eps");
  WSNERF_USER_CHECK(trajectory_reg_weight >= 0, "trainer.trajectory_reg_weight must be >= 0");
  WSNERF_USER_CHECK(checkpoint_every >= 0 && log_every >= 1 && probe_every >= 0 &&
                        param_check_every >= 1,
                    "trainer: checkpoint_every/probe_every must be >= 0, log_every and "
                    "param_check_every >= 1");
  WSNERF_USER_CHECK(device == "cpu" || device == "cuda",
                    "trainer.device must be 'cpu' or 'cuda', got '", device, "'");
}

int TrainerOptions::RaysPerPixel() const {
  if (blur_model) return trajectory.num_virtual_cameras;
  if (blur_kernel == BlurKernel::kDeformableSparse) return kernel.num_points;
  return 1;
}

Json TrainerOptionsToJson(const TrainerOptions& o) {
  const HashEncodingOptions& e = o.field.encoding;
  const ContractionOptions& c = o.field.contraction;
  Json field = {
      {"encoding",
       {{"num_levels", e.num_levels},
        {"features_per_level", e.features_per_level},
        {"log2_table_size", e.log2_table_size},
        {"base_resolution", e.base_resolution},
        {"max_resolution", e.max_resolution},
        {"per_level_scale", e.per_level_scale},
        {"init_scale", e.init_scale}}},
      {"contraction",
       {{"type", ContractionTypeName(c.type)}, {"center", ToJson(c.center)}, {"half_extent", ToJson(c.half_extent)}}},
      {"geo_features", o.field.geo_features},
      {"density_hidden_width", o.field.density_hidden_width},
      {"density_hidden_layers", o.field.density_hidden_layers},
      {"color_hidden_width", o.field.color_hidden_width},
      {"color_hidden_layers", o.field.color_hidden_layers},
      {"sh_degree", o.field.sh_degree},
      {"density_activation", DensityActivationName(o.field.density_activation)},
      {"density_bias", o.field.density_bias}};
  Json render = {{"near", o.render.near},
                 {"far", o.render.far},
                 {"max_samples_per_ray", o.render.max_samples_per_ray},
                 {"stratified", o.render.stratified},
                 {"use_occupancy", o.render.use_occupancy},
                 {"early_stop_eps", o.render.prune.early_stop_eps},
                 {"alpha_threshold", o.render.prune.alpha_threshold},
                 {"prune_check_every", o.render.prune.check_every},
                 {"prune_min_saving", o.render.prune.min_saving},
                 {"random_background", o.render.random_background},
                 {"background", ToJson(o.render.background)}};
  Json occupancy = {{"resolution", o.occupancy.resolution},
                    {"threshold", o.occupancy.threshold},
                    {"ema_decay", o.occupancy.ema_decay},
                    {"warmup_steps", o.occupancy.warmup_steps},
                    {"update_every", o.occupancy.update_every}};
  Json trajectory = {{"model", TrajectoryModelName(o.trajectory.model)},
                     {"num_virtual_cameras", o.trajectory.num_virtual_cameras},
                     {"anchor_middle", o.trajectory.anchor_middle},
                     {"initial_noise", o.trajectory.initial_noise}};
  const DeformableKernelOptions& k = o.kernel;
  Json kernel = {{"num_points", k.num_points},
                 {"view_embedding", k.view_embedding},
                 {"point_frequencies", k.point_frequencies},
                 {"pixel_frequencies", k.pixel_frequencies},
                 {"hidden_layers", k.hidden_layers},
                 {"hidden_width", k.hidden_width},
                 {"window", k.window},
                 {"init_radius", k.init_radius},
                 {"jitter", k.jitter},
                 {"origin_scale", k.origin_scale},
                 {"anchor_first_point", k.anchor_first_point},
                 {"align_weight", k.align_weight},
                 {"align_end_fraction", k.align_end_fraction},
                 {"start_fraction", k.start_fraction}};
  return {{"iterations", o.iterations},
          {"sampler",
           {{"patch_size", o.sampler.patch_size},
            {"num_patches", o.sampler.num_patches},
            {"scatter_patch_size", o.sampler.scatter_patch_size},
            {"scatter_patches", o.sampler.scatter_patches}}},
          {"field", field},
          {"precision", o.field.precision},
          {"render", render},
          {"occupancy", occupancy},
          {"use_occupancy", o.use_occupancy},
          {"auto_bounds", o.auto_bounds},
          {"eval_samples_per_ray", o.eval_samples_per_ray},
          {"training_images", TrainingImagesName(o.training_images)},
          {"blur_model", o.blur_model},
          {"trajectory", trajectory},
          {"blur_kernel", BlurKernelName(o.blur_kernel)},
          {"kernel", kernel},
          {"lr_mlp_init", o.lr_mlp_init},
          {"lr_mlp_final", o.lr_mlp_final},
          {"lr_grid_init", o.lr_grid_init},
          {"lr_grid_final", o.lr_grid_final},
          {"lr_pose_init", o.lr_pose_init},
          {"lr_pose_final", o.lr_pose_final},
          {"lr_kernel_init", o.lr_kernel_init},
          {"lr_kernel_final", o.lr_kernel_final},
          {"adam_beta1", o.adam_beta1},
          {"adam_beta2", o.adam_beta2},
          {"adam_eps", o.adam_eps},
          {"trajectory_reg_weight", o.trajectory_reg_weight},
          {"checkpoint_every", o.checkpoint_every},
          {"log_every", o.log_every},
          {"probe_every", o.probe_every},
          {"param_check_every", o.param_check_every},
          {"progress_interval_s", o.progress_interval_s},
          {"device", o.device}};
}

namespace {

// An enum field read by name; an unknown name is a UserError naming `where`.
template <typename E>
void ReadEnumField(JsonObjectReader& r, const char* key, const std::string& where, E* value) {
  std::string name = EnumName(*value);
  r.Read(key, &name);
  *value = ParseEnum<E>(name, where);
}

void ReadSampler(JsonObjectReader& r, PatchSamplerOptions* o) {
  JsonObjectReader s = r.Child("sampler");
  s.Read("patch_size", &o->patch_size);
  s.Read("num_patches", &o->num_patches);
  s.Read("scatter_patch_size", &o->scatter_patch_size);
  s.Read("scatter_patches", &o->scatter_patches);
  s.Finish();
}

void ReadEncoding(JsonObjectReader& f, HashEncodingOptions* x) {
  JsonObjectReader e = f.Child("encoding");
  e.Read("num_levels", &x->num_levels);
  e.Read("features_per_level", &x->features_per_level);
  e.Read("log2_table_size", &x->log2_table_size);
  e.Read("base_resolution", &x->base_resolution);
  e.Read("max_resolution", &x->max_resolution);
  e.Read("per_level_scale", &x->per_level_scale);
  e.Read("init_scale", &x->init_scale);
  e.Finish();
}

void ReadField(JsonObjectReader& r, const std::string& context, FieldOptions* o) {
  JsonObjectReader f = r.Child("field");
  ReadEncoding(f, &o->encoding);
  {
    JsonObjectReader c = f.Child("contraction");
    ReadEnumField(c, "type", context + ": field.contraction.type", &o->contraction.type);
    ReadArray3(c, "center", &o->contraction.center);
    ReadArray3(c, "half_extent", &o->contraction.half_extent);
    c.Finish();
  }
  f.Read("geo_features", &o->geo_features);
  f.Read("density_hidden_width", &o->density_hidden_width);
  f.Read("density_hidden_layers", &o->density_hidden_layers);
  f.Read("color_hidden_width", &o->color_hidden_width);
  f.Read("color_hidden_layers", &o->color_hidden_layers);
  f.Read("sh_degree", &o->sh_degree);
  ReadEnumField(f, "density_activation", context + ": field.density_activation",
                &o->density_activation);
  f.Read("density_bias", &o->density_bias);
  f.Finish();
}

void ReadRender(JsonObjectReader& r, RenderOptions* o) {
  JsonObjectReader x = r.Child("render");
  x.Read("near", &o->near);
  x.Read("far", &o->far);
  x.Read("max_samples_per_ray", &o->max_samples_per_ray);
  x.Read("stratified", &o->stratified);
  x.Read("use_occupancy", &o->use_occupancy);
  x.Read("early_stop_eps", &o->prune.early_stop_eps);
  x.Read("alpha_threshold", &o->prune.alpha_threshold);
  x.Read("prune_check_every", &o->prune.check_every);
  x.Read("prune_min_saving", &o->prune.min_saving);
  x.Read("random_background", &o->random_background);
  ReadArray3(x, "background", &o->background);
  x.Finish();
}

void ReadOccupancy(JsonObjectReader& r, OccupancyGridOptions* o) {
  JsonObjectReader x = r.Child("occupancy");
  x.Read("resolution", &o->resolution);
  x.Read("threshold", &o->threshold);
  x.Read("ema_decay", &o->ema_decay);
  x.Read("warmup_steps", &o->warmup_steps);
  x.Read("update_every", &o->update_every);
  x.Finish();
}

void ReadTrajectory(JsonObjectReader& r, const std::string& context, TrajectoryOptions* o) {
  JsonObjectReader x = r.Child("trajectory");
  ReadEnumField(x, "model", context + ": trajectory.model", &o->model);
  x.Read("num_virtual_cameras", &o->num_virtual_cameras);
  x.Read("anchor_middle", &o->anchor_middle);
  x.Read("initial_noise", &o->initial_noise);
  x.Finish();
}

void ReadKernel(JsonObjectReader& r, DeformableKernelOptions* k) {
  JsonObjectReader x = r.Child("kernel");
  x.Read("num_points", &k->num_points);
  x.Read("view_embedding", &k->view_embedding);
  x.Read("point_frequencies", &k->point_frequencies);
  x.Read("pixel_frequencies", &k->pixel_frequencies);
  x.Read("hidden_layers", &k->hidden_layers);
  x.Read("hidden_width", &k->hidden_width);
  x.Read("window", &k->window);
  x.Read("init_radius", &k->init_radius);
  x.Read("jitter", &k->jitter);
  x.Read("origin_scale", &k->origin_scale);
  x.Read("anchor_first_point", &k->anchor_first_point);
  x.Read("align_weight", &k->align_weight);
  x.Read("align_end_fraction", &k->align_end_fraction);
  x.Read("start_fraction", &k->start_fraction);
  x.Finish();
}

void ReadRatesAndSchedule(JsonObjectReader& r, TrainerOptions* o) {
  r.Read("lr_mlp_init", &o->lr_mlp_init);
  r.Read("lr_mlp_final", &o->lr_mlp_final);
  r.Read("lr_grid_init", &o->lr_grid_init);
  r.Read("lr_grid_final", &o->lr_grid_final);
  r.Read("lr_pose_init", &o->lr_pose_init);
  r.Read("lr_pose_final", &o->lr_pose_final);
  r.Read("lr_kernel_init", &o->lr_kernel_init);
  r.Read("lr_kernel_final", &o->lr_kernel_final);
  r.Read("adam_beta1", &o->adam_beta1);
  r.Read("adam_beta2", &o->adam_beta2);
  r.Read("adam_eps", &o->adam_eps);
  r.Read("trajectory_reg_weight", &o->trajectory_reg_weight);
  r.Read("checkpoint_every", &o->checkpoint_every);
  r.Read("log_every", &o->log_every);
  r.Read("probe_every", &o->probe_every);
  r.Read("param_check_every", &o->param_check_every);
  r.Read("progress_interval_s", &o->progress_interval_s);
}

}  // namespace

void ReadTrainerOptions(const Json& json, const std::string& context, TrainerOptions* o) {
  WSNERF_USER_CHECK(json.is_object(), context, ": must be a JSON object");
  JsonObjectReader r(json, context);
  r.Read("iterations", &o->iterations);
  ReadSampler(r, &o->sampler);
  ReadField(r, context, &o->field);
  ReadRender(r, &o->render);
  ReadOccupancy(r, &o->occupancy);
  r.Read("precision", &o->field.precision);
  r.Read("use_occupancy", &o->use_occupancy);
  r.Read("auto_bounds", &o->auto_bounds);
  r.Read("eval_samples_per_ray", &o->eval_samples_per_ray);
  ReadEnumField(r, "training_images", context + ": training_images", &o->training_images);
  r.Read("blur_model", &o->blur_model);
  ReadTrajectory(r, context, &o->trajectory);
  ReadEnumField(r, "blur_kernel", context + ": blur_kernel", &o->blur_kernel);
  ReadKernel(r, &o->kernel);
  ReadRatesAndSchedule(r, o);
  r.Read("device", &o->device);
  r.Finish();
}

TrainerOptions ReadCheckedTrainerOptions(const Json& trainer, const std::string& file) {
  TrainerOptions options;
  ReadTrainerOptions(trainer, file + ": trainer", &options);
  try {
    options.Check();
  } catch (const UserError& e) {
    throw UserError(file + ": " + e.what());
  }
  return options;
}

double ExponentialDecay(double init, double final_value, int64_t step, int64_t total) {
  if (total <= 0) return init;
  const double t = std::min(1.0, std::max(0.0, static_cast<double>(step) / total));
  return init * std::pow(final_value / init, t);
}

}  // namespace wsnerf
