// The tracker on images drawn with OpenCV: a bright vertical band (the cylinder seen from
// above) with its own stripes, on a dark noisy background.
#include "servo/cylinder_tracker.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace mavcore::servo {
namespace {

const TrackerCamera kCamera{300.0, 300.0, 159.5, 119.5};

// Band covering columns [u_left, u_right) exactly (anti-aliased by 8x supersampling, so
// the edge is where the coverage is one half).
cv::Mat DrawBand(double u_left, double u_right, unsigned seed) {
  const int W = 320, H = 240, S = 8;
  cv::Mat big(H, W * S, CV_8UC1, cv::Scalar(60));
  for (int j = 0; j < W * S; ++j) {
    const double u = (j + 0.5) / S - 0.5;  // pixel centres at integer u
    if (u >= u_left && u < u_right) {
      // stripes along the band (texture across rows) so the interior is not uniform
      for (int i = 0; i < H; ++i) big.at<uint8_t>(i, j) = ((i / 7) % 2) ? 200 : 170;
    }
  }
  cv::Mat img;
  cv::resize(big, img, cv::Size(W, H), 0, 0, cv::INTER_AREA);
  cv::Mat noise(H, W, CV_16SC1);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0, 6);
  cv::Mat out;
  img.convertTo(out, CV_16SC1);
  out += noise;
  out.convertTo(out, CV_8UC1);
  return out;
}

TEST(ServoTracker, DetectsBandWithinOnePixel) {
  cv::Mat img = DrawBand(120.3, 171.8, 1);
  CylinderEdges e = DetectCylinderBand(img, kCamera, CylinderTrackerOptions());
  ASSERT_TRUE(e.ok);
  EXPECT_NEAR(e.u_left, 120.3, 1.0);
  EXPECT_NEAR(e.u_right, 171.8, 1.0);
  EXPECT_NEAR(e.x_left, (e.u_left - kCamera.cx) / kCamera.fx, 1e-12);
}

TEST(ServoTracker, TracksMovingBandWithinOnePixel) {
  CylinderEdgeTracker tracker(kCamera);
  double max_err = 0;
  for (int k = 0; k < 20; ++k) {
    const double left = 100.0 + 1.7 * k, right = 150.0 + 2.3 * k;  // moving and widening
    CylinderEdges e = tracker.Track(DrawBand(left, right, 10 + k));
    ASSERT_TRUE(e.ok) << "frame " << k;
    max_err = std::max({max_err, std::abs(e.u_left - left), std::abs(e.u_right - right)});
  }
  EXPECT_LT(max_err, 0.25);  // sub-pixel: well inside the 1 px the issue asks
  EXPECT_TRUE(tracker.tracking());
}

TEST(ServoTracker, RecoversFromJumpBeyondSearchRange) {
  CylinderEdgeTracker tracker(kCamera);
  ASSERT_TRUE(tracker.Track(DrawBand(100.0, 150.0, 4)).ok);
  CylinderEdges e = tracker.Track(DrawBand(160.4, 205.2, 5));  // 60 px: far beyond range 10
  ASSERT_TRUE(e.ok);
  EXPECT_TRUE(e.redetected);
  EXPECT_NEAR(e.u_left, 160.4, 0.5);
  EXPECT_NEAR(e.u_right, 205.2, 0.5);
}

TEST(ServoTracker, ReportsNoBandOnUniformImage) {
  cv::Mat flat(240, 320, CV_8UC1, cv::Scalar(90));
  CylinderEdgeTracker tracker(kCamera);
  EXPECT_FALSE(tracker.Track(flat).ok);
  EXPECT_FALSE(tracker.tracking());
}

TEST(ServoTracker, ReportsNoBandOnTextureAlone) {
  // Background texture (noise and scattered blobs) without a cylinder: its strongest rising
  // and falling columns must not be paired into a band.
  for (unsigned seed = 1; seed <= 5; ++seed) {
    cv::Mat img(240, 320, CV_8UC1);
    cv::RNG rng(seed);
    rng.fill(img, cv::RNG::NORMAL, 60, 12);
    for (int k = 0; k < 60; ++k) {
      cv::circle(img, cv::Point(rng.uniform(0, 320), rng.uniform(0, 240)), rng.uniform(1, 4),
                 cv::Scalar(rng.uniform(120, 255)), cv::FILLED);
    }
    EXPECT_FALSE(DetectCylinderBand(img, kCamera, CylinderTrackerOptions()).ok) << "seed " << seed;
    CylinderEdgeTracker tracker(kCamera);
    EXPECT_FALSE(tracker.Track(img).ok) << "seed " << seed;
  }
}

TEST(ServoTracker, RejectsBadInput) {
  CylinderEdgeTracker tracker(kCamera);
  EXPECT_THROW(tracker.Track(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(tracker.Track(cv::Mat(240, 320, CV_8UC3)), std::invalid_argument);
  EXPECT_THROW(tracker.Initialize(DrawBand(100, 150, 3), 150, 100), std::invalid_argument);
  EXPECT_THROW(CylinderEdgeTracker(TrackerCamera{0, 300, 160, 120}), std::invalid_argument);
}

}  // namespace
}  // namespace mavcore::servo
