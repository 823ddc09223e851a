// Tracking the two boundaries of a horizontal cylinder seen by a downward camera
// (thesis 2.8): the cylinder, whose axis is parallel to the image columns, appears as a
// vertical band; its left and right edges are followed with ViSP moving edges
// (vpMeLine) and reported at the principal row in calibrated coordinates, the v_i,m
// that (2.54) maps to the virtual level image plane.
#pragma once

#include <memory>
#include <opencv2/core.hpp>

namespace mavcore::servo {

struct CylinderTrackerOptions {
  int range = 10;            // moving-edge search range along the edge normal [px]
  double threshold = 2000;   // vpMe likelihood threshold of a site
  double sample_step = 6;    // distance between moving-edge sites [px]
  int mask_size = 5;         // vpMe convolution mask size [px]
  int border = 6;            // rows kept clear of the image top and bottom [px]
  int min_sites = 8;         // fewer good sites on an edge than this = lost
  double min_width = 3;      // narrowest band accepted [px]
  double detect_blur = 1.5;  // Gaussian sigma before the column gradient profile [px]
  // Each tracked frame is checked against a fresh band detection; moving edges that
  // disagree with it by more than this (a jump beyond the search range, or a texture edge
  // captured) are restarted at the detection. 0 disables the check.
  double max_disagreement = 3.0;  // [px]
  // A band is accepted only if both edge peaks of the column profile stand this many times
  // above the profile's median absolute deviation (background texture alone reaches ~5, a
  // cylinder in view ~10-80): with the cylinder out of view the detection reports no band
  // instead of pairing two texture edges. 0 disables the test.
  double min_contrast = 7.0;
};

struct CylinderEdges {
  bool ok = false;                      // both edges found
  bool redetected = false;              // this frame started from a fresh detection
  double u_left = 0, u_right = 0;       // edge columns at the principal row [px]
  double x_left = 0, x_right = 0;       // the same in calibrated coordinates (u - c_x) / f_x
  int sites_left = 0, sites_right = 0;  // good moving-edge sites per edge
};

// Pinhole intrinsics of the (undistorted) image the tracker works on.
struct TrackerCamera {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

// The cylinder band's edges from the column profile of the horizontal intensity gradient,
// averaged over all rows: the strongest rising and strongest falling columns. Needs the
// cylinder to differ from its background in mean brightness. ok = false if no band.
CylinderEdges DetectCylinderBand(const cv::Mat& gray, const TrackerCamera& camera,
                                 const CylinderTrackerOptions& options);

class CylinderEdgeTracker {
 public:
  CylinderEdgeTracker(const TrackerCamera& camera, const CylinderTrackerOptions& options = {});
  ~CylinderEdgeTracker();
  CylinderEdgeTracker(CylinderEdgeTracker&&) noexcept;
  CylinderEdgeTracker& operator=(CylinderEdgeTracker&&) noexcept;

  // Tracks both edges in a grey uint8 image; detects the band first on the first frame,
  // after Reset() and after a loss. Throws std::invalid_argument on a bad image.
  CylinderEdges Track(const cv::Mat& gray);
  // Starts the moving edges at the given columns (pixels), e.g. from a prediction.
  CylinderEdges Initialize(const cv::Mat& gray, double u_left, double u_right);
  void Reset();
  bool tracking() const;
  const TrackerCamera& camera() const { return camera_; }
  const CylinderTrackerOptions& options() const { return options_; }

 private:
  struct Impl;
  TrackerCamera camera_;
  CylinderTrackerOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mavcore::servo
