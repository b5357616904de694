#include "engine/blur/camera_trajectory.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "core/error.h"

namespace wsnerf {
namespace {

Eigen::Matrix3d ToEigen(const at::Tensor& r) {
  at::Tensor c = r.to(at::kDouble).contiguous();
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = c[i][j].item<double>();
  return m;
}

TEST(Quaternion, ExpLogMatchEigen) {
  for (const Eigen::Vector3d& w : {Eigen::Vector3d(0.3, -0.2, 0.5), Eigen::Vector3d(1e-7, 0, 0),
                                   Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(-2.0, 1.0, 0.5)}) {
    at::Tensor r = at::tensor({w.x(), w.y(), w.z()}, at::kDouble);
    at::Tensor q = QuatFromRotationVector(r);
    Eigen::Matrix3d expected = w.norm() > 0
                                   ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix()
                                   : Eigen::Matrix3d::Identity();
    EXPECT_LT((ToEigen(QuatToRotationMatrix(q)) - expected).norm(), 1e-9) << w.transpose();
    at::Tensor back = QuatToRotationVector(q);
    EXPECT_TRUE(at::allclose(back, r, 1e-9, 1e-12)) << back;
  }
}

TEST(Trajectory, LinearEndpointsAndSlerp) {
  // Start: rotation 0.2 rad about z, translation (1,0,0); end: 0.6 rad about z, (0,2,0).
  at::Tensor control = at::zeros({1, 2, 6}, at::kDouble);
  control[0][0][2] = 0.2;
  control[0][0][3] = 1.0;
  control[0][1][2] = 0.6;
  control[0][1][4] = 2.0;
  at::Tensor q, t;
  InterpolateTrajectory(TrajectoryModel::kLinear, control, at::tensor({0.0, 0.25, 1.0}, at::kDouble), &q, &t);
  ASSERT_EQ(q.sizes(), (at::IntArrayRef{1, 3, 4}));
  at::Tensor angles = QuatToRotationVector(q[0]).select(1, 2);
  EXPECT_NEAR(angles[0].item<double>(), 0.2, 1e-12);
  EXPECT_NEAR(angles[1].item<double>(), 0.3, 1e-12);  // slerp: constant angular speed
  EXPECT_NEAR(angles[2].item<double>(), 0.6, 1e-12);
  EXPECT_NEAR(t[0][1][0].item<double>(), 0.75, 1e-12);
  EXPECT_NEAR(t[0][1][1].item<double>(), 0.5, 1e-12);
}

TEST(Trajectory, SlerpOfGeneralRotationsIsOnTheGeodesic) {
  Eigen::Vector3d a(0.1, 0.4, -0.3), b(-0.5, 0.2, 0.7);
  at::Tensor control = at::tensor({a.x(), a.y(), a.z(), 0.0, 0.0, 0.0,
                                   b.x(), b.y(), b.z(), 0.0, 0.0, 0.0}, at::kDouble).view({1, 2, 6});
  at::Tensor q, t;
  InterpolateTrajectory(TrajectoryModel::kLinear, control, at::tensor({0.5}, at::kDouble), &q, &t);
  Eigen::Quaterniond qa(Eigen::AngleAxisd(a.norm(), a.normalized()));
  Eigen::Quaterniond qb(Eigen::AngleAxisd(b.norm(), b.normalized()));
  Eigen::Matrix3d expected = qa.slerp(0.5, qb).toRotationMatrix();
  EXPECT_LT((ToEigen(QuatToRotationMatrix(q[0][0])) - expected).norm(), 1e-9);
}

TEST(Trajectory, CubicWithEqualKnotsIsConstantAndSmooth) {
  at::Tensor knot = at::tensor({0.1, -0.2, 0.3, 0.5, 0.0, -1.0}, at::kDouble);
  at::Tensor control = knot.view({1, 1, 6}).expand({1, 4, 6}).contiguous();
  at::Tensor q, t;
  InterpolateTrajectory(TrajectoryModel::kCubic, control, at::linspace(0, 1, 5, at::kDouble), &q, &t);
  for (int k = 0; k < 5; ++k) {
    EXPECT_TRUE(at::allclose(QuatToRotationVector(q[0][k]), knot.narrow(0, 0, 3), 1e-9, 1e-12));
    EXPECT_TRUE(at::allclose(t[0][k], knot.narrow(0, 3, 3), 1e-12, 1e-12));
  }
  // Knots on a line: translation follows the B-spline of the knots (u=0: (k0+4k1+k2)/6).
  at::Tensor line = at::zeros({1, 4, 6}, at::kDouble);
  for (int j = 0; j < 4; ++j) line[0][j][3] = j;
  InterpolateTrajectory(TrajectoryModel::kCubic, line, at::tensor({0.0, 1.0}, at::kDouble), &q, &t);
  EXPECT_NEAR(t[0][0][0].item<double>(), 1.0, 1e-12);
  EXPECT_NEAR(t[0][1][0].item<double>(), 2.0, 1e-12);
}

TEST(Trajectory, GradientsFlowIntoZeroOffsets) {
  for (TrajectoryModel model : {TrajectoryModel::kLinear, TrajectoryModel::kCubic}) {
    TrajectoryOptions options;
    options.model = model;
    options.initial_noise = 0.0;
    options.num_virtual_cameras = 5;
    CameraTrajectories trajectories(3, options, 1);
    at::Tensor q, t;
    trajectories.VirtualOffsets(at::tensor({2, 0}, at::kLong), &q, &t);
    ASSERT_EQ(q.sizes(), (at::IntArrayRef{2, 5, 4}));
    // A loss that depends on rotation and translation of every virtual camera.
    at::Tensor target = at::tensor({0.1f, 0.2f, -0.3f}, at::kFloat);
    at::Tensor r = QuatToRotationMatrix(q);
    at::Tensor loss = (at::matmul(r, target) - target.flip(0)).pow(2).sum() + (t - 0.5).pow(2).sum();
    loss.backward();
    at::Tensor grad = trajectories.parameters().grad();
    ASSERT_TRUE(grad.defined()) << TrajectoryModelName(model);
    EXPECT_TRUE(at::isfinite(grad).all().item<bool>()) << TrajectoryModelName(model);
    EXPECT_GT(grad[2].abs().sum().item<float>(), 1e-3) << TrajectoryModelName(model);
    EXPECT_GT(grad[0].abs().sum().item<float>(), 1e-3) << TrajectoryModelName(model);
    EXPECT_EQ(grad[1].abs().sum().item<float>(), 0.0f) << TrajectoryModelName(model);  // view 1 not in the batch
    // Every control pose receives a rotation gradient.
    for (int k = 0; k < options.NumControlPoses(); ++k) {
      EXPECT_GT(grad[2][k].narrow(0, 0, 3).abs().sum().item<float>(), 0.0f) << TrajectoryModelName(model) << k;
    }
  }
}

TEST(Trajectory, NumericGradientOfSlerpMatches) {
  at::Tensor control = at::tensor({0.05, 0.1, -0.02, 0.0, 0.0, 0.0, 0.2, -0.1, 0.3, 0.0, 0.0, 0.0},
                                  at::kDouble).view({1, 2, 6}).set_requires_grad(true);
  auto f = [](const at::Tensor& c) {
    at::Tensor q, t;
    InterpolateTrajectory(TrajectoryModel::kLinear, c, at::tensor({0.3, 0.7}, at::kDouble), &q, &t);
    return (QuatToRotationMatrix(q) * at::arange(9, at::kDouble).view({3, 3})).sum();
  };
  f(control).backward();
  at::Tensor analytic = control.grad().clone();
  const double h = 1e-6;
  for (int i = 0; i < 12; ++i) {
    if (i % 6 >= 3) continue;
    at::Tensor plus = control.detach().clone(), minus = control.detach().clone();
    plus.view(-1)[i] += h;
    minus.view(-1)[i] -= h;
    const double numeric = (f(plus).item<double>() - f(minus).item<double>()) / (2 * h);
    EXPECT_NEAR(analytic.view(-1)[i].item<double>(), numeric, 1e-6) << i;
  }
}

TEST(Trajectory, OptionsAreChecked) {
  TrajectoryOptions options;
  EXPECT_THROW(ParseTrajectoryModel("spline"), UserError);
  EXPECT_EQ(ParseTrajectoryModel("cubic"), TrajectoryModel::kCubic);
  EXPECT_STREQ(TrajectoryModelName(ParseTrajectoryModel("linear")), "linear");
  options.num_virtual_cameras = 0;
  EXPECT_THROW(options.Check(), UserError);
  options.num_virtual_cameras = 7;
  EXPECT_EQ(options.MiddleIndex(), 3);
  CameraTrajectories trajectories(2, options, 5);
  at::Tensor u = trajectories.Times();
  EXPECT_FLOAT_EQ(u[3].item<float>(), 0.5f);
}

}  // namespace
}  // namespace wsnerf

