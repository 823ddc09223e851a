// The relocalizer's whole-image descriptor (thesis 3.1.3, after PTAM): a small,
// blurred, zero-mean and unit-variance copy of a frame (80x60 for a 640x480 camera,
// as in the thesis). Two of them are compared by the sum of squared differences, and
// the rotation between two views is refined by efficient second-order minimization
// (ESM) of the same photometric error.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "slam/geometry.h"
#include "slam/options.h"

namespace mavcore::slam {

class SmallImage {
 public:
  SmallImage() = default;
  // From an 8-bit grey image taken with `camera`: area-averaged down, blurred,
  // normalized to zero mean and unit variance (a flat image becomes all zeros).
  SmallImage(const cv::Mat& gray, const Intrinsics& camera, const SmallImageOptions& options);

  bool empty() const { return quantized_.empty(); }
  int width() const { return values_.cols; }
  int height() const { return values_.rows; }
  // The camera of the small image (the source camera scaled to its size).
  const Intrinsics& camera() const { return camera_; }
  // True when `other` has the same small camera (size and intrinsics): the two can
  // be compared pixel by pixel.
  bool SameCamera(const SmallImage& other) const;
  // This view as `small_camera` would see it from the same centre and orientation
  // (another vehicle's camera: other size, focal length or principal point), by
  // resampling the normalized image; pixels outside this view are set to the mean
  // (0). Lets cameras of different vehicles be compared (thesis 3.1.3).
  SmallImage InCamera(const Intrinsics& small_camera) const;

  // Sum of squared differences of the normalized images (in units of 1/256 of a
  // variance per pixel): 0 for the same view; about 2 * 256 * pixels for unrelated
  // views. Both images must have the same size.
  int64_t Distance(const SmallImage& other) const;

  // Rotation R_this_other that best maps `other` (a keyframe) onto this image
  // (the query) for a camera turning about its centre: this(x) ~ other(w(x)) with
  // w the homography K_other R^T K_this^-1. Starts from `R_this_other` and runs ESM;
  // `rms` receives the final RMS photometric error (in standard deviations) over
  // the overlapping pixels, and `overlap` their fraction.
  Eigen::Matrix3d AlignRotation(const SmallImage& other, const Eigen::Matrix3d& R_this_other,
                                int iterations, double* rms = nullptr,
                                double* overlap = nullptr) const;

 private:
  // Zero mean and unit variance of values_, then its gradients and quantized copy.
  void Standardize();

  cv::Mat values_;                  // CV_32FC1, zero mean, unit variance
  cv::Mat grad_x_, grad_y_;         // CV_32FC1 central differences of values_
  std::vector<int16_t> quantized_;  // values_ * 16, clamped: the fast SSD
  Intrinsics camera_;
};

}  // namespace mavcore::slam
