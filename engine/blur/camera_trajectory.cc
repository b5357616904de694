#include "engine/blur/camera_trajectory.h"

#include <random>

#include "core/error.h"

namespace wsnerf {
namespace {
// Below this squared angle the exact formulas are replaced by their Taylor series; the exact
// branch gets a safe argument so that its (unused) gradient is finite ("double where").
constexpr double kSmallAngleSq = 1e-10;
}  // namespace

TrajectoryModel ParseTrajectoryModel(const std::string& name, const std::string& context) {
  return ParseEnum<TrajectoryModel>(name, context);
}

const char* TrajectoryModelName(TrajectoryModel model) {
  return EnumName(model);
}

void TrajectoryOptions::Check() const {
  WSNERF_USER_CHECK(num_virtual_cameras >= 1 && num_virtual_cameras <= 64,
                    "blur.trajectory.num_virtual_cameras must be in [1, 64], got ",
                    num_virtual_cameras);
  WSNERF_USER_CHECK(initial_noise >= 0 && initial_noise < 0.1,
                    "blur.trajectory.initial_noise must be in [0, 0.1), got ", initial_noise);
}

at::Tensor QuatMultiply(const at::Tensor& a, const at::Tensor& b) {
  std::vector<at::Tensor> p = a.unbind(-1), q = b.unbind(-1);
  const at::Tensor &aw = p[0], &ax = p[1], &ay = p[2], &az = p[3];
  const at::Tensor &bw = q[0], &bx = q[1], &by = q[2], &bz = q[3];
  return at::stack({aw * bw - ax * bx - ay * by - az * bz,
                    aw * bx + ax * bw + ay * bz - az * by,
                    aw * by - ax * bz + ay * bw + az * bx,
                    aw * bz + ax * by - ay * bx + az * bw},
                   -1);
}

at::Tensor QuatConjugate(const at::Tensor& q) {
  return at::cat({q.narrow(-1, 0, 1), -q.narrow(-1, 1, 3)}, -1);
}

at::Tensor QuatFromRotationVector(const at::Tensor& r) {
  at::Tensor theta_sq = (r * r).sum(-1, /*keepdim=*/true);
  at::Tensor small = theta_sq < kSmallAngleSq;
  at::Tensor theta = at::sqrt(at::where(small, at::ones_like(theta_sq), theta_sq));
  at::Tensor half = 0.5 * theta;
  at::Tensor real = at::where(small, 1.0 - theta_sq / 8.0, at::cos(half));
  at::Tensor scale = at::where(small, 0.5 - theta_sq / 48.0, at::sin(half) / theta);
  return at::cat({real, scale * r}, -1);
}

at::Tensor QuatToRotationVector(const at::Tensor& q_in) {
  // q and -q are the same rotation; w >= 0 gives the shortest path.
  at::Tensor sign = at::where(q_in.narrow(-1, 0, 1) < 0, -at::ones_like(q_in.narrow(-1, 0, 1)),
                              at::ones_like(q_in.narrow(-1, 0, 1)));
  at::Tensor q = q_in * sign;
  at::Tensor w = q.narrow(-1, 0, 1);
  at::Tensor v = q.narrow(-1, 1, 3);
  at::Tensor n_sq = (v * v).sum(-1, /*keepdim=*/true);
  at::Tensor small = n_sq < kSmallAngleSq;
  at::Tensor n = at::sqrt(at::where(small, at::ones_like(n_sq), n_sq));
  // angle = 2 atan2(|v|, w); factor = angle / |v|, Taylor: 2/w - 2|v|^2 / (3 w^3).
  at::Tensor factor = at::where(small, 2.0 / w - 2.0 * n_sq / (3.0 * w * w * w),
                                2.0 * at::atan2(n, w) / n);
  return factor * v;
}

at::Tensor QuatToRotationMatrix(const at::Tensor& q) {
  std::vector<at::Tensor> c = q.unbind(-1);
  const at::Tensor &w = c[0], &x = c[1], &y = c[2], &z = c[3];
  at::Tensor r0 = at::stack({1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)}, -1);
  at::Tensor r1 = at::stack({2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)}, -1);
  at::Tensor r2 = at::stack({2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}, -1);
  return at::stack({r0, r1, r2}, -2);
}

