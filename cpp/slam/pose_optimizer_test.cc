#include "slam/pose_optimizer.h"

#include <gtest/gtest.h>

#include <random>

#include "slam/test_scene.h"

namespace mavcore::slam {
namespace {

std::vector<PoseMeasurement> Measurements(const Intrinsics& K, const Pose& T_cam_world, int n,
                                          double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> g(0.0, noise);
  std::vector<PoseMeasurement> ms;
  const Pose T_world_cam = T_cam_world.inverse();
  while (static_cast<int>(ms.size()) < n) {
    const Eigen::Vector3d pc(u(rng) * 1.5, u(rng) * 1.0, 2.0 + u(rng));
    const Eigen::Vector2d uv = K.Project(pc);
    if (!K.InImage(uv, 0)) continue;
    PoseMeasurement m;
    m.point_world = T_world_cam * pc;
    m.uv = uv + Eigen::Vector2d(g(rng), g(rng));
    m.sigma = 1.0;
    ms.push_back(m);
  }
  return ms;
}

Pose Perturbed(const Pose& T, double dt, double dr) {
  Eigen::Matrix<double, 6, 1> xi;
  xi << dt, -dt, 0.5 * dt, dr, -0.5 * dr, dr;
  return ExpSE3(xi) * T;
}

TEST(SlamPoseOptimizer, AnalyticJacobianMatchesNumeric) {
  const Intrinsics K = testing::TestCamera();
  const Pose T = Perturbed(Pose::Identity(), 0.1, 0.05);
  PoseMeasurement m;
  m.point_world = Eigen::Vector3d(0.3, -0.2, 2.5);
  m.uv = Eigen::Vector2d(300, 200);
  Eigen::Vector2d r;
  Eigen::Matrix<double, 2, 6> J;
  ASSERT_TRUE(ReprojectionJacobian(K, T, m, &r, &J));
  const double h = 1e-6;
  for (int k = 0; k < 6; ++k) {
    Eigen::Matrix<double, 6, 1> xi = Eigen::Matrix<double, 6, 1>::Zero();
    xi(k) = h;
    Eigen::Vector2d rp, rm;
    ReprojectionJacobian(K, ExpSE3(xi) * T, m, &rp, nullptr);
    ReprojectionJacobian(K, ExpSE3(-xi) * T, m, &rm, nullptr);
    const Eigen::Vector2d numeric = (rp - rm) / (2 * h);
    EXPECT_NEAR((numeric - J.col(k)).norm(), 0.0, 1e-4 * (1 + J.col(k).norm())) << "column " << k;
  }
}

TEST(SlamPoseOptimizer, ExpLogRoundTrip) {
  Eigen::Matrix<double, 6, 1> xi;
  xi << 0.3, -0.1, 0.7, 0.4, -0.2, 0.9;
  EXPECT_NEAR((LogSE3(ExpSE3(xi)) - xi).norm(), 0.0, 1e-12);
}

TEST(SlamPoseOptimizer, RecoversExactPoseFromNoiseFreeProjections) {
  const Intrinsics K = testing::TestCamera();
  const Pose truth = Perturbed(Pose::Identity(), 0.2, 0.1);
  const auto ms = Measurements(K, truth, 80, 0.0, 3);
  const PoseEstimate est = OptimizePose(K, ms, Perturbed(truth, 0.05, 0.03), 15);
  EXPECT_TRUE(est.converged);
  EXPECT_EQ(est.num_inliers, 80);
  EXPECT_LT((est.T_cam_world.translation() - truth.translation()).norm(), 1e-8);
  EXPECT_LT(Eigen::AngleAxisd(est.T_cam_world.linear() * truth.linear().transpose()).angle(), 1e-9);
}

TEST(SlamPoseOptimizer, TukeyRejectsGrossOutliers) {
  const Intrinsics K = testing::TestCamera();
  const Pose truth = Perturbed(Pose::Identity(), -0.1, 0.05);
  auto ms = Measurements(K, truth, 100, 0.5, 4);
  for (int i = 0; i < 25; ++i)
    ms[i * 4].uv += Eigen::Vector2d(30.0 + i, -25.0);  // 25% wrong matches
  const PoseEstimate est = OptimizePose(K, ms, Perturbed(truth, 0.03, 0.02), 15);
  EXPECT_LT((est.T_cam_world.translation() - truth.translation()).norm(), 5e-3);
  for (int i = 0; i < 25; ++i) EXPECT_FALSE(est.inlier[i * 4]) << i;
  EXPECT_GE(est.num_inliers, 70);
}

TEST(SlamPoseOptimizer, CovarianceMatchesMonteCarloSpread) {
  const Intrinsics K = testing::TestCamera();
  const Pose truth = Perturbed(Pose::Identity(), 0.1, 0.05);
  const double noise = 1.0;
  std::vector<Eigen::Vector3d> positions;
  Eigen::Matrix<double, 6, 6> predicted = Eigen::Matrix<double, 6, 6>::Zero();
  auto clean = Measurements(K, truth, 60, 0.0, 5);
  std::mt19937 rng(6);
  std::normal_distribution<double> g(0.0, noise);
  const int trials = 300;
  for (int t = 0; t < trials; ++t) {
    auto ms = clean;
    for (auto& m : ms) m.uv += Eigen::Vector2d(g(rng), g(rng));
    const PoseEstimate est = OptimizePose(K, ms, truth, 8);
    predicted = est.covariance;
    positions.push_back(est.T_cam_world.inverse().translation());
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : positions) mean += p;
  mean /= trials;
  Eigen::Matrix3d spread = Eigen::Matrix3d::Zero();
  for (const auto& p : positions) spread += (p - mean) * (p - mean).transpose();
  spread /= trials - 1;
  // The marginal covariance predicts the empirical position spread within ~25%.
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(std::sqrt(spread(k, k)) / std::sqrt(predicted(k, k)), 1.0, 0.25) << "axis " << k;
  }
}

TEST(SlamPoseOptimizer, InliersAreJudgedAtTheNominalSigma) {
  // Matches scattered by 6 px while the nominal sigma is 1 px: what a false lock
  // looks like (each patch matched to some corner near a wrong projection). The
  // adaptive Tukey scale follows the spread, but the final count must not call
  // these inliers: only those within the Tukey width of 1 px sigma are.
  const Intrinsics K = testing::TestCamera();
  const Pose truth = Perturbed(Pose::Identity(), 0.05, 0.02);
  const auto ms = Measurements(K, truth, 200, 6.0, 11);
  const PoseEstimate est = OptimizePose(K, ms, truth, 10);
  // |r| < 4.685 px for an isotropic 2-D Gaussian of 6 px: 1 - exp(-0.5 (4.685/6)^2) = 26%.
  EXPECT_GT(est.num_inliers, 0.15 * ms.size());
  EXPECT_LT(est.num_inliers, 0.40 * ms.size());
  // The same geometry with 0.5 px noise: all inliers.
  const auto clean = Measurements(K, truth, 200, 0.5, 11);
  EXPECT_EQ(OptimizePose(K, clean, truth, 10).num_inliers, 200);
}

TEST(SlamPoseOptimizer, TooFewMeasurementsIsNotConverged) {
  const Intrinsics K = testing::TestCamera();
  const auto ms = Measurements(K, Pose::Identity(), 2, 0.0, 7);
  EXPECT_FALSE(OptimizePose(K, ms, Pose::Identity(), 5).converged);
}

}  // namespace
}  // namespace mavcore::slam
