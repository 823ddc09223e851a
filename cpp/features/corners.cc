#include "features/corners.h"

#include <algorithm>
#include <cstdint>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "common/check.h"

namespace mavcore::features {

namespace {

void CheckOptions(const CornerOptions& o) {
  MAVCORE_CHECK(o.num_levels >= 1 && o.num_levels <= 8,
                "num_levels must be in [1, 8], got " << o.num_levels);
  MAVCORE_CHECK(o.threshold > 0 && o.threshold < 256,
                "threshold must be in [1, 255], got " << o.threshold);
  MAVCORE_CHECK(o.cell_size > 0, "cell_size must be positive, got " << o.cell_size);
  MAVCORE_CHECK(o.max_per_cell >= 0, "max_per_cell must be >= 0, got " << o.max_per_cell);
  MAVCORE_CHECK(o.border >= 0, "border must be >= 0, got " << o.border);
}

void CheckImage(const cv::Mat& image) {
  MAVCORE_CHECK(!image.empty(), "image is empty");
  MAVCORE_CHECK(image.type() == CV_8UC1,
                "image must be single-channel 8-bit, got OpenCV type " << image.type());
}

}  // namespace

std::vector<cv::Mat> BuildPyramid(const cv::Mat& gray, int num_levels) {
  CheckImage(gray);
  MAVCORE_CHECK(num_levels >= 1, "num_levels must be >= 1, got " << num_levels);
  std::vector<cv::Mat> pyramid;
  pyramid.reserve(num_levels);
  pyramid.push_back(gray);
  for (int k = 1; k < num_levels; ++k) {
    const cv::Mat& prev = pyramid.back();
    MAVCORE_CHECK(prev.cols >= 2 && prev.rows >= 2,
                  "image too small for " << num_levels << " pyramid levels");
    cv::Mat next;
    // 2x2 box averaging, as PTAM's half-sampling: cheap and alias-free enough
    // for corner detection.
    cv::resize(prev, next, cv::Size((prev.cols + 1) / 2, (prev.rows + 1) / 2), 0, 0,
               cv::INTER_AREA);
    pyramid.push_back(next);
  }
  return pyramid;
}

namespace internal {

void RingOffsets(int step, int ring[16]) {
  // The Bresenham circle of radius 3 in circular order. The score is a maximum
  // over all arcs, so the start and direction of the ring do not matter.
  static constexpr int kDx[16] = {0, 1, 2, 3, 3, 3, 2, 1, 0, -1, -2, -3, -3, -3, -2, -1};
  static constexpr int kDy[16] = {3, 3, 2, 1, 0, -1, -2, -3, -3, -3, -2, -1, 0, 1, 2, 3};
  for (int k = 0; k < 16; ++k) ring[k] = kDy[k] * step + kDx[k];
}

namespace {

// Lane k: minimum of lanes k..k+8 (mod 16), i.e. of the arc of 9 ring pixels
// starting at k, by doubling windows 2, 4, 8 and one more lane.
inline cv::v_uint8x16 ArcMin9(const cv::v_uint8x16& d) {
  cv::v_uint8x16 m = cv::v_min(d, cv::v_rotate_right<1>(d, d));
  m = cv::v_min(m, cv::v_rotate_right<2>(m, m));
  m = cv::v_min(m, cv::v_rotate_right<4>(m, m));
  return cv::v_min(m, cv::v_rotate_right<8>(d, d));
}

// A raw corner in the compact form the suppression works on (16 bytes instead of
// a 28-byte cv::KeyPoint: 26k raw corners on level 0 of a floor frame).
struct RawCorner {
  int x, y, score;
  int parent;  // union-find link, -1: root (current maximum of its blob)
};

// cv::AGAST's non-maximum suppression, which is not FAST's 3x3 test: corners
// 4-connected to the corner directly above or directly left form one blob and
// only the blob's strongest corner survives. A union-find over the raster-ordered
// corners keeps the blob maximum at each root; merging two roots a (the blob of
// the current corner) and b, a is attached to b only if a's score is strictly
// smaller, so ties go to a. OpenCV applies the same rule in the same order (first
// above, then left), hence the same survivor on ties. Leaves parent = -1 on the
// survivors.
void SuppressBlobs(std::vector<RawCorner>& raw, int cols, std::vector<int>& column_last) {
  const int n = static_cast<int>(raw.size());
  auto find = [&raw](int i) {
    while (raw[i].parent >= 0) {
      // Path halving: only non-roots move, so which corner is a root is unchanged.
      const int up = raw[raw[i].parent].parent;
      if (up >= 0) raw[i].parent = up;
      i = raw[i].parent;
    }
    return i;
  };
  auto merge = [&raw](int a, int b) {
    if (raw[a].score < raw[b].score) {
      raw[a].parent = b;
    } else {
      raw[b].parent = a;
    }
  };
  // Latest corner of each column so far: the one directly above if on row y - 1.
  column_last.assign(cols, -1);
  for (int i = 0; i < n; ++i) {
    const int x = raw[i].x;
    const int y = raw[i].y;
    const int above = column_last[x];
    column_last[x] = i;
    if (above >= 0 && raw[above].y + 1 == y) merge(i, find(above));
    if (i > 0 && raw[i - 1].y == y && raw[i - 1].x + 1 == x) {
      const int a = find(i);
      const int b = find(i - 1);
      if (a != b) merge(a, b);
    }
  }
}

}  // namespace

int OastScore(const uchar* p, const int ring[16], int threshold) {
  // The 16 ring pixels packed in two 64-bit words: byte stores followed by a
  // 16-byte load stall store forwarding (with that and both polarities always
  // computed, a score took ~20 ns, now ~12 ns: bench_corners' synthetic frame).
  uint64_t low = 0, high = 0;
  for (int k = 0; k < 8; ++k) {
    low |= static_cast<uint64_t>(p[ring[k]]) << (8 * k);
    high |= static_cast<uint64_t>(p[ring[k + 8]]) << (8 * k);
  }
  const cv::v_uint8x16 circle = cv::v_reinterpret_as_u8(cv::v_uint64x2(low, high));
  const cv::v_uint8x16 centre = cv::v_setall_u8(p[0]);
  // The pixel is a corner at b when some arc has all differences > b (strict,
  // as the segment test), so the largest such b is (best arc minimum) - 1 <= 254.
  // cv::AGAST finds the same b by a binary search over [threshold, 255) that
  // runs its decision tree at each step and returns `threshold` when even that
  // fails; that search takes most of cv::AGAST's time after the detection.
  // Saturating differences (uint8 '-' of the universal intrinsics saturates): a
  // ring pixel on the wrong side of the centre gives 0 and breaks its arcs.
  const int brighter = cv::v_reduce_max(ArcMin9(circle - centre));
  // A bright arc of 9 overlaps every other arc of 9, so a bright corner has no
  // dark arc at all: skip the second polarity.
  if (brighter > threshold) return brighter - 1;
  const int darker = cv::v_reduce_max(ArcMin9(centre - circle));
  return std::max(threshold, std::min(std::max(brighter, darker) - 1, 254));
}

std::vector<cv::KeyPoint> Agast(const cv::Mat& image, int threshold, bool nonmax) {
  CheckImage(image);
  // cv::AGAST's OAST 9/16 detection is a scalar decision tree (OpenCV 4.6:
  // 4.9 ms for level 0 of a 640x480 floor frame, cv::FAST 1.0 ms, bench_corners);
  // cv::FAST TYPE_9_16 without suppression runs the same 9-of-16 test with strict
  // comparisons over the same pixels [3, size - 3) with SIMD and returns the same
  // corners in the same raster order.
  //
  // The raw corners are many (26k on a floor frame, 37k = 1 MB of keypoints on
  // bench_corners' synthetic one, against 1-6k survivors): their buffers are kept
  // per thread between calls (fresh vectors each call: 2.7 instead of 2.1 ms on
  // that synthetic level 0).
  thread_local std::vector<cv::KeyPoint> keypoints;
  thread_local std::vector<RawCorner> raw;
  thread_local std::vector<int> column_last;
  cv::FAST(image, keypoints, threshold, false, cv::FastFeatureDetector::TYPE_9_16);
  int ring[16];
  RingOffsets(static_cast<int>(image.step), ring);
  raw.resize(keypoints.size());
  for (size_t i = 0; i < keypoints.size(); ++i) {
    RawCorner& c = raw[i];
    c.x = static_cast<int>(keypoints[i].pt.x);
    c.y = static_cast<int>(keypoints[i].pt.y);
    c.score = OastScore(image.ptr<uchar>(c.y) + c.x, ring, threshold);
    c.parent = -1;
  }
  if (nonmax) SuppressBlobs(raw, image.cols, column_last);
  size_t kept = 0;
  for (const RawCorner& c : raw) kept += c.parent < 0;
  // Survivors keep FAST's keypoint fields (size 7, angle -1, octave 0, as
  // cv::AGAST's) with the OAST score as response.
  std::vector<cv::KeyPoint> out;
  out.reserve(kept);
  for (size_t i = 0; i < raw.size(); ++i) {
    if (raw[i].parent >= 0) continue;
    out.push_back(keypoints[i]);
    out.back().response = static_cast<float>(raw[i].score);
  }
  return out;
}

std::vector<cv::KeyPoint> ReferenceAgast(const cv::Mat& image, int threshold, bool nonmax) {
  CheckImage(image);
  std::vector<cv::KeyPoint> keypoints;  // cv::AGAST appends: start empty
  cv::AGAST(image, keypoints, threshold, nonmax, cv::AgastFeatureDetector::OAST_9_16);
  return keypoints;
}

std::vector<Corner> BucketCorners(const std::vector<cv::KeyPoint>& keypoints, cv::Size size,
                                  int level, const CornerOptions& options) {
  CheckOptions(options);
  const int border = options.border;
  const int cols = size.width;
  const int rows = size.height;
  const int cell_size = options.cell_size;
  const int grid_cols = (cols + cell_size - 1) / cell_size;
  const int grid_rows = (rows + cell_size - 1) / cell_size;
  const int n = static_cast<int>(keypoints.size());

  // Counting sort of the keypoints by cell (stable: raster order inside a cell),
  // instead of a hash map of vectors: no allocation per cell.
  std::vector<int> cell(n, -1);  // -1: inside the border margin, dropped
  std::vector<int> cell_start(static_cast<size_t>(grid_cols) * grid_rows + 1, 0);
  std::vector<char> keep(n, 0);
  for (int i = 0; i < n; ++i) {
    const cv::Point2f& pt = keypoints[i].pt;
    if (pt.x < border || pt.y < border || pt.x >= cols - border || pt.y >= rows - border) {
      continue;
    }
    cell[i] = static_cast<int>(pt.y) / cell_size * grid_cols + static_cast<int>(pt.x) / cell_size;
    ++cell_start[cell[i] + 1];
    keep[i] = 1;
  }
  const size_t max_per_cell = static_cast<size_t>(options.max_per_cell);
  if (max_per_cell > 0) {
    bool any_full = false;
    for (size_t c = 0; c + 1 < cell_start.size(); ++c) {
      any_full = any_full || static_cast<size_t>(cell_start[c + 1]) > max_per_cell;
      cell_start[c + 1] += cell_start[c];
    }
    if (any_full) {
      std::vector<int> members(cell_start.back());
      std::vector<int> next(cell_start.begin(), cell_start.end() - 1);
      for (int i = 0; i < n; ++i) {
        if (cell[i] >= 0) members[next[cell[i]]++] = i;
      }
      auto by_score = [&keypoints](int a, int b) {
        return keypoints[a].response > keypoints[b].response;
      };
      for (size_t c = 0; c + 1 < cell_start.size(); ++c) {
        const auto begin = members.begin() + cell_start[c];
        const auto end = members.begin() + cell_start[c + 1];
        if (static_cast<size_t>(end - begin) <= max_per_cell) continue;
        // Same partial_sort over the same raster-ordered members as before: the
        // same corners survive among equal scores.
        std::partial_sort(begin, begin + max_per_cell, end, by_score);
        for (auto it = begin + max_per_cell; it != end; ++it) keep[*it] = 0;
      }
    }
  }

  std::vector<Corner> corners;
  for (int i = 0; i < n; ++i) {
    if (keep[i]) {
      corners.push_back({keypoints[i].pt.x, keypoints[i].pt.y, level, keypoints[i].response});
    }
  }
  // FAST and Agast return raster order already; sort only if a caller did not.
  auto row_major = [](const Corner& a, const Corner& b) {
    return a.y != b.y ? a.y < b.y : a.x < b.x;
  };
  if (!std::is_sorted(corners.begin(), corners.end(), row_major)) {
    std::sort(corners.begin(), corners.end(), row_major);
  }
  return corners;
}

}  // namespace internal

std::vector<Corner> DetectLevel(const cv::Mat& level_image, int level,
                                const CornerOptions& options) {
  CheckOptions(options);
  CheckImage(level_image);
  std::vector<cv::KeyPoint> keypoints;
  if (options.detector == CornerDetector::kFast) {
    cv::FAST(level_image, keypoints, options.threshold, options.nonmax_suppression,
             cv::FastFeatureDetector::TYPE_9_16);
  } else {
    keypoints = internal::Agast(level_image, options.threshold, options.nonmax_suppression);
  }
  return internal::BucketCorners(keypoints, level_image.size(), level, options);
}

std::vector<Corner> DetectCorners(const std::vector<cv::Mat>& pyramid,
                                  const CornerOptions& options) {
  CheckOptions(options);
  MAVCORE_CHECK(!pyramid.empty(), "pyramid has no levels");
  std::vector<Corner> all;
  const int levels = std::min<int>(options.num_levels, pyramid.size());
  for (int level = 0; level < levels; ++level) {
    const float scale = static_cast<float>(1 << level);
    for (Corner c : DetectLevel(pyramid[level], level, options)) {
      // Pixel centres: level-k pixel u covers level-0 pixels [u*2^k, (u+1)*2^k).
      c.x = (c.x + 0.5f) * scale - 0.5f;
      c.y = (c.y + 0.5f) * scale - 0.5f;
      all.push_back(c);
    }
  }
  return all;
}

std::vector<Corner> DetectCorners(const cv::Mat& gray, const CornerOptions& options) {
  CheckOptions(options);
  return DetectCorners(BuildPyramid(gray, options.num_levels), options);
}

}  // namespace mavcore::features