void InterpolateTrajectory(TrajectoryModel model, const at::Tensor& control,
                           const at::Tensor& u_in, at::Tensor* rotation, at::Tensor* translation) {
  WSNERF_CHECK(control.dim() == 3 && control.size(2) == 6, "control must be [P, K, 6]");
  const int64_t n = u_in.size(0);
  at::Tensor u = u_in.to(control.scalar_type()).view({1, n, 1});  // [1, n, 1]
  at::Tensor q_knots = QuatFromRotationVector(control.narrow(2, 0, 3));  // [P, K, 4]
  at::Tensor t_knots = control.narrow(2, 3, 3);                          // [P, K, 3]
  auto knot = [](const at::Tensor& x, int64_t k) { return x.select(1, k).unsqueeze(1); };
  if (model == TrajectoryModel::kLinear) {
    WSNERF_CHECK(control.size(1) == 2, "linear trajectory needs 2 control poses");
    at::Tensor q0 = knot(q_knots, 0), q1 = knot(q_knots, 1);
    at::Tensor delta = QuatToRotationVector(QuatMultiply(QuatConjugate(q0), q1));  // [P,1,3]
    *rotation = QuatMultiply(q0.expand({-1, n, 4}), QuatFromRotationVector(u * delta));
    *translation = (1 - u) * knot(t_knots, 0) + u * knot(t_knots, 1);
    return;
  }
  WSNERF_CHECK(model == TrajectoryModel::kCubic && control.size(1) == 4, "cubic trajectory needs 4 control poses");
  at::Tensor u2 = u * u, u3 = u2 * u;
  // Uniform cubic B-spline basis and its cumulative form (B~_j = sum_{i>=j} B_i).
  at::Tensor b0 = (1 - u) * (1 - u) * (1 - u) / 6.0;
  at::Tensor b1 = (3 * u3 - 6 * u2 + 4) / 6.0;
  at::Tensor b2 = (-3 * u3 + 3 * u2 + 3 * u + 1) / 6.0;
  at::Tensor b3 = u3 / 6.0;
  *translation = b0 * knot(t_knots, 0) + b1 * knot(t_knots, 1) + b2 * knot(t_knots, 2) +
                 b3 * knot(t_knots, 3);
  at::Tensor cumulative[3] = {b1 + b2 + b3, b2 + b3, b3};
  at::Tensor q = knot(q_knots, 0).expand({-1, n, 4});
  for (int j = 1; j <= 3; ++j) {
    at::Tensor delta = QuatToRotationVector(
        QuatMultiply(QuatConjugate(knot(q_knots, j - 1)), knot(q_knots, j)));
    q = QuatMultiply(q, QuatFromRotationVector(cumulative[j - 1] * delta));
  }
  *rotation = q;
}

CameraTrajectories::CameraTrajectories(int num_views, const TrajectoryOptions& options,
                                       uint64_t seed)
    : options_(options) {
  options_.Check();
  WSNERF_CHECK(num_views >= 1, "no views");
  const int k = options_.NumControlPoses();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  control_ = at::zeros({num_views, k, 6}, at::kFloat);
  float* data = control_.data_ptr<float>();
  for (int64_t i = 0; i < control_.numel(); ++i) {
    data[i] = static_cast<float>(options_.initial_noise * normal(rng));
  }
  control_.set_requires_grad(true);
}

void CameraTrajectories::AnchorMiddle() {
  at::NoGradGuard no_grad;
  const at::Tensor weights =
      options_.model == TrajectoryModel::kCubic
          ? at::tensor({1.0f, 23.0f, 23.0f, 1.0f}, at::kFloat) / 48.0f
          : at::tensor({0.5f, 0.5f}, at::kFloat);
  const at::Tensor middle = (control_ * weights.view({1, -1, 1})).sum(1, /*keepdim=*/true);
  control_.sub_(middle);
}

at::Tensor CameraTrajectories::Times() const {
  const int n = options_.num_virtual_cameras;
  if (n == 1) return at::full({1}, 0.5f, at::kFloat);
  return at::linspace(0.0, 1.0, n, at::kFloat);
}

void CameraTrajectories::VirtualOffsets(const at::Tensor& views, at::Tensor* rotation,
                                        at::Tensor* translation) const {
  InterpolateTrajectory(options_.model, control_.index_select(0, views), Times(), rotation,
                        translation);
  const int n = options_.num_virtual_cameras;
  if (options_.anchor_middle && n % 2 == 1 && rotation->requires_grad()) {
    // The middle camera sits at the anchored middle (identity offset after every step: exactly
    // for the linear model, to first order for the cubic one's rotations), so its
    // pose gradient is a common mode of the start and end offsets that AnchorMiddle discards.
    // Detached, it stays out of Adam's moments too: the sharp render's guide loss (ws-nerf)
    // otherwise inflated them and slowed the start-to-end updates that learn the blur. The
    // values are unchanged.
    at::Tensor middle = at::zeros({1, n, 1}, rotation->options());
    middle.select(1, options_.MiddleIndex()).fill_(1.0);
    *rotation = *rotation * (1 - middle) + rotation->detach() * middle;
    *translation = *translation * (1 - middle) + translation->detach() * middle;
  }
}

at::Tensor CameraTrajectories::VirtualOffsetMatrix(int view, int k) const {
  at::NoGradGuard no_grad;
  at::Tensor q, t;
  VirtualOffsets(at::full({1}, view, at::kLong), &q, &t);
  at::Tensor m = at::eye(4, at::kDouble);
  m.narrow(0, 0, 3).narrow(1, 0, 3).copy_(QuatToRotationMatrix(q.select(1, k)).squeeze(0));
  m.narrow(0, 0, 3).select(1, 3).copy_(t.select(1, k).squeeze(0));
  return m;
}

}  // namespace wsnerf
