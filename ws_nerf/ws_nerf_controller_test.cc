// The WS-NeRF controller inside the trainer on the small analytic scene: control steps log every
// SPEC 6 scalar, the ablation switches change the computation, no gradient of the radiance-field
// loss reaches the controller, and its whole state resumes bit-identically from a checkpoint.
// The 2D executors are hand-checkable stand-ins; the reward scores with the sharpness ONNX
// fixture of metrics/testdata (the NIQE reward needs larger images than this scene's).

#include "ws_nerf/ws_nerf_controller.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "core/testing.h"
#include "engine/field/field.h"
#include "engine/trainer/telemetry.h"
#include "engine/trainer/trainer.h"
#include "engine/trainer/trainer_test_scene.h"

namespace wsnerf {
namespace {

TrainerOptions SmallOptions(int iterations) {
  TrainerOptions o = testing::SmallGuidedTrainerOptions(iterations);
  o.blur_model = true;
  o.trajectory.num_virtual_cameras = 3;
  o.checkpoint_every = 4;
  o.log_every = 4;
  return o;
}

const Scene& BlurryScene() {
  static const Scene scene = testing::MakeSmallBlurryScene("ctrl_scene");
  return scene;
}

WsNerfOptions SmallController(WsNerfVariant variant) {
  WsNerfOptions o;
  o.variant = variant;
  o.control_every = 2;
  o.probe_crops = 2;
  o.reward_views = 2;
  o.reward.scorer = std::string("onnx:") + WSNERF_SOURCE_DIR +
                    "/metrics/testdata/onnx_nriqa_fixture.onnx";
  o.memory.window = 3;
  if (variant == WsNerfVariant::kNoMamba) o.memory.use_mamba = false;
  o.cycles.cycles = 2;
  o.cycles.cycle_weights = {1, 1};
  o.damping.warmup_fraction = 0.0;
  return o;
}

class KilledController : public WsNerfController {
 public:
  using WsNerfController::WsNerfController;
  int64_t kill_at = -1;
  std::vector<Schedule> Schedules() const override {
    std::vector<Schedule> s = WsNerfController::Schedules();
    s.push_back({"kill", kill_at});
    return s;
  }
  std::map<std::string, double> OnSchedule(const std::string& name, int64_t step,
                                           TrainerAccess& trainer) override {
    if (name == "kill") throw std::runtime_error("simulated kill");
    return WsNerfController::OnSchedule(name, step, trainer);
  }
};

std::unique_ptr<GuideTargets> StandIns() {
  return std::make_unique<GuideTargets>([](const at::Tensor& b) { return 0.9 * b + 0.05; },
                                        [](const at::Tensor& b, const at::Tensor& s) {
                                          return 0.5 * (b + s);
                                        });
}

template <typename Hooks = WsNerfController>
std::shared_ptr<Hooks> MakeController(WsNerfVariant variant) {
  return std::make_shared<Hooks>(SmallController(variant), StandIns(), Json{{"n0", "stand-in"}},
                                 "", 7);
}

std::vector<at::Tensor> ControllerParameters(const WsNerfController& c) {
  std::vector<at::Tensor> out;
  for (const auto& p : c.network().parameters()) out.push_back(p.detach().clone());
  return out;
}

TEST(WsNerfController, ControlStepsLogEveryScalarAndTheGuideTrains) {
  const std::string dir = wsnerf::testing::MakeTempDir("ctrl_full");
  auto hooks = MakeController(WsNerfVariant::kFull);
  Trainer trainer(BlurryScene(), SmallOptions(8), 1, dir, hooks);
  trainer.Train();
  std::vector<int64_t> control_steps;
  std::vector<Json> controls;
  Json last_control;
  bool guide_logged = false;
  for (const Json& r : ReadTelemetry(TelemetryPath(dir))) {
    if (r.value("event", "") == "control") {
      control_steps.push_back(r.at("step"));
      controls.push_back(r);
      last_control = r;
    }
    guide_logged = guide_logged || r.contains("loss_guide");
  }
  EXPECT_EQ(control_steps, (std::vector<int64_t>{2, 4, 6, 8}));
  // R_t = Q_t - Q_{t-1} on the same reward views, exactly (SPEC 6 "Reward"): a render that
  // scores better than the last one earns a positive reward.
  for (size_t k = 1; k < controls.size(); ++k) {
    EXPECT_EQ(controls[k]["ctrl_reward"].get<double>(),
              controls[k]["ctrl_quality"].get<double>() -
                  controls[k - 1]["ctrl_quality"].get<double>())
        << "control step " << controls[k]["step"];
  }
  EXPECT_TRUE(guide_logged);
  for (const char* key : {"ctrl_reward", "ctrl_reward_ema", "ctrl_reward_var", "ctrl_damp",
                          "ctrl_confidence", "ctrl_offset", "ctrl_route_1", "ctrl_route_2",
                          "ctrl_route_3", "ctrl_mask_mean", "ctrl_obs_norm", "ctrl_gate_mean",
                          "ctrl_loss", "ctrl_quality"}) {
    EXPECT_TRUE(last_control.contains(key)) << key;
  }
  const double w = last_control["ctrl_route_1"].get<double>() +
                   last_control["ctrl_route_2"].get<double>() +
                   last_control["ctrl_route_3"].get<double>();
  EXPECT_NEAR(w, 1.0, 1e-6);
  const Json record = hooks->ResultsRecord();
  EXPECT_EQ(record.at("controller").at("variant"), "full");
  EXPECT_EQ(record.at("controller").at("control_steps"), 5);  // step 0 (OnStart) + 4
  EXPECT_EQ(record.at("dinov2").at("random-init"), true);
  // The controller learned online (its Adam moved its parameters).
  const std::vector<at::Tensor> learned = ControllerParameters(*hooks);
  const std::vector<at::Tensor> initial = ControllerParameters(*MakeController(WsNerfVariant::kFull));
  bool moved = false;
  for (size_t i = 0; i < learned.size(); ++i) moved = moved || !at::equal(learned[i], initial[i]);
  EXPECT_TRUE(moved);
}

TEST(WsNerfController, NoGradientOfTheFieldLossReachesTheController) {
  WsNerfOptions o = SmallController(WsNerfVariant::kFull);
  o.control_every = 100;  // only the first observation (no update: it has no reward yet)
  auto hooks = std::make_shared<WsNerfController>(o, StandIns(), Json::object(), "", 7);
  Trainer trainer(BlurryScene(), SmallOptions(3), 1, "", hooks);
  trainer.Train();
  for (const auto& p : hooks->network().parameters()) {
    EXPECT_TRUE(!p.grad().defined() || p.grad().abs().sum().item<double>() == 0.0);
  }
}

TEST(WsNerfController, AblationSwitchesChangeTheComputation) {
  auto run = [](WsNerfVariant v) {
    auto hooks = MakeController(v);
    Trainer trainer(BlurryScene(), SmallOptions(4), 1, "", hooks);
    trainer.Train();
    return std::make_pair(hooks, trainer.field().parameters()[0].detach().clone());
  };
  auto [full, full_field] = run(WsNerfVariant::kFull);
  auto [no_ws, no_ws_field] = run(WsNerfVariant::kNoWorldState);
  auto [no_mamba, no_mamba_field] = run(WsNerfVariant::kNoMamba);
  auto [no_fusion, no_fusion_field] = run(WsNerfVariant::kNoFusion);
  EXPECT_EQ(no_fusion->routing().numel(), 1);  // one expert
  EXPECT_EQ(full->routing().numel(), 3);
  EXPECT_EQ(no_ws->ResultsRecord().at("dinov2"), "unused (no-world-state)");
  EXPECT_EQ(no_ws->network().observer->options().in_dim, 2);
  EXPECT_EQ(full->network().observer->options().in_dim, 385 + 68);
  EXPECT_FALSE(no_mamba->network().memory->options().use_mamba);
  EXPECT_TRUE(full->network().memory->options().use_mamba);
  // Each switch changes what the field learns.
  EXPECT_FALSE(at::equal(full_field, no_ws_field));
  EXPECT_FALSE(at::equal(full_field, no_mamba_field));
  EXPECT_FALSE(at::equal(full_field, no_fusion_field));
}

TEST(WsNerfController, StateResumesBitIdentically) {
  const std::string a = wsnerf::testing::MakeTempDir("ctrl_resume_a");
  const std::string b = wsnerf::testing::MakeTempDir("ctrl_resume_b");
  auto straight = MakeController(WsNerfVariant::kFull);
  Trainer ta(BlurryScene(), SmallOptions(8), 5, a, straight);
  ta.Train();
  {
    auto killed = MakeController<KilledController>(WsNerfVariant::kFull);
    killed->kill_at = 6;  // after the checkpoint of step 4
    Trainer t(BlurryScene(), SmallOptions(8), 5, b, killed);
    EXPECT_THROW(t.Train(), std::runtime_error);
  }
  auto resumed = MakeController(WsNerfVariant::kFull);
  Trainer tb(BlurryScene(), SmallOptions(8), 5, b, resumed);
  EXPECT_EQ(tb.Train().resumed_from, 4);
  const std::vector<at::Tensor> pa = ControllerParameters(*straight), pb = ControllerParameters(*resumed);
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(at::equal(pa[i], pb[i])) << "controller " << i;
  EXPECT_EQ(straight->confidence(), resumed->confidence());
  EXPECT_TRUE(at::equal(straight->routing(), resumed->routing()));
  EXPECT_TRUE(at::equal(ta.field().parameters()[0], tb.field().parameters()[0]));
  // A checkpoint from before deferred refreshes (7 held values) still loads; 5 values do not.
  std::map<std::string, at::Tensor> old_state = resumed->State();
  old_state["held"] = old_state["held"].slice(0, 0, 7).clone();
  EXPECT_NO_THROW(resumed->LoadState(old_state));
  EXPECT_EQ(resumed->confidence(), straight->confidence());
  old_state["held"] = old_state["held"].slice(0, 0, 5).clone();
  EXPECT_THROW(resumed->LoadState(old_state), UserError);
  // A state with a missing key is refused with its name.
  std::map<std::string, at::Tensor> state = resumed->State();
  state.erase("held");
  try {
    resumed->LoadState(state);
    FAIL() << "no error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("held"), std::string::npos) << e.what();
  }
}

// Damped from the first control step with a reward on (epsilon above any reward): the guide
// term is 0 from then on, so deferring the boundary's refresh of D changes no bit of the field.
TEST(WsNerfController, ARefreshWhileDampedWaitsAndTheFieldIsUnchanged) {
  auto run = [](bool defer, const std::string& dir) {
    WsNerfOptions o = SmallController(WsNerfVariant::kFull);
    o.damping.epsilon = 1e30;
    o.defer_refresh_while_damped = defer;
    auto hooks = std::make_shared<WsNerfController>(o, StandIns(), Json::object(), "", 7);
    Trainer trainer(BlurryScene(), SmallOptions(8), 3, dir, hooks);
    trainer.Train();
    return std::make_pair(hooks, trainer.field().parameters());
  };
  const std::string deferred_dir = wsnerf::testing::MakeTempDir("ctrl_defer");
  auto [deferred, deferred_field] = run(true, deferred_dir);
  auto [eager, eager_field] = run(false, wsnerf::testing::MakeTempDir("ctrl_eager"));
  ASSERT_TRUE(deferred->damped());
  const Json d = deferred->ResultsRecord().at("controller");
  const Json e = eager->ResultsRecord().at("controller");
  EXPECT_EQ(d.at("refresh_steps"), Json::array({4}));
  EXPECT_EQ(d.at("refreshes_done"), 0);
  EXPECT_EQ(d.at("refreshes_deferred"), 1);
  EXPECT_EQ(e.at("refreshes_done"), 1);
  EXPECT_EQ(e.at("refreshes_deferred"), 0);
  ASSERT_EQ(deferred_field.size(), eager_field.size());
  for (size_t i = 0; i < deferred_field.size(); ++i) {
    EXPECT_TRUE(at::equal(deferred_field[i], eager_field[i])) << "field parameter " << i;
  }
  bool deferral_logged = false;
  for (const Json& r : ReadTelemetry(TelemetryPath(deferred_dir))) {
    deferral_logged = deferral_logged || r.contains("refresh_deferred");
    if (r.value("event", "") == "control") {
      for (const char* key : {"ctrl_seconds_observe", "ctrl_seconds_reward", "ctrl_seconds_update"})
        EXPECT_GE(r.at(key).get<double>(), 0.0) << key;
    }
    // Training lines after damping started: the guide term is exactly 0 and not built.
    if (!r.contains("event") && r.at("step").get<int64_t>() > 4 && r.contains("loss_guide")) {
      EXPECT_EQ(r.at("loss_guide").get<double>(), 0.0) << r;
      EXPECT_FALSE(r.contains("loss_guide_raw")) << r;
    }
  }
  EXPECT_TRUE(deferral_logged);
}

// reward_crop: Q scores the centred crop of each reward view (half of each side here; the
// ONNX scorer has no block size to round to), and still rewards change exactly.
TEST(WsNerfController, TheRewardScoresACentredCropOfEachRewardView) {
  WsNerfOptions o = SmallController(WsNerfVariant::kFull);
  o.reward_crop = 0.5;
  auto hooks = std::make_shared<WsNerfController>(o, StandIns(), Json::object(), "", 7);
  const std::string dir = wsnerf::testing::MakeTempDir("ctrl_reward_crop");
  Trainer trainer(BlurryScene(), SmallOptions(4), 1, dir, hooks);
  trainer.Train();
  const Camera& camera = BlurryScene().views[0].camera;
  const int w = camera.width / 2, h = camera.height / 2;
  EXPECT_EQ(hooks->ResultsRecord().at("controller").at("reward_rect"),
            Json::array({(camera.width - w) / 2, (camera.height - h) / 2, w, h}));
  auto whole = MakeController(WsNerfVariant::kFull);
  Trainer whole_trainer(BlurryScene(), SmallOptions(4), 1, "", whole);
  whole_trainer.Train();
  EXPECT_EQ(whole->ResultsRecord().at("controller").at("reward_rect"),
            Json::array({0, 0, camera.width, camera.height}));
  // The quick preset's 192x128 views with 32-px NIQE blocks: 3 x 2 whole blocks in the middle.
  EXPECT_EQ(RewardCropRect(192, 128, 0.5, 32), (std::array<int, 4>{48, 32, 96, 64}));
  EXPECT_EQ(RewardCropRect(200, 130, 0.5, 32), (std::array<int, 4>{52, 33, 96, 64}));
  EXPECT_EQ(RewardCropRect(192, 128, 0.1, 32), (std::array<int, 4>{80, 48, 32, 32}));
  EXPECT_EQ(RewardCropRect(20, 20, 0.5, 32), (std::array<int, 4>{0, 0, 20, 20}));
  EXPECT_EQ(RewardCropRect(192, 128, 1.0, 32), (std::array<int, 4>{0, 0, 192, 128}));
  std::vector<double> quality;
  for (const Json& r : ReadTelemetry(TelemetryPath(dir))) {
    if (r.value("event", "") == "control") quality.push_back(r.at("ctrl_quality"));
  }
  ASSERT_EQ(quality.size(), 2u);
  EXPECT_TRUE(std::isfinite(quality[0]) && std::isfinite(quality[1]));
  o.reward_crop = 0;
  EXPECT_THROW(o.Check(), UserError);
  o.reward_crop = 1.5;
  EXPECT_THROW(o.Check(), UserError);
}

TEST(WsNerfController, OptionsReadStrictlyAndVariantsAreNamed) {
  EXPECT_EQ(ParseWsNerfVariant("no-mamba"), WsNerfVariant::kNoMamba);
  EXPECT_THROW(ParseWsNerfVariant("no-memory"), UserError);
  const WsNerfOptions o = ReadWsNerfOptions(
      Json{{"executors", "x"}, {"variant", "no-mamba"}, {"damping", {{"delta", 2.0}}}}, "test");
  EXPECT_FALSE(o.memory.use_mamba);  // the variant decides
  EXPECT_EQ(o.damping.delta, 2.0);
  EXPECT_THROW(ReadWsNerfOptions(Json{{"control_evry", 3}}, "test"), UserError);
  EXPECT_THROW(ReadWsNerfOptions(Json{{"probe_crop", 100}}, "test"), UserError);
  EXPECT_THROW(ReadWsNerfOptions(Json{{"damping", {{"betta", 1}}}}, "test"), UserError);
  const Json round = WsNerfOptionsToJson(o);
  EXPECT_EQ(WsNerfOptionsToJson(ReadWsNerfOptions(round, "round trip")), round);
}

}  // namespace
}  // namespace wsnerf
