// Epipolar search of the mapper (thesis 3.1.2, PTAM's point creation): a corner of
// a source keyframe without a depth reading is looked for along its epipolar
// segment in a target keyframe (same pyramid level, unwarped 8x8 patch, zero-mean
// SSD against the target's corners near the segment), refined to sub-pixel accuracy
// and triangulated from the two rays.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "slam/frame.h"
#include "slam/geometry.h"

namespace mavcore::slam {

// Parallax below which a point's depth is not observable: the triangulation gate,
// also the bundle adjustment's rule for holding a point's depth fixed.
constexpr double kMinParallaxRad = 1.0 * M_PI / 180.0;

// A keyframe as the search sees it. `frame` must have the corners of every level
// searched (Frame::DetectCorners) and outlive the call.
struct EpipolarView {
  const Frame* frame = nullptr;
  Intrinsics camera;  // level 0
  Pose T_world_cam = Pose::Identity();
};

struct EpipolarOptions {
  // The searched depths along the source ray: [min_depth_factor, max_depth_factor]
  // times the source keyframe's mean depth, the near end at least min_depth_m.
  double min_depth_factor = 0.25;
  double max_depth_factor = 4.0;
  double min_depth_m = 1e-3;
  // Target corners up to this far (level pixels) from the segment and past its ends.
  double band_pixels = 2.0;
  // Patch acceptance, per pixel of the 8x8 patch (the tracker's threshold).
  double max_zmssd_per_pixel = 400.0;
  double min_parallax_rad = kMinParallaxRad;
  // The triangulated point must reproject within this many level sigmas (2^level
  // level-0 pixels) of both measurements.
  double max_reprojection_sigmas = 2.0;
};

struct EpipolarMatchResult {
  bool found = false;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();   // world frame
  Eigen::Vector2d target_uv = Eigen::Vector2d::Zero();  // level-0 pixels of the target
};

// Looks for the source corner `corner_uv` (pixels of pyramid level `level`) in
// `target` and triangulates it. Not found when the source patch is flat or leaves
// the image, the segment is degenerate or behind the target camera, no corner
// matches, the refinement diverges, the parallax is below the gate, or the
// triangulated point fails the cheirality and reprojection checks.
EpipolarMatchResult EpipolarMatch(const EpipolarView& source, const EpipolarView& target, int level,
                                  const Eigen::Vector2d& corner_uv, double source_mean_depth,
                                  const EpipolarOptions& options);

}  // namespace mavcore::slam
