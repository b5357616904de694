// DeepDeblurRF's alternation (methods/deepdeblurrf_hooks.h) on the small analytic scene: the
// field trains on the guide only, D refreshes at the cycle boundaries, a killed run resumes, and
// the restart option reinitialises the field at each boundary.
#include "methods/deepdeblurrf_hooks.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/testing.h"
#include "engine/field/field.h"
#include "engine/trainer/telemetry.h"
#include "engine/trainer/trainer.h"
#include "engine/trainer/trainer_test_scene.h"

namespace wsnerf {
namespace {

TrainerOptions SmallOptions(int iterations) { return testing::SmallGuidedTrainerOptions(iterations); }

const Scene& BlurryScene() {
  static const Scene scene = testing::MakeSmallBlurryScene("ddrf_scene");
  return scene;
}

// Stand-ins for N0 and Ng with hand-checkable outputs.
at::Tensor HalfOf(const at::Tensor& b) { return 0.5 * b; }
at::Tensor MeanOf(const at::Tensor& b, const at::Tensor& s) { return 0.5 * (b + s); }

// Stops the run at `kill_at` as a killed process would (after the checkpoint of an earlier step).
class KilledDeepDeblurRfHooks : public DeepDeblurRfHooks {
 public:
  using DeepDeblurRfHooks::DeepDeblurRfHooks;
  int64_t kill_at = -1;
  std::vector<Schedule> Schedules() const override {
    std::vector<Schedule> s = DeepDeblurRfHooks::Schedules();
    s.push_back({"kill", kill_at});
    return s;
  }
  std::map<std::string, double> OnSchedule(const std::string& name, int64_t step,
                                           TrainerAccess& trainer) override {
    if (name == "kill") throw std::runtime_error("simulated kill");
    return DeepDeblurRfHooks::OnSchedule(name, step, trainer);
  }
};

TEST(DeepDeblurRfHooks, GuideOnlyTrainingRefreshesAtBoundariesAndResumes) {
  DeepDeblurRfOptions options;
  options.cycles.cycles = 3;
  options.cycles.cycle_weights = {1, 1, 2};  // 12 steps: refresh after 3 and 6
  const std::string dir = wsnerf::testing::MakeTempDir("ddrf_hooks");
  auto make = [&] {
    return std::make_shared<DeepDeblurRfHooks>(
        options, std::make_unique<GuideTargets>(HalfOf, MeanOf), Json{{"n0", "test"}});
  };
  TrainerOptions trainer_options = SmallOptions(12);
  {
    // Killed at step 7, between the two refreshes; the last checkpoint is step 5's.
    auto killed = std::make_shared<KilledDeepDeblurRfHooks>(
        options, std::make_unique<GuideTargets>(HalfOf, MeanOf), Json{{"n0", "test"}});
    killed->kill_at = 7;
    Trainer t(BlurryScene(), trainer_options, 2, dir, killed);
    EXPECT_THROW(t.Train(), std::runtime_error);
  }
  auto hooks = make();
  Trainer trainer(BlurryScene(), trainer_options, 2, dir, hooks);
  TrainSummary summary = trainer.Train();
  EXPECT_EQ(summary.resumed_from, 5);
  const Json record = hooks->ResultsRecord();
  EXPECT_EQ(record.at("guide").at("refresh_steps"), (Json{3, 6}));
  EXPECT_EQ(record.at("guide").at("cycles").at("cycles"), 3);
  // Refreshed at 3 before the kill, restored from step 5's checkpoint, refreshed at 6.
  EXPECT_EQ(record.at("guide").at("refreshes_done"), 2);
  std::vector<int64_t> refresh_steps;
  bool guide_logged = false, recon_weighted = false;
  for (const Json& r : ReadTelemetry(TelemetryPath(dir))) {
    if (r.value("event", "") == "refresh") refresh_steps.push_back(r.at("step"));
    if (r.contains("loss_guide")) guide_logged = true;
    // The total loss is the guide loss alone: the reconstruction term has weight 0.
    if (r.contains("loss_guide") && r.contains("loss") &&
        std::abs(r.at("loss").get<double>() - r.at("loss_guide").get<double>()) > 1e-9) {
      recon_weighted = true;
    }
  }
  EXPECT_EQ(refresh_steps, (std::vector<int64_t>{3, 6}));
  EXPECT_TRUE(guide_logged);
  EXPECT_FALSE(recon_weighted);
}

TEST(DeepDeblurRfHooks, RestartReinitialisesTheFieldAtEachBoundary) {
  auto run = [](bool restart) {
    DeepDeblurRfOptions options;
    options.cycles.cycles = 2;
    options.cycles.cycle_weights = {1, 1};
    options.cycles.restart_field = restart;
    auto hooks = std::make_shared<DeepDeblurRfHooks>(
        options, std::make_unique<GuideTargets>(HalfOf, MeanOf), Json::object());
    Trainer trainer(BlurryScene(), SmallOptions(4), 3, "", hooks);
    trainer.Train();
    return trainer.field().parameters()[0].detach().clone();
  };
  // The restart at step 2 is the only difference between the two runs.
  EXPECT_FALSE(at::equal(run(true), run(false)));
  EXPECT_TRUE(at::equal(run(false), run(false)));
  EXPECT_THROW(ReadDeepDeblurRfOptions(Json{{"cycles", {{"cycles", 0}}}}, "test"), UserError);
  EXPECT_THROW(ReadDeepDeblurRfOptions(Json{{"cycles", {{"cycle_weigths", Json::array()}}}}, "test"),
               UserError);
  const DeepDeblurRfOptions two =
      ReadDeepDeblurRfOptions(Json{{"cycles", {{"cycles", 2}, {"cycle_weights", {1, 3}}}}}, "test");
  EXPECT_EQ(CycleBoundaries(two.cycles, 100), (std::vector<int64_t>{25}));
}

}  // namespace
}  // namespace wsnerf
