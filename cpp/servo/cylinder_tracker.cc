#include "servo/cylinder_tracker.h"

#include <visp3/core/vpException.h>
#include <visp3/core/vpImage.h>
#include <visp3/core/vpImagePoint.h>
#include <visp3/me/vpMe.h>
#include <visp3/me/vpMeLine.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "common/check.h"

namespace mavcore::servo {

namespace {

void CheckImage(const cv::Mat& gray, const TrackerCamera& camera,
                const CylinderTrackerOptions& options) {
  MAVCORE_CHECK(!gray.empty() && gray.type() == CV_8UC1,
                "image must be a non-empty grey uint8 image");
  MAVCORE_CHECK(gray.rows > 2 * options.border + 4 && gray.cols > 8,
                "image of " << gray.cols << "x" << gray.rows << " px is too small for border "
                            << options.border);
  MAVCORE_CHECK(camera.fx > 0 && camera.fy > 0,
                "focal lengths must be > 0, got fx=" << camera.fx << " fy=" << camera.fy);
}

// Horizontal intensity gradient of the lightly smoothed image (CV_32F).
cv::Mat HorizontalGradient(const cv::Mat& gray, double sigma) {
  cv::Mat smooth, grad;
  cv::GaussianBlur(gray, smooth, cv::Size(0, 0), sigma);
  cv::Sobel(smooth, grad, CV_32F, 1, 0, 3);
  return grad;
}

double ToCalibrated(double u, const TrackerCamera& camera) { return (u - camera.cx) / camera.fx; }

vpImage<unsigned char> ToVisp(const cv::Mat& gray) {
  // vpImage copies here: the tracker keeps no pointer into the caller's buffer.
  cv::Mat dense = gray.isContinuous() ? gray : gray.clone();
  return vpImage<unsigned char>(const_cast<unsigned char*>(dense.ptr<unsigned char>()),
                                static_cast<unsigned int>(dense.rows),
                                static_cast<unsigned int>(dense.cols), true);
}

}  // namespace

CylinderEdges DetectCylinderBand(const cv::Mat& gray, const TrackerCamera& camera,
                                 const CylinderTrackerOptions& options) {
  CheckImage(gray, camera, options);
  const cv::Mat grad = HorizontalGradient(gray, options.detect_blur);
  cv::Mat profile;  // 1 x cols: mean signed horizontal gradient of each column
  cv::reduce(grad.rowRange(options.border, gray.rows - options.border), profile, 0, cv::REDUCE_AVG,
             CV_32F);
  const float* p = profile.ptr<float>();
  const int margin = 2;  // Sobel responses at the outermost columns are border artefacts
  int up = margin, down = margin;
  for (int j = margin; j < profile.cols - margin; ++j) {
    if (p[j] > p[up]) up = j;
    if (p[j] < p[down]) down = j;
  }
  CylinderEdges out;
  // Sub-pixel peak by a parabola through the peak and its neighbours.
  auto refine = [&](int j) {
    const double a = p[j - 1], b = p[j], c = p[j + 1];
    const double den = a - 2 * b + c;
    return std::abs(den) > 1e-12 ? j + 0.5 * (a - c) / den : static_cast<double>(j);
  };
  const double u_up = refine(up), u_down = refine(down);
  const double strongest = std::max(std::abs(p[up]), std::abs(p[down]));
  if (!(p[up] > 0 && p[down] < 0) || std::abs(u_up - u_down) < options.min_width ||
      std::min(std::abs(p[up]), std::abs(p[down])) < 0.2 * strongest) {
    return out;
  }
  if (options.min_contrast > 0) {
    std::vector<float> level(p + margin, p + profile.cols - margin);
    const auto mid = level.begin() + level.size() / 2;
    std::nth_element(level.begin(), mid, level.end());
    const float median = *mid;
    for (float& value : level) value = std::abs(value - median);
    std::nth_element(level.begin(), mid, level.end());
    const double spread = *mid;  // median absolute deviation of the profile
    if (std::min(p[up], -p[down]) < options.min_contrast * spread) return out;
  }
  out.u_left = std::min(u_up, u_down);
  out.u_right = std::max(u_up, u_down);
  out.x_left = ToCalibrated(out.u_left, camera);
  out.x_right = ToCalibrated(out.u_right, camera);
  out.ok = true;
  out.redetected = true;
  return out;
}

struct CylinderEdgeTracker::Impl {
  vpMe me;
  vpMeLine left, right;
  bool tracking = false;
};

CylinderEdgeTracker::CylinderEdgeTracker(const TrackerCamera& camera,
                                         const CylinderTrackerOptions& options)
    : camera_(camera), options_(options), impl_(std::make_unique<Impl>()) {
  MAVCORE_CHECK(camera.fx > 0 && camera.fy > 0, "focal lengths must be > 0");
  MAVCORE_CHECK(options.range > 0 && options.sample_step > 0 && options.mask_size >= 3,
                "range, sample_step must be > 0 and mask_size >= 3");
  Reset();
}

CylinderEdgeTracker::~CylinderEdgeTracker() = default;
CylinderEdgeTracker::CylinderEdgeTracker(CylinderEdgeTracker&&) noexcept = default;
CylinderEdgeTracker& CylinderEdgeTracker::operator=(CylinderEdgeTracker&&) noexcept = default;

void CylinderEdgeTracker::Reset() {
  impl_ = std::make_unique<Impl>();
  impl_->me.setRange(static_cast<unsigned int>(options_.range));
  impl_->me.setThreshold(options_.threshold);
  impl_->me.setSampleStep(options_.sample_step);
  impl_->me.setMaskSize(static_cast<unsigned int>(options_.mask_size));
  impl_->me.setMaskNumber(180);
  impl_->left.setMe(&impl_->me);
  impl_->right.setMe(&impl_->me);
  impl_->tracking = false;
}

bool CylinderEdgeTracker::tracking() const { return impl_->tracking; }

namespace {

// Column of a tracked line a i + b j + c = 0 at row i; NaN for a horizontal line.
double ColumnAtRow(const vpMeLine& line, double row) {
  const double a = line.getA(), b = line.getB(), c = line.getC();
  if (std::abs(b) < 1e-9) return std::nan("");
  return -(a * row + c) / b;
}

// Sub-pixel edge column at the principal row. vpMeLine places its sites on whole pixels
// (and its mask convention shifts them by up to a pixel), so near the tracked line each
// sampled row's gradient peak of the boundary's contrast sign is refined by a parabola,
// and a line u = a + b i is fitted by least squares with one pass of outlier rejection.
// The search window then re-centres on the fitted line (a moving edge left a few pixels
// off still converges onto the boundary). NaN when too few rows support it.
bool FitEdgeLine(const cv::Mat& grad, double& a, double& b, const CylinderTrackerOptions& options) {
  const int half_window = 3;
  const int step = std::max(1, static_cast<int>(options.sample_step / 2));
  // The contrast sign (background darker or brighter than the cylinder) from the summed
  // gradient along the line: texture edges of the other sign are then ignored.
  double sum = 0;
  for (int i = options.border; i < grad.rows - options.border; i += step) {
    const double u = a + b * i;
    if (std::isfinite(u) && u >= 0 && u < grad.cols)
      sum += grad.at<float>(i, static_cast<int>(std::lround(u)));
  }
  const float sign = sum >= 0 ? 1.0f : -1.0f;
  std::vector<double> rows, cols;
  for (int i = options.border; i < grad.rows - options.border; i += step) {
    const double u = a + b * i;
    if (!std::isfinite(u)) continue;
    const int center = static_cast<int>(std::lround(u));
    if (center - half_window < 1 || center + half_window >= grad.cols - 1) continue;
    const float* g = grad.ptr<float>(i);
    int best = center;
    for (int j = center - half_window; j <= center + half_window; ++j) {
      if (sign * g[j] > sign * g[best]) best = j;
    }
    if (sign * g[best] <= 0) continue;
    const double ga = sign * g[best - 1], gb = sign * g[best], gc = sign * g[best + 1];
    const double den = ga - 2 * gb + gc;
    rows.push_back(i);
    cols.push_back(std::abs(den) > 1e-12 ? best + 0.5 * (ga - gc) / den : best);
  }
  std::vector<bool> keep(rows.size(), true);
  for (int pass = 0; pass < 2; ++pass) {
    double n = 0, si = 0, su = 0, sii = 0, siu = 0;
    for (size_t k = 0; k < rows.size(); ++k) {
      if (!keep[k]) continue;
      n += 1;
      si += rows[k];
      su += cols[k];
      sii += rows[k] * rows[k];
      siu += rows[k] * cols[k];
    }
    if (n < options.min_sites) return false;
    const double det = n * sii - si * si;
    b = std::abs(det) > 1e-9 ? (n * siu - si * su) / det : 0.0;
    a = (su - b * si) / n;
    for (size_t k = 0; k < rows.size(); ++k) keep[k] = std::abs(cols[k] - (a + b * rows[k])) < 1.0;
  }
  return true;
}

double RefineEdgeColumn(const cv::Mat& grad, const vpMeLine& line, const TrackerCamera& camera,
                        const CylinderTrackerOptions& options) {
  double a = ColumnAtRow(line, 0.0);
  double b = ColumnAtRow(line, 1.0) - a;
  if (!std::isfinite(a) || !std::isfinite(b)) return std::nan("");
  for (int iteration = 0; iteration < 3; ++iteration) {
    const double previous = a + b * camera.cy;
    if (!FitEdgeLine(grad, a, b, options)) return std::nan("");
    if (std::abs(a + b * camera.cy - previous) < 0.05) break;
  }
  return a + b * camera.cy;
}

}  // namespace

CylinderEdges CylinderEdgeTracker::Initialize(const cv::Mat& gray, double u_left, double u_right) {
  CheckImage(gray, camera_, options_);
  MAVCORE_CHECK(u_right - u_left >= options_.min_width,
                "band from u=" << u_left << " to " << u_right << " px is narrower than "
                               << options_.min_width);
  vpImage<unsigned char> I = ToVisp(gray);
  const double top = options_.border, bottom = gray.rows - 1 - options_.border;
  Reset();
  CylinderEdges out;
  try {
    impl_->left.initTracking(I, vpImagePoint(top, u_left), vpImagePoint(bottom, u_left));
    impl_->right.initTracking(I, vpImagePoint(top, u_right), vpImagePoint(bottom, u_right));
  } catch (const vpException&) {
    return out;  // ok = false: no edge near the given columns
  }
  impl_->tracking = true;
  const cv::Mat grad = HorizontalGradient(gray, 1.0);
  out.u_left = RefineEdgeColumn(grad, impl_->left, camera_, options_);
  out.u_right = RefineEdgeColumn(grad, impl_->right, camera_, options_);
  out.ok = std::isfinite(out.u_left) && std::isfinite(out.u_right);
  out.sites_left = impl_->left.getNbPoints();
  out.sites_right = impl_->right.getNbPoints();
  out.x_left = ToCalibrated(out.u_left, camera_);
  out.x_right = ToCalibrated(out.u_right, camera_);
  return out;
}

CylinderEdges CylinderEdgeTracker::Track(const cv::Mat& gray) {
  CheckImage(gray, camera_, options_);
  if (!impl_->tracking) {
    CylinderEdges found = DetectCylinderBand(gray, camera_, options_);
    if (!found.ok) return found;
    CylinderEdges out = Initialize(gray, found.u_left, found.u_right);
    out.redetected = true;
    if (!out.ok || out.sites_left < options_.min_sites || out.sites_right < options_.min_sites) {
      impl_->tracking = false;
      out.ok = false;
    }
    return out;
  }
  vpImage<unsigned char> I = ToVisp(gray);
  CylinderEdges out;
  try {
    impl_->left.track(I);
    impl_->right.track(I);
  } catch (const vpException&) {
    impl_->tracking = false;  // lost: start again from a fresh detection in this frame
    return Track(gray);
  }
  const cv::Mat grad = HorizontalGradient(gray, 1.0);
  out.u_left = RefineEdgeColumn(grad, impl_->left, camera_, options_);
  out.u_right = RefineEdgeColumn(grad, impl_->right, camera_, options_);
  out.sites_left = impl_->left.getNbPoints();
  out.sites_right = impl_->right.getNbPoints();
  const bool sane = std::isfinite(out.u_left) && std::isfinite(out.u_right) &&
                    out.u_right - out.u_left >= options_.min_width &&
                    out.sites_left >= options_.min_sites && out.sites_right >= options_.min_sites;
  if (!sane) {
    // Lost: try a fresh detection in this same frame before giving up on it.
    impl_->tracking = false;
    return Track(gray);
  }
  if (options_.max_disagreement > 0) {
    const CylinderEdges found = DetectCylinderBand(gray, camera_, options_);
    if (found.ok && (std::abs(found.u_left - out.u_left) > options_.max_disagreement ||
                     std::abs(found.u_right - out.u_right) > options_.max_disagreement)) {
      CylinderEdges restarted = Initialize(gray, found.u_left, found.u_right);
      restarted.redetected = true;
      return restarted;
    }
  }
  out.x_left = ToCalibrated(out.u_left, camera_);
  out.x_right = ToCalibrated(out.u_right, camera_);
  out.ok = true;
  return out;
}

}  // namespace mavcore::servo
