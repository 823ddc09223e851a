// Map merging (issue 12 part 4; beyond the thesis, after ORB-SLAM3's Atlas): two maps
// built apart become one when keyframes of one relocalize in the other.
//
// 1. Overlap: B's keyframes, closest small image to any of A's first (the
//    Relocalizer's ranking), are located in A from their own map points: ORB
//    descriptors (the keyframe signatures) matched with those of A's best-ranked
//    keyframes' points, then PnP RANSAC (the relocalizer's stage 2). A keyframe counts
//    only with enough PnP inliers, an Umeyama fit of those 3D pairs that keeps them,
//    and its pose moved by that fit reprojecting a majority of the kept A points onto
//    the keyframe's measurements (within the PnP threshold): the image evidence
//    itself. Comparing the moved pose with the PnP pose instead fails on a narrow
//    overlap, where PnP trades rotation for translation (measured: 28 cm and 5.4 deg
//    apart for a keyframe whose 69 pairs all fit within 3 cm).
// 2. Alignment: one SE(3) (metric maps) or Sim(3) (`estimate_scale`) T_a_b by Umeyama
//    over the 3D point correspondences, the hypotheses of the verified keyframes
//    scored against all correspondences (RANSAC over keyframes): keyframes that
//    disagree with the consensus are rejected, never averaged in.
// 3. B joins A's frame with fresh ids; B points that coincide with an A point (within
//    `fuse_radius` after alignment, patches agreeing) are fused into it.
// 4. One bundle adjustment over the seam (SlamSystem::MergeFrom): the keyframes that
//    observe the most fused points are free, the keyframes that observe the most of
//    their points fixed (the others are left out).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "slam/map.h"
#include "slam/options.h"

namespace mavcore::slam {

struct MergeOptions {
  // B keyframes relocalized in A at most (closest small images first), and how many
  // verified ones end the search early.
  int max_query_keyframes = 40;
  int enough_keyframes = 12;
  // A merge needs this many verified keyframes that agree on one transform.
  int min_keyframes = 2;
  // Per keyframe: PnP inliers (descriptor matches of its points with A's points,
  // reprojection within the relocalizer's pnp_reprojection_px) needed.
  int min_correspondences = 20;
  // 3D distance (A frame, m) of a correspondence consistent with a transform.
  double inlier_distance = 0.03;
  // A keyframe's pose moved by its own transform must reproject this fraction of its
  // kept correspondences' A points within the relocalizer's pnp_reprojection_px.
  double min_reprojected_fraction = 0.5;
  // Sim(3) instead of SE(3): when either map is not metric (mono, depth-first-frame).
  bool estimate_scale = false;
  // Duplicate points: an A point within this distance (A frame, m) of an aligned B
  // point whose patch agrees (zero-mean SSD per pixel, as the tracker's search).
  double fuse_radius = 0.02;
  double max_patch_zmssd_per_pixel = 400.0;
  // Seam bundle adjustment: at most this many keyframes free (those observing the most
  // fused points), iterations (0 = no seam BA).
  int max_seam_keyframes = 30;
  int seam_ba_iterations = 10;
  // Fixed keyframes of the seam BA at most: those that observe the most of the free
  // keyframes' points (0 = every keyframe observing them).
  int max_seam_fixed_keyframes = 60;
};

struct MergeReport {
  int keyframes_tried = 0;     // B keyframes located in A
  int keyframes_verified = 0;  // of them, confirmed by PnP and 3D correspondences
  int keyframes_rejected = 0;  // verified but inconsistent with the consensus transform
  int keyframes_matched = 0;   // used for the transform
  Eigen::Matrix4d T_a_b = Eigen::Matrix4d::Identity();  // x_a = T_a_b x_b (Sim(3): s R | t)
  double scale = 1.0;
  int correspondences = 0;  // 3D point pairs of the matched keyframes
  int inliers = 0;          // of them within inlier_distance of the final transform
  double inlier_rms_m = 0.0;
  int keyframes_added = 0;
  int points_added = 0;  // B points that became new A points
  int points_fused = 0;  // B points fused into an A point
  // Per fused point: distance (m) between the aligned B point and the A point.
  std::vector<double> fused_distances;
  std::vector<int> seam_keyframes;  // free in the seam BA (merged map ids)
  double overlap_ms = 0.0;          // step 1 (relocalization and verification)
  double fuse_ms = 0.0;             // step 3
  double seam_ba_ms = 0.0;
  double total_ms = 0.0;
};

// Steps 1-3: merges `b` into `a` (A's frame and ids kept). Both maps are locked
// inside (b shared, a exclusive for the write). Throws std::runtime_error when no
// verified overlap is found; `a` is then unchanged.
MergeReport MergeMapsInto(Map* a, const Map& b, const SlamOptions& slam,
                          const MergeOptions& options);

}  // namespace mavcore::slam