namespace wsnerf {
namespace {

TEST(CameraTrajectory, AnchorMiddleKeepsTheMiddleVirtualCameraAtThePose) {
  for (TrajectoryModel model : {TrajectoryModel::kLinear, TrajectoryModel::kCubic}) {
    TrajectoryOptions options;
    options.model = model;
    options.initial_noise = 0.05;
    CameraTrajectories trajectories(3, options, 7);
    const int mid = options.MiddleIndex();
    EXPECT_GT((trajectories.VirtualOffsetMatrix(1, mid) - at::eye(4, at::kDouble)).abs().max()
                  .item<double>(), 1e-3) << TrajectoryModelName(model);
    trajectories.AnchorMiddle();
    const at::Tensor middle = trajectories.VirtualOffsetMatrix(1, mid);
    // Translation exactly, rotation exactly (linear) or to first order (cubic).
    EXPECT_LT(middle.narrow(0, 0, 3).select(1, 3).abs().max().item<double>(), 1e-6) << TrajectoryModelName(model);
    EXPECT_LT((middle - at::eye(4, at::kDouble)).abs().max().item<double>(),
              model == TrajectoryModel::kLinear ? 1e-6 : 5e-3) << TrajectoryModelName(model);
    // The blur itself (start vs end) is kept.
    EXPECT_GT((trajectories.VirtualOffsetMatrix(1, 0) - trajectories.VirtualOffsetMatrix(1, 6))
                  .abs().max().item<double>(), 1e-2) << TrajectoryModelName(model);
  }
}

TEST(CameraTrajectory, AnchoredMiddleCameraCarriesNoPoseGradient) {
  // A loss on the middle camera alone (the sharp render's guide loss) reaches the offsets only
  // when the middle is free; anchored, its pose is fixed and it must leave Adam's moments alone.
  for (const bool anchored : {true, false}) {
    TrajectoryOptions options;
    options.anchor_middle = anchored;
    options.initial_noise = 0.01;
    CameraTrajectories trajectories(2, options, 3);
    at::Tensor q, t;
    trajectories.VirtualOffsets(at::tensor({0, 1}, at::kLong), &q, &t);
    const int mid = options.MiddleIndex();
    ((q.select(1, mid) - 0.3).pow(2).sum() + (t.select(1, mid) - 0.5).pow(2).sum()).backward();
    const float middle_grad = trajectories.parameters().grad().abs().sum().item<float>();
    if (anchored) {
      EXPECT_EQ(middle_grad, 0.0f);
    } else {
      EXPECT_GT(middle_grad, 1e-3f);
    }
    // The other cameras keep their gradient (the blur is still learned) and every value is the
    // same as without the detach.
    trajectories.parameters().mutable_grad() = at::Tensor();
    at::Tensor q2, t2;
    trajectories.VirtualOffsets(at::tensor({0, 1}, at::kLong), &q2, &t2);
    ((q2.select(1, 0) - 0.3).pow(2).sum() + (t2.select(1, 6) - 0.5).pow(2).sum()).backward();
    EXPECT_GT(trajectories.parameters().grad().abs().sum().item<float>(), 1e-3f) << anchored;
    at::Tensor q_ref, t_ref;
    InterpolateTrajectory(options.model, trajectories.parameters().detach(), trajectories.Times(),
                          &q_ref, &t_ref);
    EXPECT_TRUE(at::equal(q2.detach(), q_ref)) << anchored;
    EXPECT_TRUE(at::equal(t2.detach(), t_ref)) << anchored;
  }
}

}  // namespace
}  // namespace wsnerf
