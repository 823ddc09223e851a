// Parameters of the SLAM system. Defaults follow PTAM (thesis 3.1) where the
// thesis is silent; the Python SlamConfig mirrors this struct field by field.
#pragma once

#include <memory>
#include <string>

#include "features/corners.h"
#include "slam/step_gate.h"

namespace mavcore::slam {

// How the depth image is used (thesis 3.2 and beyond).
enum class DepthMode {
  kMono,             // no depth at all: two-view initialization, scale-free (Table 3.1 "RGB")
  kDepthFirstFrame,  // depth initializes the map from the first frame only; afterwards a
                     // monocular map (triangulation, reprojection-only BA): Table 3.2 "1 fr."
  kDepthEveryFrame,  // scale from depth at every frame/keyframe: Algorithm 1 check per frame,
                     // local-map rescaling per keyframe, new points and BA depth residuals
                     // from each keyframe's depth; tracking by reprojection only
  kRgbd,             // beyond the thesis: depth also a measurement in tracking
};

const char* DepthModeName(DepthMode mode);
DepthMode ParseDepthMode(const std::string& name);

struct TrackerOptions {
  features::CornerOptions corners = [] {
    features::CornerOptions o;
    // Segment-test threshold 20 (the detector's default; was 12): on the generated
    // floor 12 gave ~33k raw corners on level 0 and 5.6 ms of tracking CPU per frame,
    // 20 gives 4.2 ms at the same ATE (1-2 mm) and EuRoC still tracks 95/95.
    o.threshold = 20;
    o.cell_size = 16;
    o.max_per_cell = 3;
    o.border = 6;
    return o;
  }();
  // Corners are detected on every frame only on the levels >= detect_min_level; on
  // finer levels the patch search scans every pixel within the radius (PTAM needs
  // corners mainly for new keyframes: a frame that becomes one gets the rest then).
  // 0 (default) = every level of every frame. 2 saves the detection on the two finest
  // levels, but loses frames on a fast pan (map_motion_test).
  int detect_min_level = 0;
  // Points searched in the coarse stage (levels >= coarse_min_level) and the fine one.
  int coarse_points = 60;
  int coarse_min_level = 2;
  int fine_points = 400;
  // Search radius (level pixels): the base value is widened by the predicted pose
  // uncertainty (constant-velocity residual) projected into the image.
  double coarse_radius = 8.0;
  double fine_radius = 3.0;
  // Zero-mean SSD acceptance threshold per patch pixel (8x8 patch).
  double max_zmssd_per_pixel = 400.0;
  // Robust pose refinement: Tukey biweight on reprojection errors (pixels).
  int pose_iterations = 10;
  double pixel_sigma = 1.0;
  // LOST when fewer inliers than this or inlier ratio below min_inlier_ratio.
  int min_inliers = 25;
  double min_inlier_ratio = 0.3;
  // LOST when Algorithm 1's visual/depth scale ratio of the frame deviates from 1 by
  // more than this. depth-first-frame: after the first frame the map is monocular
  // and its scale drifts, so the gate is loose.
  double max_scale_deviation = 0.25;
  // The same gate in rgbd and depth-every-frame, whose maps are metric at every
  // keyframe: the ratio stays within 1% on generated and EuRoC data, while a false
  // lock on the generated floor reached 1.16 and fed a keyframe into the map.
  double max_metric_scale_deviation = 0.10;
  // Motion check: a published pose must lie within what bounded accelerations allow
  // from the constant-velocity prediction of the last published pose (a hand-held
  // camera or a MAV: a few g). Speeds bound the prediction while the velocity is
  // not yet measured (after initialization or LOST).
  double max_acceleration = 50.0;           // m/s^2
  double max_angular_acceleration = 200.0;  // rad/s^2
  double max_speed = 5.0;                   // m/s
  double max_angular_speed = 10.0;          // rad/s
  // The pose estimates scatter about the true motion: the check also allows this many
  // times the RMS deviation of the recently published poses from the prediction.
  double motion_noise_sigmas = 3.0;
  // Depth residual weight in rgbd mode: sigma_z(z) = depth_sigma_a + depth_sigma_b z^2 (m).
  double depth_sigma_a = 0.0015;
  double depth_sigma_b = 0.0025;
};

struct MapperOptions {
  // Keyframe selection: a new keyframe when the camera moved more than this fraction
  // of the mean scene depth from the closest keyframe, or turned more than
  // keyframe_angle_deg, or the map covers the view poorly: fewer inliers than
  // keyframe_min_match_ratio x those of the tracker's last keyframe (ORB-SLAM's
  // relative test; see Tracker::DecideKeyFrame).
  double keyframe_distance_ratio = 0.08;
  double keyframe_angle_deg = 8.0;
  double keyframe_min_match_ratio = 0.5;
  int keyframe_min_frames = 5;
  // Only corners of levels >= map_min_level become map points (thesis 3.1.2
  // "Features": 1 keeps the 3 coarsest of 4 levels).
  int map_min_level = 0;
  // Points per new keyframe and minimum distance (px) to an existing projection.
  int max_new_points = 300;
  double min_point_separation = 6.0;
  // Depth validity (m).
  double min_depth = 0.2;
  double max_depth = 8.0;
  // Local bundle adjustment over this many newest keyframes; global BA every
  // global_ba_interval keyframes (0 = never).
  int local_ba_keyframes = 6;
  int local_ba_iterations = 8;
  int global_ba_interval = 10;
  int global_ba_iterations = 10;
  double huber_pixels = 2.0;
  // Culling: points outlier in more than half of their observations are removed;
  // keyframes whose points are 90% seen by >= 3 other keyframes are removed.
  double redundant_keyframe_ratio = 0.9;
  // Process keyframes in the calling thread (deterministic; tests, persistence).
  bool synchronous = false;
  // Test hook: every bundle-adjustment iteration takes this much longer (the mapper
  // sleeps), so the trackers run on while BA holds the mapper and then moves the map
  // under them: what a heavily loaded machine does. 0 in normal use.
  double debug_ba_iteration_delay_ms = 0.0;
  // Test hook: the mapper fails (throws, as a failed check would) when it starts
  // processing its n-th queued keyframe (0-based; -1 = never): what any bug in the
  // mapper thread looks like to the caller (see SlamSystem on how it surfaces).
  int debug_fail_at_keyframe = -1;
  // Test hook (C++ only): when set, every bundle-adjustment iteration waits at this
  // gate until the test lets it run (deterministic interleaving of tracker and mapper).
  std::shared_ptr<StepGate> debug_ba_gate;
};

// The relocalizer's small blurry images (thesis 3.1.3).
struct SmallImageOptions {
  int width = 80;           // the thesis' 80x60; the height follows the image aspect
  double blur_sigma = 2.5;  // Gaussian blur in small-image pixels (PTAM's value)
  int esm_iterations = 20;  // rotation refinement steps at most
};
// The relocalizer (thesis 3.1.3): small images, then descriptors + PnP.
struct RelocalizerOptions {
  bool enabled = true;  // false: a LOST tracker only searches around its last pose
  SmallImageOptions small_image;
  // Keyframes with the closest small images whose rotation-refined poses the tracker
  // tries, best first.
  int small_image_candidates = 2;
  // How many of the closest small images (by SSD) are aligned by ESM and ranked again
  // by their residual error.
  int small_image_shortlist = 5;
  // Stage 2: descriptors.
  bool use_descriptors = true;
  int descriptor_keyframes = 5;      // map points of the best keyframes are matched
  int max_query_features = 1000;     // query corners described (spread over levels)
  int max_descriptor_distance = 64;  // Hamming distance of an accepted match (of 256)
  double descriptor_ratio = 0.8;     // Lowe's ratio test
  double pnp_reprojection_px = 4.0;  // RANSAC inlier threshold (level-0 pixels)
  int pnp_min_inliers = 15;
  int pnp_iterations = 200;
};
struct SlamOptions {
  DepthMode mode = DepthMode::kRgbd;
  TrackerOptions tracker;
  MapperOptions mapper;
  RelocalizerOptions relocalizer;
};

}  // namespace mavcore::slam
