#include "slam/bundle_adjustment.h"

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <random>

#include "slam/ba_residual.h"
#include "slam/test_scene.h"

namespace mavcore::slam {
namespace {

TEST(SlamBundleAdjustment, AnalyticJacobiansMatchNumeric) {
  const Intrinsics K = testing::TestCamera();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Quaterniond q(
        Eigen::AngleAxisd(0.4 * u(rng), Eigen::Vector3d(u(rng), u(rng), 1.0).normalized()));
    double qv[4] = {q.x(), q.y(), q.z(), q.w()};
    double t[3] = {0.2 * u(rng), 0.2 * u(rng), 0.1 * u(rng)};
    double p[3] = {u(rng), 0.7 * u(rng), 2.5 + u(rng)};
    const double* parameters[3] = {qv, t, p};
    for (const bool with_depth : {false, true}) {
      const Eigen::Vector2d uv(300 + 50 * u(rng), 200 + 50 * u(rng));
      const PointObservationCost cost(uv, K, 1.5, 2.4, with_depth ? 0.01 : 0.0);
      ASSERT_EQ(cost.num_residuals(), with_depth ? 3 : 2);
      const std::vector<const ceres::Manifold*>* ambient =
          nullptr;  // check the 4-vector q directly
      const ceres::GradientChecker checker(&cost, ambient, ceres::NumericDiffOptions());
      ceres::GradientChecker::ProbeResults results;
      EXPECT_TRUE(checker.Probe(parameters, 1e-7, &results)) << results.error_log;
      // The residual itself: pixels / sigma, and z error / depth sigma.
      double r[3];
      ASSERT_TRUE(cost.Evaluate(parameters, r, nullptr));
      const Eigen::Vector3d pc =
          q * Eigen::Vector3d(p[0], p[1], p[2]) + Eigen::Vector3d(t[0], t[1], t[2]);
      EXPECT_NEAR(r[0], (K.fx * pc.x() / pc.z() + K.cx - uv.x()) / 1.5, 1e-9);
      EXPECT_NEAR(r[1], (K.fy * pc.y() / pc.z() + K.cy - uv.y()) / 1.5, 1e-9);
      if (with_depth) EXPECT_NEAR(r[2], (pc.z() - 2.4) / 0.01, 1e-9);
    }
  }
}

BaProblem MakeProblem(bool with_depth, std::map<int, Pose>* true_cams,
                      std::map<int, Eigen::Vector3d>* true_points) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Intrinsics K = testing::TestCamera();
  BaProblem problem;
  const auto traj = testing::SwayTrajectory(100);
  for (int c = 0; c < 5; ++c) {
    (*true_cams)[c] = traj[c * 20];
    problem.cameras[c] = BaCamera{traj[c * 20], K, false};
  }
  for (int p = 0; p < 150; ++p) {
    const Eigen::Vector3d X(u(rng) * 1.5, u(rng), 2.5 + u(rng));
    std::vector<BaObservation> seen;
    for (int c = 0; c < 5; ++c) {
      const Eigen::Vector3d pc = (*true_cams)[c].inverse() * X;
      const Eigen::Vector2d uv = K.Project(pc);
      if (!K.InImage(uv, 0)) continue;
      seen.push_back(
          BaObservation{c, p, uv, 1.0, with_depth ? pc.z() : 0.0, with_depth ? 0.005 : 0.0});
    }
    if (seen.size() < 3) continue;  // every point constrained by several views
    (*true_points)[p] = X;
    problem.points[p] = BaPoint{X, false};
    problem.observations.insert(problem.observations.end(), seen.begin(), seen.end());
  }
  return problem;
}

void Perturb(BaProblem* problem) {
  std::mt19937 rng(12);
  std::normal_distribution<double> g(0.0, 1.0);
  for (auto& [id, cam] : problem->cameras) {
    if (cam.fixed) continue;
    Eigen::Matrix<double, 6, 1> xi;
    for (int k = 0; k < 6; ++k) xi(k) = (k < 3 ? 0.02 : 0.01) * g(rng);
    cam.T_world_cam = ExpSE3(xi) * cam.T_world_cam;
  }
  for (auto& [id, p] : problem->points)
    p.position += 0.02 * Eigen::Vector3d(g(rng), g(rng), g(rng));
}

void ExpectRecovered(const BaProblem& problem, const std::map<int, Pose>& cams,
                     const std::map<int, Eigen::Vector3d>& points, double tol) {
  for (const auto& [id, cam] : problem.cameras) {
    EXPECT_LT((cam.T_world_cam.translation() - cams.at(id).translation()).norm(), tol)
        << "camera " << id;
  }
  for (const auto& [id, p] : problem.points)
    EXPECT_LT((p.position - points.at(id)).norm(), 10 * tol) << id;
}

TEST(SlamBundleAdjustment, NoiseFreeReprojectionWithTwoFixedCamerasIsExact) {
  std::map<int, Pose> cams;
  std::map<int, Eigen::Vector3d> points;
  BaProblem problem = MakeProblem(false, &cams, &points);
  problem.cameras[0].fixed = problem.cameras[1].fixed = true;  // gauge and scale
  Perturb(&problem);
  BaOptions options;
  options.max_iterations = 50;
  const BaSummary s = SolveBundleAdjustment(&problem, options);
  ASSERT_TRUE(s.usable);
  EXPECT_LT(s.final_cost, 1e-10);
  EXPECT_GT(s.initial_cost, 1.0);
  ExpectRecovered(problem, cams, points, 1e-6);
}

TEST(SlamBundleAdjustment, DepthResidualsFixTheScaleWithOneFixedCamera) {
  std::map<int, Pose> cams;
  std::map<int, Eigen::Vector3d> points;
  BaProblem problem = MakeProblem(true, &cams, &points);
  problem.cameras[0].fixed = true;
  Perturb(&problem);
  BaOptions options;
  options.max_iterations = 50;
  options.use_depth = true;
  ASSERT_TRUE(SolveBundleAdjustment(&problem, options).usable);
  ExpectRecovered(problem, cams, points, 1e-6);
}

TEST(SlamBundleAdjustment, FlagsAGrossOutlierObservation) {
  std::map<int, Pose> cams;
  std::map<int, Eigen::Vector3d> points;
  BaProblem problem = MakeProblem(true, &cams, &points);
  problem.cameras[0].fixed = true;
  problem.observations[7].uv += Eigen::Vector2d(40, -30);
  BaOptions options;
  options.use_depth = true;
  const BaSummary s = SolveBundleAdjustment(&problem, options);
  ASSERT_TRUE(s.usable);
  EXPECT_TRUE(s.outlier[7]);
  int flagged = 0;
  for (char o : s.outlier) flagged += o;
  EXPECT_EQ(flagged, 1);
}

TEST(SlamBundleAdjustment, MissingPointIsAnError) {
  BaProblem problem;
  problem.cameras[0] = BaCamera{};
  problem.observations.push_back(BaObservation{0, 42, Eigen::Vector2d(1, 1)});
  EXPECT_THROW(SolveBundleAdjustment(&problem, BaOptions{}), std::invalid_argument);
}

}  // namespace
}  // namespace mavcore::slam
