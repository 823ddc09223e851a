// Bindings of cpp/slam: the SLAM system, its options and results, Algorithm 1.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings/bindings.h"
#include "bindings/numpy_cv.h"
#include "slam/scale.h"
#include "slam/system.h"

namespace py = pybind11;

namespace mavcore::bindings {

namespace {

using slam::Pose;

Eigen::Matrix4d ToMatrix(const Pose& T) { return T.matrix(); }

Pose FromMatrix(const Eigen::Matrix4d& m) {
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  if ((R * R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
      std::abs(R.determinant() - 1) > 1e-6 ||
      (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-12) {
    throw py::value_error(
        "pose must be a rigid 4x4 transform (orthonormal rotation, last row 0 0 0 1)");
  }
  Pose T = Pose::Identity();
  T.linear() = R;
  T.translation() = m.topRightCorner<3, 1>();
  slam::Normalize(T);
  return T;
}

py::dict TimingsDict(const slam::StageTimings& t) {
  py::dict d;
  d["frame_ms"] = t.frame_ms;
  d["prediction_ms"] = t.prediction_ms;
  d["coarse_ms"] = t.coarse_ms;
  d["fine_ms"] = t.fine_ms;
  d["scale_ms"] = t.scale_ms;
  d["keyframe_ms"] = t.keyframe_ms;
  d["relocalization_ms"] = t.relocalization_ms;
  d["total_ms"] = t.total_ms;
  d["cpu_ms"] = t.cpu_ms;
  return d;
}

}  // namespace

void BindSlam(py::module_& m) {
  using namespace slam;

  // An exception that escaped the mapper (thread): see SlamSystem::Track.
  py::register_exception<MapperError>(m, "MapperError", PyExc_RuntimeError);

  py::enum_<DepthMode>(m, "DepthMode")
      .value("MONO", DepthMode::kMono)
      .value("DEPTH_FIRST_FRAME", DepthMode::kDepthFirstFrame)
      .value("DEPTH_EVERY_FRAME", DepthMode::kDepthEveryFrame)
      .value("RGBD", DepthMode::kRgbd);
  m.def("parse_depth_mode", &ParseDepthMode, py::arg("name"));
  m.def("depth_mode_name", [](DepthMode mode) { return std::string(DepthModeName(mode)); });

  py::enum_<TrackingState>(m, "TrackingState")
      .value("NOT_INITIALIZED", TrackingState::kNotInitialized)
      .value("INITIALIZING", TrackingState::kInitializing)
      .value("OK", TrackingState::kOk)
      .value("LOST", TrackingState::kLost);

  py::class_<Intrinsics>(m, "Intrinsics")
      .def(py::init([](double fx, double fy, double cx, double cy, int width, int height) {
             return Intrinsics{fx, fy, cx, cy, width, height};
           }),
           py::arg("fx"), py::arg("fy"), py::arg("cx"), py::arg("cy"), py::arg("width"),
           py::arg("height"))
      .def_readonly("fx", &Intrinsics::fx)
      .def_readonly("fy", &Intrinsics::fy)
      .def_readonly("cx", &Intrinsics::cx)
      .def_readonly("cy", &Intrinsics::cy)
      .def_readonly("width", &Intrinsics::width)
      .def_readonly("height", &Intrinsics::height);

  py::class_<TrackerOptions>(m, "TrackerOptions")
      .def(py::init<>())
      .def_readwrite("corners", &TrackerOptions::corners,
                     "corner detector options (AGAST by default)")
      .def_readwrite("detect_min_level", &TrackerOptions::detect_min_level,
                     "corners detected per frame only on levels >= this; finer levels are "
                     "searched pixel by pixel (keyframes get all levels)")
      .def_readwrite("coarse_points", &TrackerOptions::coarse_points,
                     "points searched in the coarse stage")
      .def_readwrite("coarse_min_level", &TrackerOptions::coarse_min_level,
                     "lowest pyramid level of the coarse stage")
      .def_readwrite("fine_points", &TrackerOptions::fine_points,
                     "points searched in the fine stage")
      .def_readwrite("coarse_radius", &TrackerOptions::coarse_radius,
                     "base search radius of the coarse stage (level px)")
      .def_readwrite("fine_radius", &TrackerOptions::fine_radius,
                     "base search radius of the fine stage (level px)")
      .def_readwrite("max_zmssd_per_pixel", &TrackerOptions::max_zmssd_per_pixel,
                     "patch acceptance: zero-mean SSD per pixel")
      .def_readwrite("pose_iterations", &TrackerOptions::pose_iterations,
                     "Gauss-Newton iterations per stage")
      .def_readwrite("pixel_sigma", &TrackerOptions::pixel_sigma,
                     "corner position noise at level 0 (px)")
      .def_readwrite("min_inliers", &TrackerOptions::min_inliers, "fewer inliers means LOST")
      .def_readwrite("min_inlier_ratio", &TrackerOptions::min_inlier_ratio,
                     "lower inlier/match ratio means LOST")
      .def_readwrite("max_scale_deviation", &TrackerOptions::max_scale_deviation,
                     "depth-first-frame: LOST when |Algorithm 1 scale - 1| exceeds this")
      .def_readwrite("max_metric_scale_deviation", &TrackerOptions::max_metric_scale_deviation,
                     "rgbd, depth-every-frame: LOST when |Algorithm 1 scale - 1| exceeds this")
      .def_readwrite("max_acceleration", &TrackerOptions::max_acceleration,
                     "motion check: largest acceleration (m/s^2)")
      .def_readwrite("max_angular_acceleration", &TrackerOptions::max_angular_acceleration,
                     "motion check: largest angular acceleration (rad/s^2)")
      .def_readwrite("max_speed", &TrackerOptions::max_speed,
                     "motion check: largest speed while the velocity is unknown (m/s)")
      .def_readwrite("max_angular_speed", &TrackerOptions::max_angular_speed,
                     "motion check: largest angular speed while the velocity is unknown (rad/s)")
      .def_readwrite("motion_noise_sigmas", &TrackerOptions::motion_noise_sigmas,
                     "motion check: also allow this many times the RMS deviation of the "
                     "recently published poses from the motion model (estimation noise)")
      .def_readwrite("depth_sigma_a", &TrackerOptions::depth_sigma_a,
                     "depth noise sigma_z = a + b z^2: a (m)")
      .def_readwrite("depth_sigma_b", &TrackerOptions::depth_sigma_b,
                     "depth noise sigma_z = a + b z^2: b (1/m)");
  py::class_<MapperOptions>(m, "MapperOptions")
      .def(py::init<>())
      .def_readwrite("keyframe_distance_ratio", &MapperOptions::keyframe_distance_ratio,
                     "new keyframe after this fraction of the scene depth")
      .def_readwrite("keyframe_angle_deg", &MapperOptions::keyframe_angle_deg,
                     "new keyframe after this rotation (deg)")
      .def_readwrite(
          "keyframe_min_match_ratio", &MapperOptions::keyframe_min_match_ratio,
          "new keyframe below this fraction of the inliers of the tracker's last keyframe")
      .def_readwrite("keyframe_min_frames", &MapperOptions::keyframe_min_frames,
                     "frames between keyframes at least")
      .def_readwrite("map_min_level", &MapperOptions::map_min_level,
                     "finest pyramid level that becomes map points (1 = only the 3 coarsest "
                     "of 4 levels, thesis 3.1.2)")
      .def_readwrite("max_new_points", &MapperOptions::max_new_points,
                     "new points per keyframe at most")
      .def_readwrite("min_point_separation", &MapperOptions::min_point_separation,
                     "min distance of new points to mapped ones (px)")
      .def_readwrite("min_depth", &MapperOptions::min_depth, "valid depth range: minimum (m)")
      .def_readwrite("max_depth", &MapperOptions::max_depth, "valid depth range: maximum (m)")
      .def_readwrite("local_ba_keyframes", &MapperOptions::local_ba_keyframes,
                     "keyframes in the local bundle adjustment")
      .def_readwrite("local_ba_iterations", &MapperOptions::local_ba_iterations,
                     "Ceres iterations of the local BA")
      .def_readwrite("global_ba_interval", &MapperOptions::global_ba_interval,
                     "global BA every this many keyframes (0 = never)")
      .def_readwrite("global_ba_iterations", &MapperOptions::global_ba_iterations,
                     "Ceres iterations of the global BA")
      .def_readwrite("huber_pixels", &MapperOptions::huber_pixels, "Huber threshold (sigmas)")
      .def_readwrite("redundant_keyframe_ratio", &MapperOptions::redundant_keyframe_ratio,
                     "keyframe culling: fraction of redundant points")
      .def_readwrite("synchronous", &MapperOptions::synchronous,
                     "map in the tracking thread: deterministic, slower")
      .def_readwrite("debug_ba_iteration_delay_ms", &MapperOptions::debug_ba_iteration_delay_ms,
                     "test hook: extra time per bundle-adjustment iteration (ms), emulating "
                     "a loaded machine")
      .def_readwrite("debug_fail_at_keyframe", &MapperOptions::debug_fail_at_keyframe,
                     "test hook: the mapper fails on its n-th queued keyframe (-1 = never)");
  py::class_<SmallImageOptions>(m, "SmallImageOptions")
      .def(py::init<>())
      .def_readwrite("width", &SmallImageOptions::width,
                     "small image width (px; thesis 80x60, the height follows the aspect)")
      .def_readwrite("blur_sigma", &SmallImageOptions::blur_sigma,
                     "Gaussian blur of the small image (its pixels)")
      .def_readwrite("esm_iterations", &SmallImageOptions::esm_iterations,
                     "ESM rotation refinement steps at most");
  py::class_<RelocalizerOptions>(m, "RelocalizerOptions")
      .def(py::init<>())
      .def_readwrite("enabled", &RelocalizerOptions::enabled,
                     "relocalize when LOST (false: search around the last pose only)")
      .def_readwrite("small_image", &RelocalizerOptions::small_image, "small blurry images")
      .def_readwrite("small_image_candidates", &RelocalizerOptions::small_image_candidates,
                     "keyframes with the closest small images tried by the tracker")
      .def_readwrite("small_image_shortlist", &RelocalizerOptions::small_image_shortlist,
                     "closest small images (by SSD) aligned by ESM and ranked by the residual")
      .def_readwrite("use_descriptors", &RelocalizerOptions::use_descriptors,
                     "second stage: ORB descriptors + PnP RANSAC")
      .def_readwrite("descriptor_keyframes", &RelocalizerOptions::descriptor_keyframes,
                     "map points of this many best keyframes are matched")
      .def_readwrite("max_query_features", &RelocalizerOptions::max_query_features,
                     "query corners described at most")
      .def_readwrite("max_descriptor_distance", &RelocalizerOptions::max_descriptor_distance,
                     "largest Hamming distance of a descriptor match (of 256 bits)")
      .def_readwrite("descriptor_ratio", &RelocalizerOptions::descriptor_ratio,
                     "ratio test: best / second-best distance at most")
      .def_readwrite("pnp_reprojection_px", &RelocalizerOptions::pnp_reprojection_px,
                     "PnP RANSAC inlier threshold (px)")
      .def_readwrite("pnp_min_inliers", &RelocalizerOptions::pnp_min_inliers,
                     "PnP inliers needed for a candidate")
      .def_readwrite("pnp_iterations", &RelocalizerOptions::pnp_iterations,
                     "PnP RANSAC iterations");
  py::class_<SlamOptions>(m, "SlamOptions")
      .def(py::init<>())
      .def_readwrite("mode", &SlamOptions::mode,
                     "use of depth: mono, depth-first-frame, depth-every-frame, rgbd")
      .def_readwrite("tracker", &SlamOptions::tracker, "tracker options")
      .def_readwrite("mapper", &SlamOptions::mapper, "mapper options")
      .def_readwrite("relocalizer", &SlamOptions::relocalizer, "relocalizer options");

  py::class_<MergeOptions>(m, "MergeOptions")
      .def(py::init<>())
      .def_readwrite("max_query_keyframes", &MergeOptions::max_query_keyframes,
                     "keyframes of the other map relocalized at most (closest small images first)")
      .def_readwrite("enough_keyframes", &MergeOptions::enough_keyframes,
                     "verified keyframes that end the overlap search")
      .def_readwrite("min_keyframes", &MergeOptions::min_keyframes,
                     "consistent verified keyframes a merge needs")
      .def_readwrite("min_correspondences", &MergeOptions::min_correspondences,
                     "3D point correspondences a keyframe needs to count as verified")
      .def_readwrite("inlier_distance", &MergeOptions::inlier_distance,
                     "3D distance (m) of a correspondence consistent with the transform")
      .def_readwrite("min_reprojected_fraction", &MergeOptions::min_reprojected_fraction,
                     "a keyframe's transformed pose must reproject this fraction of its "
                     "correspondences within the PnP threshold")
      .def_readwrite("estimate_scale", &MergeOptions::estimate_scale,
                     "Sim(3) instead of SE(3) (a map that is not metric)")
      .def_readwrite("fuse_radius", &MergeOptions::fuse_radius,
                     "duplicate points: 3D distance (m) after alignment")
      .def_readwrite("max_patch_zmssd_per_pixel", &MergeOptions::max_patch_zmssd_per_pixel,
                     "duplicate points: patch zero-mean SSD per pixel")
      .def_readwrite("max_seam_keyframes", &MergeOptions::max_seam_keyframes,
                     "keyframes free in the seam bundle adjustment at most")
      .def_readwrite("seam_ba_iterations", &MergeOptions::seam_ba_iterations,
                     "seam bundle adjustment iterations (0 = none)")
      .def_readwrite("max_seam_fixed_keyframes", &MergeOptions::max_seam_fixed_keyframes,
                     "fixed keyframes in the seam bundle adjustment at most, those observing "
                     "the most of its points (0 = all)");

  py::class_<TrackingResult>(m, "TrackingResult")
      .def_readonly("state", &TrackingResult::state)
      .def_readonly("timestamp", &TrackingResult::timestamp)
      .def_property_readonly("T_world_cam",
                             [](const TrackingResult& r) { return ToMatrix(r.T_world_cam); })
      .def_readonly("covariance", &TrackingResult::covariance)
      .def_readonly("quality", &TrackingResult::quality)
      .def_readonly("searched", &TrackingResult::searched)
      .def_readonly("matched", &TrackingResult::matched)
      .def_readonly("inliers", &TrackingResult::inliers)
      .def_property_readonly(
          "reason", [](const TrackingResult& r) { return std::string(LostReasonName(r.reason)); },
          "why the frame has no pose ('none' when tracked): no_depth, not_registered, "
          "few_visible_points, no_features, few_matches, not_converged, few_inliers, "
          "low_inlier_ratio, "
          "scale_gate, "
          "recovery_check, motion_check")
      .def_property_readonly(
          "recovered_by",
          [](const TrackingResult& r) { return std::string(RecoverySourceName(r.recovered_by)); },
          "where a recovered pose came from: none, last_pose, small_image, descriptors")
      .def_readonly("recovered_keyframe", &TrackingResult::recovered_keyframe,
                    "the keyframe a recovered pose was matched with (-1: none)")
      .def_readonly("keyframe_added", &TrackingResult::keyframe_added)
      .def_readonly("scale", &TrackingResult::scale)
      .def_readonly("scale_inliers", &TrackingResult::scale_inliers)
      .def_readonly("reference_keyframe", &TrackingResult::reference_keyframe,
                    "the keyframe a tracked pose was tracked against (-1: not tracked)")
      .def_property_readonly(
          "T_keyframe_cam", [](const TrackingResult& r) { return ToMatrix(r.T_keyframe_cam); },
          "the pose relative to reference_keyframe, as the map had that keyframe then")
      .def_property_readonly("timings",
                             [](const TrackingResult& r) { return TimingsDict(r.timings); });

  py::class_<SlamSystem>(m, "SlamSystem")
      .def(py::init<const Intrinsics&, const SlamOptions&>(), py::arg("camera"), py::arg("options"))
      .def(
          "track",
          [](SlamSystem& self, const py::array& image, const py::object& depth, double timestamp,
             int tracker) {
            const FrameViews frame = ViewFrame(image, depth);
            py::gil_scoped_release release;
            return self.Track(ToGray(frame.image), frame.depth, timestamp, tracker);
          },
          py::arg("image"), py::arg("depth"), py::arg("timestamp"), py::arg("tracker") = 0,
          "Tracks one frame: uint8 RGB (H, W, 3) or grey (H, W), float32 depth in metres or None.")
      .def("add_tracker", &SlamSystem::AddTracker, py::arg("camera"))
      .def(
          "set_tracker_pose",
          [](SlamSystem& self, int tracker, const Eigen::Matrix4d& T) {
            self.SetTrackerPose(tracker, FromMatrix(T));
          },
          py::arg("tracker"), py::arg("T_world_cam"))
      .def_property_readonly("num_trackers", &SlamSystem::NumTrackers)
      .def("wait_for_mapper", &SlamSystem::WaitForMapper, py::call_guard<py::gil_scoped_release>())
      .def("keyframes",
           [](const SlamSystem& self) {
             py::list out;
             auto lock = self.map()->ReadLock();
             for (const auto& [id, kf] : self.map()->keyframes) {
               py::dict d;
               d["id"] = id;
               d["tracker"] = kf.tracker;
               d["timestamp"] = kf.frame->timestamp;
               d["T_world_cam"] = ToMatrix(kf.T_world_cam);
               d["mean_depth"] = kf.mean_depth;
               out.append(d);
             }
             return out;
           })
      .def("points",
           [](const SlamSystem& self) {
             auto lock = self.map()->ReadLock();
             const auto& points = self.map()->points;
             py::array_t<double> xyz({static_cast<py::ssize_t>(points.size()), py::ssize_t{3}});
             py::array_t<int64_t> ids(static_cast<py::ssize_t>(points.size()));
             py::array_t<int64_t> observations(static_cast<py::ssize_t>(points.size()));
             auto v = xyz.mutable_unchecked<2>();
             auto vi = ids.mutable_unchecked<1>();
             auto vo = observations.mutable_unchecked<1>();
             py::ssize_t i = 0;
             for (const auto& [id, p] : points) {
               for (int k = 0; k < 3; ++k) v(i, k) = p.position(k);
               vi(i) = id;
               vo(i) = static_cast<int64_t>(p.observations.size());
               ++i;
             }
             return py::make_tuple(xyz, ids, observations);
           })
      .def("mapper_stats",
           [](const SlamSystem& self) {
             const MapperStats s = self.mapper_stats();
             py::dict d;
             d["keyframes_processed"] = s.keyframes_processed;
             d["local_ba_runs"] = s.local_ba_runs;
             d["global_ba_runs"] = s.global_ba_runs;
             d["ba_stopped_early"] = s.ba_stopped_early;
             d["points_created_from_depth"] = s.points_created_from_depth;
             d["points_triangulated"] = s.points_triangulated;
             d["points_culled"] = s.points_culled;
             d["keyframes_culled"] = s.keyframes_culled;
             d["scale_corrections"] = s.scale_corrections;
             d["last_scale"] = s.last_scale;
             d["last_local_ba_ms"] = s.last_local_ba_ms;
             d["last_global_ba_ms"] = s.last_global_ba_ms;
             return d;
           })
      .def(
          "merge_from",
          [](SlamSystem& self, const SlamSystem& other, const MergeOptions& options) {
            MergeReport r;
            {
              py::gil_scoped_release release;
              r = self.MergeFrom(other, options);
            }
            py::dict d;
            d["keyframes_tried"] = r.keyframes_tried;
            d["keyframes_verified"] = r.keyframes_verified;
            d["keyframes_rejected"] = r.keyframes_rejected;
            d["keyframes_matched"] = r.keyframes_matched;
            d["T_a_b"] = r.T_a_b;
            d["scale"] = r.scale;
            d["correspondences"] = r.correspondences;
            d["inliers"] = r.inliers;
            d["inlier_rms_m"] = r.inlier_rms_m;
            d["keyframes_added"] = r.keyframes_added;
            d["points_added"] = r.points_added;
            d["points_fused"] = r.points_fused;
            d["fused_distances"] = r.fused_distances;
            d["seam_keyframes"] = r.seam_keyframes;
            d["overlap_ms"] = r.overlap_ms;
            d["fuse_ms"] = r.fuse_ms;
            d["seam_ba_ms"] = r.seam_ba_ms;
            d["total_ms"] = r.total_ms;
            return d;
          },
          py::arg("other"), py::arg("options"),
          "Merges the other system's map into this one (this frame and ids kept), then a "
          "bundle adjustment over the seam; returns the report as a dict. Raises RuntimeError "
          "without a verified overlap (this map is then unchanged).")
      .def("save", &SlamSystem::Save, py::arg("path"), py::arg("metadata") = "",
           py::call_guard<py::gil_scoped_release>())
      .def_static("load", &SlamSystem::Load, py::arg("path"), py::arg("options"),
                  py::call_guard<py::gil_scoped_release>())
      .def_static("read_metadata", &SlamSystem::ReadMetadata, py::arg("path"));

  m.def(
      "estimate_scale",
      [](const std::vector<double>& visual, const std::vector<double>& depth) {
        const ScaleEstimate s = EstimateScale(visual, depth);
        std::vector<bool> kept(s.kept.begin(), s.kept.end());
        return py::make_tuple(s.scale, s.sigma, kept);
      },
      py::arg("visual_distances"), py::arg("depth_distances"),
      "Algorithm 1: (scale, sigma, kept mask) of the ratios visual / depth distance.");
  m.def("disparity_to_depth", &DisparityToDepth, py::arg("disparity"), py::arg("reference_depth"),
        py::arg("focal"), py::arg("baseline"), "(3.3) depth from disparity.");
}

}  // namespace mavcore::bindings
