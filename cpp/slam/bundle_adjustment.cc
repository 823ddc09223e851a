#include "slam/bundle_adjustment.h"

#include <ceres/ceres.h>

#include <chrono>
#include <memory>
#include <thread>

#include "common/check.h"
#include "slam/ba_residual.h"

namespace mavcore::slam {

namespace {

constexpr size_t kDenseSchurMaxCameras = 100;

// Parameter blocks per camera: q_cam_world (Eigen order x, y, z, w) and t_cam_world.
struct CameraParams {
  double q[4];
  double t[3];
};

// Ends the solve early on request (see BaOptions::should_stop).
class StopWhenAsked : public ceres::IterationCallback {
 public:
  explicit StopWhenAsked(const BaOptions& options) : options_(options) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& iteration) override {
    if (options_.on_iteration) options_.on_iteration();
    if (iteration.iteration >= options_.min_iterations && options_.should_stop &&
        options_.should_stop()) {
      return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    }
    if (options_.iteration_delay_ms > 0) {
      std::this_thread::sleep_for(
          std::chrono::duration<double, std::milli>(options_.iteration_delay_ms));
    }
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const BaOptions& options_;
};

}  // namespace

BaSummary SolveBundleAdjustment(BaProblem* problem, const BaOptions& options) {
  MAVCORE_CHECK(problem != nullptr, "no problem");
  BaSummary summary;
  std::map<int, CameraParams> cams;
  for (const auto& [id, cam] : problem->cameras) {
    const Pose T_cw = cam.T_world_cam.inverse();
    const Eigen::Quaterniond q(T_cw.linear());
    CameraParams& c = cams[id];
    c.q[0] = q.x();
    c.q[1] = q.y();
    c.q[2] = q.z();
    c.q[3] = q.w();
    c.t[0] = T_cw.translation().x();
    c.t[1] = T_cw.translation().y();
    c.t[2] = T_cw.translation().z();
  }
  std::map<int, Eigen::Vector3d> points;
  for (const auto& [id, p] : problem->points) points[id] = p.position;

  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  // Declared before the problem so that they outlive it.
  ceres::EigenQuaternionManifold quaternion_manifold;
  ceres::HuberLoss huber(options.huber_sigmas);
  ceres::LossFunction* loss = &huber;
  ceres::Problem ceres_problem(problem_options);

  int residuals = 0;
  summary.outlier.assign(problem->observations.size(), 0);
  for (size_t i = 0; i < problem->observations.size(); ++i) {
    const BaObservation& o = problem->observations[i];
    auto cam_it = cams.find(o.camera);
    auto point_it = points.find(o.point);
    MAVCORE_CHECK(cam_it != cams.end() && point_it != points.end(),
                  "observation refers to a missing camera " << o.camera << " or point " << o.point);
    const BaCamera& cam = problem->cameras.at(o.camera);
    if ((cam.T_world_cam.inverse() * point_it->second).z() <= 1e-6) {
      summary.outlier[i] = 1;  // already behind the camera: not a usable measurement
      continue;
    }
    // Reprojection, plus depth in the same block (rgbd, depth-every-frame): one
    // Huber on the whole (u, v, z) error, as one measurement of the point.
    const bool with_depth = options.use_depth && o.depth > 0 && o.depth_sigma > 0;
    ceres_problem.AddResidualBlock(
        new PointObservationCost(o.uv, cam.K, o.sigma, o.depth, with_depth ? o.depth_sigma : 0.0),
        loss, cam_it->second.q, cam_it->second.t, point_it->second.data());
    ++residuals;
  }
  if (residuals == 0) return summary;
  for (auto& [id, c] : cams) {
    if (!ceres_problem.HasParameterBlock(c.q)) continue;
    ceres_problem.SetManifold(c.q, &quaternion_manifold);
    if (problem->cameras.at(id).fixed) {
      ceres_problem.SetParameterBlockConstant(c.q);
      ceres_problem.SetParameterBlockConstant(c.t);
    }
  }
  for (auto& [id, p] : points) {
    if (problem->points.at(id).fixed && ceres_problem.HasParameterBlock(p.data())) {
      ceres_problem.SetParameterBlockConstant(p.data());
    }
  }

  ceres::Solver::Options solver_options;
  // The reduced camera system is 6 x free cameras square (fixed cameras are not in
  // it): dense Cholesky for local and moderate global windows (19 vs 23 ms for the
  // 6-keyframe rgbd BA in bench_slam; the merge seam BA, 29 free of 388 cameras:
  // 50 vs 115 ms in the linear solver), sparse beyond.
  size_t free_cameras = 0;
  for (const auto& [id, cam] : problem->cameras) free_cameras += !cam.fixed;
  solver_options.linear_solver_type =
      free_cameras <= kDenseSchurMaxCameras ? ceres::DENSE_SCHUR : ceres::SPARSE_SCHUR;
  std::string why;
  if (!solver_options.IsValid(&why)) solver_options.linear_solver_type = ceres::DENSE_SCHUR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.num_threads = 1;
  solver_options.minimizer_progress_to_stdout = false;
  solver_options.logging_type = ceres::SILENT;
  StopWhenAsked stop(options);
  solver_options.callbacks.push_back(&stop);
  ceres::Solver::Summary ceres_summary;
  ceres::Solve(solver_options, &ceres_problem, &ceres_summary);
  summary.initial_cost = ceres_summary.initial_cost;
  summary.final_cost = ceres_summary.final_cost;
  summary.iterations = static_cast<int>(ceres_summary.iterations.size());
  summary.usable = ceres_summary.IsSolutionUsable();
  summary.stopped_early = ceres_summary.termination_type == ceres::USER_SUCCESS;
  if (!summary.usable) return summary;

  for (auto& [id, cam] : problem->cameras) {
    const CameraParams& c = cams.at(id);
    Pose T_cw = Pose::Identity();
    T_cw.linear() =
        Eigen::Quaterniond(c.q[3], c.q[0], c.q[1], c.q[2]).normalized().toRotationMatrix();
    T_cw.translation() = Eigen::Vector3d(c.t[0], c.t[1], c.t[2]);
    cam.T_world_cam = T_cw.inverse();
  }
  for (auto& [id, p] : problem->points) p.position = points.at(id);

  const double limit = 3.0 * options.huber_sigmas;
  for (size_t i = 0; i < problem->observations.size(); ++i) {
    const BaObservation& o = problem->observations[i];
    const BaCamera& cam = problem->cameras.at(o.camera);
    const Eigen::Vector3d pc = cam.T_world_cam.inverse() * problem->points.at(o.point).position;
    if (pc.z() <= 1e-6 || (cam.K.Project(pc) - o.uv).norm() / o.sigma > limit)
      summary.outlier[i] = 1;
  }
  return summary;
}

}  // namespace mavcore::slam
