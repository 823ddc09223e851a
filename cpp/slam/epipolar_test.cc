// The mapper's epipolar search on the ray-cast test room: corners of one rendered
// view are found in a second view at the projection of their true (rendered-depth)
// position and triangulated there; flat patches and a textureless target are not.
#include "slam/epipolar.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "slam/test_scene.h"

namespace mavcore::slam {
namespace {

struct View {
  Frame frame;
  Pose T_world_cam;
  EpipolarView Epipolar() const { return {&frame, testing::TestCamera(), T_world_cam}; }
};

View FromImage(const cv::Mat& gray, const cv::Mat& depth, const Pose& T_world_cam) {
  return {Frame::Create(gray, depth, 0.0, features::CornerOptions{}), T_world_cam};
}

View Render(const Pose& T_world_cam, cv::Mat* gray = nullptr) {
  static const testing::Room room(2);
  cv::Mat image, depth;
  room.Render(testing::TestCamera(), T_world_cam, &image, &depth);
  if (gray) *gray = image;
  return FromImage(image, depth, T_world_cam);
}

// The second view: 25 cm sideways (about 5 degrees of parallax on the back wall), turned back.
Pose TargetPose() {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(-4.0 * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.25, 0.03, 0.05);
  return T;
}

// The source keyframe's mean depth, as the mapper keeps it (of its points).
double MeanDepth(const Frame& frame) { return cv::mean(frame.depth, frame.depth > 0)[0]; }

struct Outcome {
  int searched = 0;
  std::vector<double> uv_errors;        // level pixels, per found corner
  std::vector<double> position_errors;  // relative to the depth, per found corner
};

// Searches every source corner with a rendered depth whose true point is inside
// the target view.
Outcome SearchAll(const View& source, const View& target) {
  const Intrinsics K = testing::TestCamera();
  const double mean_depth = MeanDepth(source.frame);
  Outcome out;
  for (int level = 0; level < static_cast<int>(source.frame.levels.size()); ++level) {
    for (const cv::Point2f& c : source.frame.levels[level].corners) {
      const Eigen::Vector2d corner(c.x, c.y);
      const Eigen::Vector2d uv0 = LevelToZero(corner, level);
      const float z = source.frame.DepthAt(uv0.x(), uv0.y());
      if (z <= 0) continue;  // on a depth edge: no ground truth
      const Eigen::Vector3d truth = source.T_world_cam * K.Backproject(uv0, z);
      const Eigen::Vector3d in_target = target.T_world_cam.inverse() * truth;
      if (in_target.z() <= 0 || !K.InImage(K.Project(in_target), 8 << level)) continue;
      ++out.searched;
      const EpipolarMatchResult m = EpipolarMatch(source.Epipolar(), target.Epipolar(), level,
                                                  corner, mean_depth, EpipolarOptions{});
      if (!m.found) continue;
      out.uv_errors.push_back((m.target_uv - K.Project(in_target)).norm() / (1 << level));
      out.position_errors.push_back((m.position - truth).norm() / z);
    }
  }
  return out;
}

TEST(SlamEpipolar, CornersAreFoundAtTheirTrueProjectionAndTriangulated) {
  const Outcome out = SearchAll(Render(Pose::Identity()), Render(TargetPose()));
  ASSERT_GT(out.searched, 500);  // measured 546
  const int found = static_cast<int>(out.uv_errors.size());
  EXPECT_GT(found, 0.65 * out.searched);  // measured 390 (71 %)
  std::vector<double> sorted = out.uv_errors;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_LT(sorted[sorted.size() / 2], 0.08);  // median, measured 0.060 level pixels
  // A few corners match a look-alike further along their epipolar segment (the
  // search keeps the best patch score); all others are sub-pixel.
  int subpixel = 0;
  double worst_subpixel_position = 0.0;
  for (size_t i = 0; i < out.uv_errors.size(); ++i) {
    if (out.uv_errors[i] >= 0.5) continue;
    ++subpixel;
    worst_subpixel_position = std::max(worst_subpixel_position, out.position_errors[i]);
  }
  EXPECT_GT(subpixel, 0.9 * found);          // measured 362 of 390
  EXPECT_LT(worst_subpixel_position, 0.03);  // of the depth, measured 0.020
}

TEST(SlamEpipolar, FlatPatchesAndATexturelessTargetAreNotFound) {
  cv::Mat gray;
  const View source = Render(Pose::Identity(), &gray);
  const View target = Render(TargetPose());
  const double mean_depth = MeanDepth(source.frame);
  // Corners of the source searched in a uniform grey target (no corners there).
  const cv::Mat flat(gray.size(), CV_8UC1, cv::Scalar(128));
  const View flat_target = FromImage(flat, cv::Mat(), TargetPose());
  // The same corners with their patches painted flat in the source.
  cv::Mat painted = gray.clone();
  const std::vector<cv::Point2f>& corners = source.frame.levels[0].corners;
  ASSERT_GT(corners.size(), 100u);
  for (const cv::Point2f& c : corners) {
    cv::rectangle(painted, cv::Rect(static_cast<int>(c.x) - 5, static_cast<int>(c.y) - 5, 11, 11),
                  cv::Scalar(90), cv::FILLED);
  }
  const View flat_source = FromImage(painted, source.frame.depth, Pose::Identity());
  int found_in_target = 0;
  for (const cv::Point2f& c : corners) {
    const Eigen::Vector2d corner(c.x, c.y);
    found_in_target += EpipolarMatch(source.Epipolar(), target.Epipolar(), 0, corner, mean_depth,
                                     EpipolarOptions{})
                           .found;
    EXPECT_FALSE(EpipolarMatch(source.Epipolar(), flat_target.Epipolar(), 0, corner, mean_depth,
                               EpipolarOptions{})
                     .found);
    EXPECT_FALSE(EpipolarMatch(flat_source.Epipolar(), target.Epipolar(), 0, corner, mean_depth,
                               EpipolarOptions{})
                     .found);
  }
  EXPECT_GT(found_in_target, 0);  // the textured patches are found (the control)
}

}  // namespace
}  // namespace mavcore::slam
