// The relocalizer (thesis 3.1.3, after PTAM [123] and ORB-SLAM): finds where a camera
// is in an existing map from appearance alone, for a tracker that is LOST or a new
// camera joining the map. It proposes start poses; the tracker accepts one only if
// its normal search and checks (and the stricter recovery checks) confirm it.
//
// Stage 1 (thesis): every keyframe keeps a small blurry image (SmallImage, 80x60);
// the query's small image is compared with all of them by SSD, and the rotation
// between the query and the best keyframes is refined by ESM. The candidate pose is
// the keyframe's position with that rotation.
// Stage 2 (beyond the thesis, as ORB-SLAM): for views farther from any keyframe,
// ORB descriptors of the query's corners are matched with those of the map points
// seen by the best keyframes, and the pose comes from PnP + RANSAC.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/core/types.hpp>
#include <optional>
#include <vector>

#include "slam/frame.h"
#include "slam/geometry.h"
#include "slam/options.h"
#include "slam/small_image.h"

namespace mavcore::slam {

class Map;

// What the relocalizer keeps of a keyframe, computed once when it is inserted.
struct KeyFrameSignature {
  SmallImage small_image;
  std::vector<int> point_ids;  // map points observed in the keyframe, one per descriptor row
  cv::Mat descriptors;         // ORB, CV_8UC1, 32 bytes per row
};

// One map point observation of a keyframe, to describe it.
struct ObservedPoint {
  int point = -1;
  int level = 0;
  Eigen::Vector2d uv;  // level-0 pixels
};

enum class RelocalizationMethod { kSmallImage, kDescriptors };
const char* RelocalizationMethodName(RelocalizationMethod method);

struct RelocalizationCandidate {
  int keyframe = -1;  // the matched keyframe
  Pose T_world_cam = Pose::Identity();
  RelocalizationMethod method = RelocalizationMethod::kSmallImage;
  double score = 0.0;  // small image: RMS error after ESM (std devs); descriptors: PnP inliers
};

// ORB descriptors at given corners of a frame's pyramid (orientation by intensity
// centroid, descriptor on the corner's own level). `kept` flags the corners that got
// one (too close to the border: none); rows of the result follow the kept corners.
cv::Mat DescribeCorners(const Frame& frame, const std::vector<int>& levels,
                        const std::vector<Eigen::Vector2d>& uv0, std::vector<char>* kept);

// The descriptors of the map points observed by the first `count` of `keyframes`,
// with the points' ids and current positions (points culled since are skipped). The
// map read lock is held by the caller.
struct MapPointDescriptors {
  std::vector<int> point_ids;
  std::vector<Eigen::Vector3d> positions;
  cv::Mat descriptors;  // one row per point
};
MapPointDescriptors DescriptorsOfKeyFrames(const Map& map, const std::vector<int>& keyframes,
                                           int count);
// Matches of `query` rows with `train` rows (Hamming) that pass the distance and
// ratio tests of `options`, the first match of each train row only.
std::vector<cv::DMatch> MatchDescriptors(const cv::Mat& query, const cv::Mat& train,
                                         const RelocalizerOptions& options);

// The camera pose from 3D points (world) and their images (level-0 pixels) by EPnP
// RANSAC (options' iterations, inlier threshold and minimum inliers); `inliers`
// receives the indices of the inlier pairs. Nothing when too few inliers.
std::optional<Pose> SolvePnpRansac(const std::vector<cv::Point3f>& object,
                                   const std::vector<cv::Point2f>& image, const Intrinsics& camera,
                                   const RelocalizerOptions& options, std::vector<int>* inliers);

class Relocalizer {
 public:
  explicit Relocalizer(const RelocalizerOptions& options) : options_(options) {}

  // The keyframe's signature from its frame and the points it observes.
  std::shared_ptr<const KeyFrameSignature> Describe(const Frame& frame, const Intrinsics& camera,
                                                    const std::vector<ObservedPoint>& points) const;
  // The observations of keyframe `id` (map read lock held by the caller).
  static std::vector<ObservedPoint> ObservedPoints(const Map& map, int id);

  // Stage 1: candidates from the small images, best first (at most
  // small_image_candidates), their rotations refined by ESM. `ranked` receives every
  // keyframe id with a signature, closest small image first (for stage 2).
  std::vector<RelocalizationCandidate> SmallImageCandidates(const Map& map, const SmallImage& query,
                                                            std::vector<int>* ranked) const;
  // Stage 2: a PnP pose from descriptor matches between the frame's corners and the
  // map points of `keyframes` (the first descriptor_keyframes of them). The map read
  // lock is taken inside, briefly.
  std::optional<RelocalizationCandidate> DescriptorCandidate(
      const Map& map, const Frame& frame, const Intrinsics& camera,
      const std::vector<int>& keyframes) const;

  const RelocalizerOptions& options() const { return options_; }

 private:
  RelocalizerOptions options_;
};

}  // namespace mavcore::slam
