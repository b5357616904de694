#pragma once
// The progress-aware damping trigger (SPEC 6 "Damping", paper III-D): an EMA of the reward and
// the variance of its last W values decide I_damp after a warm-up; while damped the confidence
// decays exponentially from its value at the start and the routing moves toward the
// conservative expert; when damping ends the confidence resumes from the decayed value.
//
// Time t counts control steps (SPEC 6: "the paper's t" is the control step), one per Update();
// rates are per control step. Per control step the caller runs, in this order:
//   damped = damping.Update(R_t, step, total_steps);
//   C = damping.Confidence(C_raw);  W = damping.Routing(W_raw);
// and uses (1 - damped) C in the loss weight and W in the guide.
//
// Our reading where the paper is silent:
//  * Rbar starts at the first reward after warm-up (no bias toward 0, which would look like a
//    stall);
//  * Var is the population variance (divide by n) of the last min(W, n) rewards R_t included:
//    the window is the whole set examined, not a sample of a larger one, and one reward gives 0;
//  * warm-up: while step < warmup_fraction * total_steps there is no damping and the rewards
//    are not fed into Rbar or the window: Rbar starts at the first reward after warm-up. (Fed
//    in, the first reward, from an untrained field to its first control step, is two orders of
//    magnitude above the late ones and kept Rbar > 0 for a whole quick run, so the epsilon
//    trigger could never fire; control_steps() counts the rewards fed in);
//  * C_{t0} is the undamped confidence at the first control step of the episode t0 (the first
//    Confidence() call after the trigger); while damped C = C_{t0} exp(-lambda (t - t0));
//  * resume (hand-over ramp): damping ending at t1 leaves C_end = C_{t0} exp(-lambda (t1 - t0))
//    and C = min(C_raw, C_end exp(mu (t - t1))) with mu = recovery_rate, until the first control
//    step where C_raw <= the ramp, from which on C = C_raw again. C is thus continuous at t1 and
//    climbs back no faster than the ramp, however high the controller's raw value is;
//  * routing while damped: W = (1 - a) W_raw + a e_conservative, a = 1 - exp(-nu (t - t0)),
//    nu = routing_rate; W = W_raw when not damped. (The guide loss is off while damped, so these
//    values matter as the C_{t-1}, W_{t-1} of the online update and for telemetry.)

#include <ATen/ATen.h>

#include <cstdint>
#include <deque>
#include <limits>
#include <map>
#include <string>

namespace wsnerf {

struct DampingOptions {
  // EMA factor beta of Rbar_t = beta Rbar_{t-1} + (1 - beta) R_t; 0.9 averages about the last
  // ten control steps, long enough to ride out one noisy reward, short enough to see a trend.
  double beta = 0.9;
  // Damp when Rbar_t < epsilon (the paper's "near-zero reward threshold" of a guard "to prevent
  // over-correction during late-stage optimization"), in reward units (NIQE points per control
  // step for the default -NIQE reward; rescale for another Q, like delta). 1 damps once the
  // smoothed gain stalls under one NIQE point per control step, not only when the quality falls.
  // Measured on the quick motion scene (3 seeds, README): with epsilon 0 the reward never fell,
  // damping never fired, and the guide kept pulling the field toward the 2D estimate, which by
  // then was worse than the field's own render: 20.11 +- 0.05 dB against bad-nerf's 20.35; with
  // epsilon 1 damping starts at step ~325 of 600 and ws-nerf gives 20.42 +- 0.05 (+0.05 to
  // +0.09 dB over bad-nerf, seed by seed). With epsilon 100 (guide only during warm-up) seed 0
  // gave 20.34: the early guide helps, the late one hurts.
  double epsilon = 1.0;
  // Number W of most recent rewards (R_t included) whose variance is compared with delta. 8
  // control steps: enough values for a variance, still a local oscillation measure.
  int variance_window = 8;
  // Oscillation tolerance delta in squared reward units. The default suits the -NIQE reward: a
  // standard deviation of 1 NIQE point between control steps is oscillation (sharp vs blurred
  // images differ by a few points). Rescale for another Q.
  double delta = 1.0;
  // No damping before this fraction of the training iterations (the early field changes fast
  // and its rewards are large and noisy by nature).
  double warmup_fraction = 0.2;
  // lambda: per control step decay rate of C while damped (0.1: halves in 7 control steps).
  double decay_rate = 0.1;
  // mu: per control step growth rate of the resume ramp after damping (equal to lambda: the
  // confidence comes back as fast as it went).
  double recovery_rate = 0.1;
  // nu: per control step rate of W toward the conservative expert while damped (0.2: two thirds
  // of the way in 5 control steps, since a damped state is one the 2D prior should dominate).
  double routing_rate = 0.2;
  // Index of the conservative expert (E1 = D).
  int conservative_index = 0;

  void Check() const;
};

class Damping {
 public:
  explicit Damping(const DampingOptions& options = {});

  // Feeds the reward of a control step at training iteration `step` of `total_steps`; returns
  // I_damp for this control step.
  bool Update(double reward, int64_t step, int64_t total_steps);
  // The confidence to use at the current control step given the controller's raw C (header
  // comment). Records C_{t0} on the first call of a damping episode.
  double Confidence(double c_raw);
  // The routing weights to use ([K] or [B,K]; a copy). Needs K > conservative_index.
  at::Tensor Routing(const at::Tensor& w_raw) const;

  bool damped() const { return damped_; }
  double rbar() const { return rbar_; }
  double variance() const { return variance_; }
  // Control steps seen (t of the last Update).
  int64_t control_steps() const { return count_; }
  // Iteration at which the current (or last) damping episode started; -1 before any.
  int64_t damping_start_step() const { return t0_step_; }
  // C_{t0} of the current or last episode; NaN until recorded.
  double start_confidence() const { return c_t0_; }
  // True while the resume ramp caps the confidence.
  bool recovering() const { return recovering_; }

  // Everything Update/Confidence depend on as named tensors ("count", "rbar", "window", ...;
  // the caller adds its prefix), for checkpoints; LoadState restores it exactly (the same
  // doubles bit for bit). UserError naming the key when one is missing or of the wrong shape
  // (e.g. variance_window changed).
  std::map<std::string, at::Tensor> State() const;
  void LoadState(const std::map<std::string, at::Tensor>& state);

  const DampingOptions& options() const { return options_; }

 private:
  DampingOptions options_;
  int64_t count_ = 0;           // control steps seen
  double rbar_ = 0.0;           // EMA of the rewards
  double variance_ = 0.0;       // population variance of the window
  std::deque<double> window_;   // last <= W rewards, oldest first
  bool damped_ = false;
  int64_t t0_ = -1;             // control step where the episode started
  int64_t t0_step_ = -1;        // its training iteration
  double c_t0_ = std::numeric_limits<double>::quiet_NaN();  // C_{t0} (NaN until recorded)
  bool recovering_ = false;     // resume ramp active
  int64_t t1_ = -1;             // control step where the last episode ended
  double c_end_ = 0.0;          // decayed value at t1
};

}  // namespace wsnerf
