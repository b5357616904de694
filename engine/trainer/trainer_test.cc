#include "engine/trainer/trainer.h"

#include <gtest/gtest.h>

#include <torch/nn/modules/linear.h>
#include <torch/optim/adam.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <thread>

#include "core/error.h"
#include "core/testing.h"
#include "engine/field/field.h"
#include "engine/trainer/checkpoint.h"
#include "engine/trainer/telemetry.h"
#include "engine/trainer/trainer_test_scene.h"

namespace wsnerf {
namespace {

TrainerOptions SmallOptions() { return testing::SmallTrainerOptions(); }

const Scene& BlurryScene() {
  static const Scene scene = testing::MakeSmallBlurryScene("trainer_scene");
  return scene;
}

std::vector<at::Tensor> Parameters(Trainer& trainer) {
  std::vector<at::Tensor> out;
  for (const auto& p : trainer.field().parameters()) out.push_back(p.detach().clone());
  if (trainer.trajectories()) out.push_back(trainer.trajectories()->parameters().detach().clone());
  return out;
}

TEST(Trainer, ResumeFromCheckpointIsBitIdentical) {
  TrainerOptions options = SmallOptions();
  options.blur_model = true;
  options.trajectory.num_virtual_cameras = 3;
  const std::string a = wsnerf::testing::MakeTempDir("resume_a");
  const std::string b = wsnerf::testing::MakeTempDir("resume_b");
  Trainer straight(BlurryScene(), options, 11, a);
  TrainSummary sa = straight.Train();
  EXPECT_EQ(sa.steps, 8);
  EXPECT_EQ(sa.resumed_from, -1);
  {
    Trainer first(BlurryScene(), options, 11, b);
    for (int i = 0; i < 4; ++i) first.Step();
    first.SaveCheckpointTo(CheckpointPath(b));
  }
  Trainer resumed(BlurryScene(), options, 11, b);
  TrainSummary sb = resumed.Train();
  EXPECT_EQ(sb.resumed_from, 4);
  EXPECT_EQ(sb.steps, 8);
  std::vector<at::Tensor> pa = Parameters(straight), pb = Parameters(resumed);
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(at::equal(pa[i], pb[i])) << "tensor " << i;
  // A different seed gives a different result (the comparison can fail).
  Trainer other(BlurryScene(), options, 12, "");
  for (int i = 0; i < 8; ++i) other.Step();
  EXPECT_FALSE(at::equal(Parameters(other)[0], pa[0]));
  // Telemetry of the resumed run has one line per logged step, no duplicates.
  std::vector<Json> records = ReadTelemetry(TelemetryPath(b));
  std::set<int64_t> steps;
  for (const Json& r : records) EXPECT_TRUE(steps.insert(r.at("step").get<int64_t>()).second);
  EXPECT_TRUE(steps.count(8));
}

// Makes the loss NaN at one step, or corrupts a parameter in OnStep.
class PoisonHooks : public TrainerHooks {
 public:
  int64_t nan_loss_at = -1;
  int64_t corrupt_at = -1;
  std::vector<LossTerm> ExtraLoss(const PatchBatch&, const PatchRenders& renders, int64_t step,
                                  TrainerAccess&) override {
    if (step != nan_loss_at) return {};
    return {{"poison", renders.sharp.sum() * std::numeric_limits<double>::quiet_NaN()}};
  }
  std::vector<Schedule> Schedules() const override {
    return {{"corrupt", corrupt_at > 0 ? corrupt_at : 0}};
  }
  std::map<std::string, double> OnSchedule(const std::string&, int64_t,
                                           TrainerAccess& trainer) override {
    at::NoGradGuard no_grad;
    trainer.field().parameters()[0].fill_(std::numeric_limits<float>::infinity());
    return {};
  }
};

TEST(Trainer, NanLossStopsAndKeepsTheLastGoodCheckpoint) {
  TrainerOptions options = SmallOptions();
  options.iterations = 20;
  options.checkpoint_every = 3;
  const std::string dir = wsnerf::testing::MakeTempDir("nan_loss");
  auto hooks = std::make_shared<PoisonHooks>();
  hooks->nan_loss_at = 7;  // the 8th iteration
  Trainer trainer(BlurryScene(), options, 1, dir, hooks);
  try {
    trainer.Train();
    FAIL() << "no error";
  } catch (const TrainingDivergedError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("step 7"), std::string::npos) << message;
    EXPECT_NE(message.find("latest.pt"), std::string::npos) << message;
    EXPECT_NE(message.find("step 6"), std::string::npos) << message;
  }
  CheckpointData data = LoadCheckpoint(CheckpointPath(dir), nullptr);
  EXPECT_EQ(data.step, 6);
  for (const auto& [name, t] : data.tensors) {
    if (t.is_floating_point()) {
      EXPECT_TRUE(at::isfinite(t).all().item<bool>()) << name;
    }
  }
  // The checkpoint resumes: a fresh trainer without the poison finishes from step 6.
  TrainerOptions resume = options;
  resume.iterations = 9;
  Trainer again(BlurryScene(), resume, 1, dir);
  TrainSummary s = again.Train();
  EXPECT_EQ(s.resumed_from, 6);
  EXPECT_EQ(s.steps, 9);
}

TEST(Trainer, InfParameterStopsBeforeACheckpointIsOverwritten) {
  TrainerOptions options = SmallOptions();
  options.iterations = 20;
  options.checkpoint_every = 2;
  options.param_check_every = 1;
  const std::string dir = wsnerf::testing::MakeTempDir("inf_param");
  auto hooks = std::make_shared<PoisonHooks>();
  hooks->corrupt_at = 5;
  Trainer trainer(BlurryScene(), options, 1, dir, hooks);
  EXPECT_THROW(trainer.Train(), TrainingDivergedError);
  EXPECT_EQ(LoadCheckpoint(CheckpointPath(dir), nullptr).step, 4);
}

// Records what the trainer hands to hooks.
class RecordingHooks : public TrainerHooks {
 public:
  std::vector<int64_t> callbacks;
  int extra_calls = 0;
  bool started = false, finished = false;
  void OnStart(TrainerAccess&) override { started = true; }
  std::vector<LossTerm> ExtraLoss(const PatchBatch& batch, const PatchRenders& renders, int64_t,
                                  TrainerAccess&) override {
    ++extra_calls;
    EXPECT_EQ(renders.sharp.sizes(), batch.targets.sizes());
    EXPECT_EQ(renders.blurry.sizes(), batch.targets.sizes());
    EXPECT_EQ(renders.depth.sizes(), (at::IntArrayRef{4, 8, 8}));
    EXPECT_EQ(renders.num_virtual_cameras, 3);
    EXPECT_TRUE(renders.sharp.requires_grad());
    return {{"loss_test", 0.1 * (renders.sharp - batch.targets).abs().mean()}};
  }
  std::vector<int64_t> refreshes;
  // Two independent periods, as WS-NeRF's control step and its D refresh.
  std::vector<Schedule> Schedules() const override { return {{"control", 3}, {"refresh", 5}}; }
  std::map<std::string, double> OnSchedule(const std::string& name, int64_t step,
                                           TrainerAccess& trainer) override {
    if (name == "refresh") {
      refreshes.push_back(step);
      return {};  // nothing to log: no event line
    }
    EXPECT_EQ(name, "control");
    callbacks.push_back(step);
    EXPECT_EQ(trainer.step(), step);
    Image crop = trainer.RenderTrainCrop(1, 2, 3, 8, 6);
    EXPECT_EQ(crop.data.sizes(), (at::IntArrayRef{6, 8, 3}));
    EXPECT_EQ(crop.color_space, ColorSpace::kLinear);
    Image test = trainer.RenderViewCrop(trainer.scene().TestIndices()[0]);
    EXPECT_EQ(test.Height(), trainer.scene().views[0].camera.height);
    // A 2D-executor-style refresh: replace the target of slot 0.
    trainer.SetTrainingTarget(0, at::full_like(trainer.TrainingTarget(0), 0.5));
    EXPECT_NE(trainer.trajectories(), nullptr);
    EXPECT_GT(trainer.options().render.far, trainer.options().render.near);
    return {{"control_value", static_cast<double>(step)}};
  }
  std::map<std::string, double> Telemetry() const override {
    return {{"hook_callbacks", static_cast<double>(callbacks.size())}};
  }
  void OnFinish(TrainerAccess&) override { finished = true; }
};

TEST(Trainer, HooksSeePatchesRendersAndTelemetry) {
  TrainerOptions options = SmallOptions();
  options.iterations = 10;
  options.log_every = 4;
  options.blur_model = true;
  options.trajectory.num_virtual_cameras = 3;
  const std::string dir = wsnerf::testing::MakeTempDir("hooks");
  auto hooks = std::make_shared<RecordingHooks>();
  Trainer trainer(BlurryScene(), options, 2, dir, hooks);
  trainer.Train();
  EXPECT_TRUE(hooks->started);
  EXPECT_TRUE(hooks->finished);
  EXPECT_EQ(hooks->extra_calls, 10);
  EXPECT_EQ(hooks->callbacks, (std::vector<int64_t>{3, 6, 9}));
  EXPECT_EQ(hooks->refreshes, (std::vector<int64_t>{5, 10}));
  // Callbacks write event lines and leave the regular lines at the log period (4, 8, 10).
  std::vector<int64_t> regular, events;
  for (const Json& r : ReadTelemetry(TelemetryPath(dir))) {
    if (r.contains("event")) {
      EXPECT_EQ(r.at("event"), "control");
      EXPECT_EQ(r.at("control_value").get<double>(), r.at("step").get<double>());
      events.push_back(r.at("step"));
    } else if (r.at("step") != 0) {
      regular.push_back(r.at("step"));
    }
  }
  EXPECT_EQ(events, (std::vector<int64_t>{3, 6, 9}));
  EXPECT_EQ(regular, (std::vector<int64_t>{4, 8, 10}));
  EXPECT_TRUE(at::equal(trainer.TrainingTarget(0), at::full_like(trainer.TrainingTarget(0), 0.5)));
  EXPECT_FALSE(at::equal(trainer.BlurryImage(0), trainer.TrainingTarget(0)));
  std::vector<Json> records = ReadTelemetry(TelemetryPath(dir));
  ASSERT_FALSE(records.empty());
  const Json& last = records.back();
  EXPECT_EQ(last.at("step"), 10);
  EXPECT_TRUE(last.contains("loss_test"));
  EXPECT_TRUE(last.contains("loss_recon"));
  EXPECT_TRUE(last.contains("lr_pose"));
  EXPECT_TRUE(last.contains("rays_per_s"));
  EXPECT_EQ(last.at("hook_callbacks"), 3.0);
  // Learning rates decay exponentially towards the final values.
  EXPECT_NEAR(last.at("lr_mlp").get<double>(),
              ExponentialDecay(options.lr_mlp_init, options.lr_mlp_final, 9, 10), 1e-12);
}

// Sees the scatter patches of every step next to the patches.
class ScatterHooks : public TrainerHooks {
 public:
  int calls = 0;
  std::vector<LossTerm> ExtraLoss(const PatchBatch& batch, const PatchRenders& renders, int64_t,
                                  TrainerAccess&) override {
    ++calls;
    EXPECT_EQ(renders.sharp.sizes(), batch.targets.sizes());
    EXPECT_NE(renders.scatter, nullptr);
    if (renders.scatter == nullptr) return {};
    EXPECT_EQ(renders.scatter->NumPatches(), 6);
    EXPECT_EQ(renders.scatter_sharp.sizes(), renders.scatter->targets.sizes());
    EXPECT_TRUE(renders.scatter_sharp.requires_grad());
    return {{"loss_scatter", 0.1 * (renders.scatter_sharp - renders.scatter->targets).abs().mean()}};
  }
};

TEST(Trainer, ScatterPatchesAreRenderedWithThePatchesOfTheirStep) {
  // With the blur model (n rays per pixel) and with Deblur-NeRF's kernel (K rays per pixel and
  // its alignment term over both groups): the step renders P s^2 + Q t^2 pixels, the hooks see
  // the patches as before and the scatter patches beside them.
  for (const bool kernel : {false, true}) {
    TrainerOptions options = SmallOptions();
    options.iterations = 4;
    options.sampler.scatter_patch_size = 2;
    options.sampler.scatter_patches = 6;
    if (kernel) {
      options.blur_kernel = BlurKernel::kDeformableSparse;
      options.kernel.start_fraction = 0.0;
    } else {
      options.blur_model = true;
      options.trajectory.num_virtual_cameras = 3;
    }
    auto hooks = std::make_shared<ScatterHooks>();
    const std::string dir = wsnerf::testing::MakeTempDir(kernel ? "scatter_dsk" : "scatter_bad");
    Trainer trainer(BlurryScene(), options, 2, dir, hooks);
    trainer.Train();
    EXPECT_EQ(hooks->calls, 4);
    const Json last = ReadTelemetry(TelemetryPath(dir)).back();
    EXPECT_TRUE(last.contains("loss_scatter"));
    EXPECT_TRUE(std::isfinite(last.at("loss_recon").get<double>()));
  }
}

TEST(Trainer, ScatterPatchesChangeTheReconstructionLoss) {
  // The same first batch of patches (the scatter patches are drawn after them), so a different
  // first loss can only come from the scatter pixels that it also averages over.
  auto first_recon = [](int scatter_patches) {
    TrainerOptions options = SmallOptions();
    options.iterations = 1;
    options.sampler.scatter_patches = scatter_patches;
    const std::string dir = wsnerf::testing::MakeTempDir("scatter_recon");
    Trainer trainer(BlurryScene(), options, 2, dir, nullptr);
    trainer.Train();
    return ReadTelemetry(TelemetryPath(dir)).back().at("loss_recon").get<double>();
  };
  EXPECT_NE(first_recon(0), first_recon(8));
}

// A hook with its own network and Adam whose output weighs a loss term, so that its state
// decides the training: a resume that lost it would diverge from the uninterrupted run.
class StatefulHooks : public TrainerHooks {
 public:
  StatefulHooks() : net_(nullptr) {
    at::manual_seed(5);
    net_ = torch::nn::Linear(torch::nn::LinearOptions(3, 1));
    adam_ = std::make_unique<torch::optim::Adam>(net_->parameters(), torch::optim::AdamOptions(0.1));
  }
  std::vector<Schedule> Schedules() const override { return {{"learn", 2}}; }
  std::map<std::string, double> OnSchedule(const std::string&, int64_t step,
                                           TrainerAccess& trainer) override {
    if (step == abort_at) throw std::runtime_error("simulated kill");
    at::Tensor mean = trainer.RenderTrainCrop(0, 0, 0, 8, 8).data.mean(at::IntArrayRef{0, 1}).unsqueeze(0);
    adam_->zero_grad();
    at::Tensor loss = (net_->forward(mean) - 1.0).pow(2).sum();
    loss.backward();
    adam_->step();
    ++updates_;
    if (sleep_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(sleep_ms));
    return {{"hook_loss", loss.item<double>()}};
  }
  std::vector<LossTerm> ExtraLoss(const PatchBatch& batch, const PatchRenders& renders, int64_t,
                                  TrainerAccess&) override {
    const double w = at::sigmoid(net_->weight.sum()).item<double>();
    return {{"loss_weighted", 0.1 * w * (renders.sharp - batch.targets).abs().mean()}};
  }
  std::map<std::string, at::Tensor> State() const override {
    std::map<std::string, at::Tensor> state;
    AppendModuleState(*net_, "net.", &state);
    state["adam"] = OptimizerToTensor(*adam_);
    state["updates"] = at::full({1}, updates_, at::kLong);
    return state;
  }
  void LoadState(const std::map<std::string, at::Tensor>& state) override {
    LoadModuleState(*net_, "net.", state);
    LoadOptimizerFromTensor(adam_.get(), RequireState(state, "adam"), "hook adam");
    updates_ = RequireState(state, "updates", {1}).item<int64_t>();
  }
  at::Tensor weight() const { return net_->weight.detach().clone(); }
  int64_t updates() const { return updates_; }
  int sleep_ms = 0;
  int64_t abort_at = -1;  // throws at this step's schedule, as a killed process stops

