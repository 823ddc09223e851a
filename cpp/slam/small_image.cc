#include "slam/small_image.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "common/check.h"

namespace mavcore::slam {

namespace {

// Bilinear sample of a float image; the caller keeps (x, y) in [0, cols-1) x [0, rows-1).
float SampleBilinear(const cv::Mat& image, double x, double y) {
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const float ax = static_cast<float>(x - x0), ay = static_cast<float>(y - y0);
  const float* r0 = image.ptr<float>(y0) + x0;
  const float* r1 = image.ptr<float>(y0 + 1) + x0;
  return (1.f - ay) * ((1.f - ax) * r0[0] + ax * r0[1]) + ay * ((1.f - ax) * r1[0] + ax * r1[1]);
}

}  // namespace

SmallImage::SmallImage(const cv::Mat& gray, const Intrinsics& camera,
                       const SmallImageOptions& options) {
  MAVCORE_CHECK(!gray.empty() && gray.type() == CV_8UC1, "small image needs an 8-bit grey image");
  MAVCORE_CHECK(options.width >= 8 && options.width <= gray.cols,
                "small image width " << options.width << " must be in [8, " << gray.cols << "]");
  const int width = options.width;
  const int height =
      std::max(6, static_cast<int>(std::lround(gray.rows * double(width) / gray.cols)));
  const double sx = double(width) / gray.cols, sy = double(height) / gray.rows;
  camera_ = Intrinsics{
      camera.fx * sx, camera.fy * sy, (camera.cx + 0.5) * sx - 0.5, (camera.cy + 0.5) * sy - 0.5,
      width,          height};
  cv::Mat small;
  cv::resize(gray, small, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  small.convertTo(values_, CV_32F);
  if (options.blur_sigma > 0) {
    cv::GaussianBlur(values_, values_, cv::Size(0, 0), options.blur_sigma, options.blur_sigma,
                     cv::BORDER_REPLICATE);
  }
  Standardize();
}

void SmallImage::Standardize() {
  // Zero mean and unit variance: the comparison ignores exposure (gain and offset).
  cv::Scalar mean, stddev;
  cv::meanStdDev(values_, mean, stddev);
  const double scale = stddev[0] > 1e-6 ? 1.0 / stddev[0] : 0.0;
  values_.convertTo(values_, CV_32F, scale, -mean[0] * scale);
  cv::Sobel(values_, grad_x_, CV_32F, 1, 0, 1, 0.5, 0, cv::BORDER_REPLICATE);
  cv::Sobel(values_, grad_y_, CV_32F, 0, 1, 1, 0.5, 0, cv::BORDER_REPLICATE);
  const int width = values_.cols, height = values_.rows;
  quantized_.resize(static_cast<size_t>(width) * height);
  for (int r = 0; r < height; ++r) {
    const float* row = values_.ptr<float>(r);
    for (int c = 0; c < width; ++c) {
      // 16 levels per standard deviation, +-8 sigma: |a - b| <= 254, so a row of
      // squared differences cannot overflow 32 bits.
      quantized_[static_cast<size_t>(r) * width + c] =
          static_cast<int16_t>(std::clamp(std::lround(row[c] * 16.0f), -127L, 127L));
    }
  }
}

bool SmallImage::SameCamera(const SmallImage& other) const {
  const Intrinsics &a = camera_, &b = other.camera_;
  return a.width == b.width && a.height == b.height && std::abs(a.fx - b.fx) < 1e-9 &&
         std::abs(a.fy - b.fy) < 1e-9 && std::abs(a.cx - b.cx) < 1e-9 &&
         std::abs(a.cy - b.cy) < 1e-9;
}

SmallImage SmallImage::InCamera(const Intrinsics& small_camera) const {
  MAVCORE_CHECK(!empty(), "resampling an empty small image");
  MAVCORE_CHECK(small_camera.width >= 8 && small_camera.height >= 6 && small_camera.fx > 0 &&
                    small_camera.fy > 0,
                "invalid small camera " << small_camera.width << "x" << small_camera.height);
  SmallImage out;
  out.camera_ = small_camera;
  out.values_ = cv::Mat::zeros(small_camera.height, small_camera.width, CV_32F);
  // Same centre and orientation: a pixel's ray in the new camera, projected into this
  // one (the homography K_this K_new^-1).
  const Intrinsics& K = camera_;
  for (int r = 0; r < small_camera.height; ++r) {
    float* row = out.values_.ptr<float>(r);
    for (int c = 0; c < small_camera.width; ++c) {
      const double u = K.fx * (c - small_camera.cx) / small_camera.fx + K.cx;
      const double v = K.fy * (r - small_camera.cy) / small_camera.fy + K.cy;
      if (u >= 0.0 && v >= 0.0 && u < width() - 1 && v < height() - 1)
        row[c] = SampleBilinear(values_, u, v);
    }
  }
  out.Standardize();
  return out;
}

int64_t SmallImage::Distance(const SmallImage& other) const {
  MAVCORE_CHECK(quantized_.size() == other.quantized_.size() && width() == other.width(),
                "small images of different sizes: " << width() << "x" << height() << " and "
                                                    << other.width() << "x" << other.height());
  const int16_t* a = quantized_.data();
  const int16_t* b = other.quantized_.data();
  const int w = width();
  int64_t total = 0;
  for (int r = 0; r < height(); ++r, a += w, b += w) {
    int32_t sum = 0;
    for (int c = 0; c < w; ++c) {
      // The difference fits 16 bits (|a - b| <= 254), so the compiler can use the
      // 16-bit multiply-add of pairs (SSE2 pmaddwd) without widening first: 5.0 ->
      // 1.3 us per comparison (bench_slam BM_SmallImageDistance).
      const int16_t d = static_cast<int16_t>(a[c] - b[c]);
      sum += int32_t(d) * d;
    }
    total += sum;
  }
  return total;
}

Eigen::Matrix3d SmallImage::AlignRotation(const SmallImage& other,
                                          const Eigen::Matrix3d& R_this_other, int iterations,
                                          double* rms_out, double* overlap_out) const {
  MAVCORE_CHECK(!empty() && !other.empty(), "alignment of an empty small image");
  // Template: `other` (the keyframe), fixed, with its gradients. Each step warps this
  // image (the query) into the template's pixels: x -> K_this R K_other^-1 x, and
  // solves for a rotation increment applied on the template side (R <- R Exp(w))
  // plus an intensity offset. ESM: the Jacobian uses the mean of the template's and
  // the warped image's gradients, which converges in fewer steps than either alone.
  const Intrinsics& Kt = other.camera_;
  const Intrinsics& Kq = camera_;
  const int w = other.width(), h = other.height();
  Eigen::Matrix3d R = R_this_other;
  cv::Mat warped(h, w, CV_32F), valid(h, w, CV_8U);
  double rms = 0.0, overlap = 0.0, offset = 0.0;
  for (int it = 0; it < std::max(1, iterations); ++it) {
    int count = 0;
    for (int r = 0; r < h; ++r) {
      float* wr = warped.ptr<float>(r);
      uint8_t* vr = valid.ptr<uint8_t>(r);
      for (int c = 0; c < w; ++c) {
        const Eigen::Vector3d ray((c - Kt.cx) / Kt.fx, (r - Kt.cy) / Kt.fy, 1.0);
        const Eigen::Vector3d q = R * ray;
        vr[c] = 0;
        if (q.z() < 1e-3) continue;
        const double u = Kq.fx * q.x() / q.z() + Kq.cx, v = Kq.fy * q.y() / q.z() + Kq.cy;
        if (!(u >= 0.0 && v >= 0.0 && u < width() - 1 && v < height() - 1)) continue;
        wr[c] = SampleBilinear(values_, u, v);
        vr[c] = 1;
        ++count;
      }
    }
    overlap = double(count) / (w * h);
    if (count < 0.2 * w * h) break;  // the views hardly overlap: nothing to align
    Eigen::Matrix4d H = Eigen::Matrix4d::Zero();
    Eigen::Vector4d g = Eigen::Vector4d::Zero();
    double sse = 0.0;
    int used = 0;
    for (int r = 1; r < h - 1; ++r) {
      const float* wr = warped.ptr<float>(r);
      const uint8_t* vr = valid.ptr<uint8_t>(r);
      const uint8_t* vu = valid.ptr<uint8_t>(r - 1);
      const uint8_t* vd = valid.ptr<uint8_t>(r + 1);
      const float* tr = other.values_.ptr<float>(r);
      const float* gx = other.grad_x_.ptr<float>(r);
      const float* gy = other.grad_y_.ptr<float>(r);
      for (int c = 1; c < w - 1; ++c) {
        if (!(vr[c] && vr[c - 1] && vr[c + 1] && vu[c] && vd[c])) continue;
        const double wgx = 0.5 * (wr[c + 1] - wr[c - 1]);
        const double wgy = 0.5 * (warped.ptr<float>(r + 1)[c] - warped.ptr<float>(r - 1)[c]);
        const double mgx = 0.5 * (wgx + gx[c]), mgy = 0.5 * (wgy + gy[c]);
        // Image motion of a template pixel under a small rotation of its ray (the
        // classic rotational flow field): d(u, v) / d(w).
        const double a = (c - Kt.cx) / Kt.fx, b = (r - Kt.cy) / Kt.fy;
        Eigen::Vector4d J;
        J.head<3>() = mgx * Kt.fx * Eigen::Vector3d(-a * b, 1.0 + a * a, -b) +
                      mgy * Kt.fy * Eigen::Vector3d(-1.0 - b * b, a * b, a);
        J(3) = -1.0;  // intensity offset
        const double e = wr[c] - tr[c] - offset;
        H += J * J.transpose();
        g += J * e;
        sse += e * e;
        ++used;
      }
    }
    if (used < 20) break;
    rms = std::sqrt(sse / used);
    const Eigen::Vector4d delta = -H.ldlt().solve(g);
    if (!delta.allFinite()) break;
    Eigen::Matrix<double, 6, 1> xi = Eigen::Matrix<double, 6, 1>::Zero();
    xi.tail<3>() = delta.head<3>();
    R = R * ExpSE3(xi).linear();
    offset += delta(3);
    // 1e-4 rad is 0.05 px at a 525 px focal length, far below what the tracker's search
    // that follows needs; 1e-5 took about twice the steps for nothing.
    if (delta.head<3>().norm() < 1e-4) break;
  }
  if (rms_out) *rms_out = rms;
  if (overlap_out) *overlap_out = overlap;
  return R;
}

}  // namespace mavcore::slam