 private:
  torch::nn::Linear net_;
  std::unique_ptr<torch::optim::Adam> adam_;
  int64_t updates_ = 0;
};

TEST(Trainer, HookStateAndItsOptimizerResumeBitIdentically) {
  TrainerOptions options = SmallOptions();
  options.iterations = 8;
  const std::string a = wsnerf::testing::MakeTempDir("hook_resume_a");
  const std::string b = wsnerf::testing::MakeTempDir("hook_resume_b");
  auto straight_hooks = std::make_shared<StatefulHooks>();
  Trainer straight(BlurryScene(), options, 3, a, straight_hooks);
  straight.Train();
  {
    // Killed at step 6 (the last checkpoint is step 4's), then resumed by a new process.
    auto hooks = std::make_shared<StatefulHooks>();
    hooks->abort_at = 6;
    Trainer t(BlurryScene(), options, 3, b, hooks);
    EXPECT_THROW(t.Train(), std::runtime_error);
  }
  auto resumed_hooks = std::make_shared<StatefulHooks>();
  Trainer resumed(BlurryScene(), options, 3, b, resumed_hooks);
  TrainSummary s = resumed.Train();
  EXPECT_EQ(s.resumed_from, 4);
  EXPECT_EQ(resumed_hooks->updates(), 4);
  EXPECT_TRUE(at::equal(straight_hooks->weight(), resumed_hooks->weight()));
  std::vector<at::Tensor> pa = Parameters(straight), pb = Parameters(resumed);
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(at::equal(pa[i], pb[i])) << "tensor " << i;
  // The hook really learned (so the comparisons above could fail).
  EXPECT_FALSE(at::equal(StatefulHooks().weight(), straight_hooks->weight()));
}

TEST(Trainer, HookStateWithWrongShapesIsRefusedNamingTheKey) {
  StatefulHooks hooks;
  std::map<std::string, at::Tensor> state = hooks.State();
  state["net.weight"] = at::zeros({2, 3});
  try {
    hooks.LoadState(state);
    FAIL() << "no error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("net.weight"), std::string::npos) << e.what();
  }
  state.erase("adam");
  EXPECT_THROW(hooks.LoadState(state), UserError);
}

TEST(Trainer, HookTimeIsMeasuredSeparately) {
  TrainerOptions options = SmallOptions();
  options.iterations = 4;
  auto hooks = std::make_shared<StatefulHooks>();
  hooks->sleep_ms = 50;  // two schedule calls: >= 0.1 s inside the hooks
  Trainer trainer(BlurryScene(), options, 3, "", hooks);
  TrainSummary s = trainer.Train();
  EXPECT_GE(s.hook_seconds, 0.1);
  EXPECT_LE(s.hook_seconds, s.train_seconds);
  EXPECT_GT(s.rays_per_second_without_hooks, s.rays_per_second);
}

TEST(Trainer, ResetFieldReinitialisesDeterministically) {
  TrainerOptions options = SmallOptions();
  Trainer a(BlurryScene(), options, 4, ""), b(BlurryScene(), options, 4, "");
  for (int i = 0; i < 3; ++i) {
    a.Step();
    b.Step();
  }
  const at::Tensor before = Parameters(a)[0];
  a.ResetField(1);
  b.ResetField(1);
  EXPECT_FALSE(at::equal(before, Parameters(a)[0]));
  EXPECT_TRUE(at::equal(Parameters(a)[0], Parameters(b)[0]));
  // Training goes on with the new parameters (their optimizer state starts afresh).
  const at::Tensor reset = Parameters(a)[0];
  a.Step();
  EXPECT_FALSE(at::equal(reset, Parameters(a)[0]));
  a.ResetField(2);
  EXPECT_FALSE(at::equal(Parameters(a)[0], Parameters(b)[0]));
}

TEST(Trainer, SharpTrainingNeedsGroundTruthOfEveryTrainingView) {
  Scene scene = BlurryScene();
  TrainerOptions options = SmallOptions();
  options.training_images = TrainingImages::kSharp;
  EXPECT_NO_THROW(Trainer(scene, options, 1, ""));
  scene.views[scene.TrainIndices()[1]].sharp_path.clear();
  try {
    Trainer trainer(scene, options, 1, "");
    FAIL() << "no error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("sharp ground truth"), std::string::npos) << e.what();
  }
}

TEST(Trainer, OptionsJsonRoundTripAndUnknownKeys) {
  TrainerOptions options = SmallOptions();
  options.trajectory.model = TrajectoryModel::kCubic;
  Json json = TrainerOptionsToJson(options);
  TrainerOptions back;
  ReadTrainerOptions(json, "test", &back);
  EXPECT_EQ(TrainerOptionsToJson(back), json);
  json["sampler"]["patch_sise"] = 3;
  EXPECT_THROW(ReadTrainerOptions(json, "test", &back), UserError);
  Json bad = TrainerOptionsToJson(options);
  bad["iterations"] = 1.5;
  EXPECT_THROW(ReadTrainerOptions(bad, "test", &back), UserError);
  // Names of enumerated options: unknown ones are errors that name the key.
  for (const auto& [key, value] : std::vector<std::pair<std::string, std::string>>{
           {"training_images", "sharpened"}, {"trajectory", "spline"}}) {
    Json named = TrainerOptionsToJson(options);
    if (key == "trajectory") named["trajectory"]["model"] = value;
    else named[key] = value;
    try {
      ReadTrainerOptions(named, "test", &back);
      ADD_FAILURE() << key << " accepted '" << value << "'";
    } catch (const UserError& e) {
      EXPECT_NE(std::string(e.what()).find("'" + value + "'"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
  EXPECT_NEAR(ExponentialDecay(5e-4, 5e-5, 50, 100), std::sqrt(5e-4 * 5e-5), 1e-12);
  EXPECT_DOUBLE_EQ(ExponentialDecay(5e-4, 5e-5, 100, 100), 5e-5);
}

}  // namespace
}  // namespace wsnerf
