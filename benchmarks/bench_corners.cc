// Corner detection per 640x480 frame: OpenCV's cv::AGAST, mavcore's AGAST (same
// corners and scores, FAST's SIMD segment test) and FAST, on level 0 and over the
// 4 pyramid levels the tracker uses, plus the pyramid itself.
//
// Frames: a synthetic textured frame and, when rendered (benchmarks/slam_tables.py
// renders them), 8 frames of each generated sequence in
// $MAVCORE_CACHE/slam-bench/{xyz,floor,mav}-200-kinect (default ~/.cache/mavcore).
// Times of the OpenCV and mavcore AGAST rows include the same bucketing.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "features/corners.h"

namespace {

using mavcore::features::CornerDetector;
using mavcore::features::CornerOptions;

// A deterministic textured frame: smoothed noise plus blocks, the kind of
// contrast a room texture gives.
cv::Mat TexturedFrame() {
  cv::Mat image(480, 640, CV_8UC1);
  cv::RNG rng(7);
  rng.fill(image, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(image, image, cv::Size(0, 0), 2.0);
  cv::normalize(image, image, 0, 255, cv::NORM_MINMAX);
  for (int i = 0; i < 60; ++i) {
    cv::Point p(rng.uniform(0, 600), rng.uniform(0, 440));
    cv::rectangle(image, p, p + cv::Point(rng.uniform(10, 40), rng.uniform(10, 40)),
                  cv::Scalar(rng.uniform(0, 255)), cv::FILLED);
  }
  return image;
}

struct FrameSet {
  std::string name;
  std::vector<std::vector<cv::Mat>> pyramids;
};

// 8 frames spread over the sequence's rgb/ folder, as grey images; none if absent.
std::vector<cv::Mat> SequenceFrames(const std::string& folder) {
  std::vector<cv::String> files;
  try {
    cv::glob(folder + "/rgb/*.png", files, false);
  } catch (const cv::Exception&) {
    return {};
  }
  std::vector<cv::Mat> frames;
  const size_t count = std::min<size_t>(8, files.size());
  for (size_t i = 0; i < count; ++i) {
    cv::Mat gray = cv::imread(files[i * files.size() / count], cv::IMREAD_GRAYSCALE);
    if (!gray.empty()) frames.push_back(gray);
  }
  return frames;
}

std::vector<FrameSet> FrameSets(int num_levels) {
  std::vector<std::pair<std::string, std::vector<cv::Mat>>> sets = {
      {"synthetic", {TexturedFrame()}}};
  const char* cache = std::getenv("MAVCORE_CACHE");
  const char* home = std::getenv("HOME");
  const std::string root =
      cache ? std::string(cache) : std::string(home ? home : ".") + "/.cache/mavcore";
  for (const char* preset : {"xyz", "floor", "mav"}) {
    auto frames = SequenceFrames(root + "/slam-bench/" + preset + "-200-kinect");
    if (!frames.empty()) sets.push_back({preset, frames});
  }
  std::vector<FrameSet> out;
  for (auto& [name, frames] : sets) {
    FrameSet set{name, {}};
    for (const cv::Mat& f : frames) {
      set.pyramids.push_back(mavcore::features::BuildPyramid(f, num_levels));
    }
    out.push_back(set);
  }
  return out;
}

enum class Method { kOpenCvAgast, kMavcoreAgast, kFast };

size_t DetectPyramid(const std::vector<cv::Mat>& pyramid, int levels, Method method,
                     const CornerOptions& base) {
  CornerOptions options = base;
  options.detector = method == Method::kFast ? CornerDetector::kFast : CornerDetector::kAgast;
  size_t corners = 0;
  for (int level = 0; level < levels; ++level) {
    const cv::Mat& image = pyramid[level];
    if (method == Method::kOpenCvAgast) {
      corners += mavcore::features::internal::BucketCorners(
                     mavcore::features::internal::ReferenceAgast(image, options.threshold,
                                                                 options.nonmax_suppression),
                     image.size(), level, options)
                     .size();
    } else {
      corners += mavcore::features::DetectLevel(image, level, options).size();
    }
  }
  return corners;
}

void BM_Detect(benchmark::State& state, const FrameSet* set, Method method, int levels) {
  const CornerOptions options;  // the tracker's defaults: threshold 20, 4 per 32 px cell
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        DetectPyramid(set->pyramids[i++ % set->pyramids.size()], levels, method, options));
  }
  // Corners per frame over the whole set (the loop above may stop mid-set).
  double corners = 0.0;
  for (const auto& pyramid : set->pyramids) {
    corners += DetectPyramid(pyramid, levels, method, options);
  }
  state.counters["corners"] = corners / set->pyramids.size();
}

void BM_Pyramid(benchmark::State& state, const FrameSet* set) {
  size_t i = 0;
  for (auto _ : state) {
    auto pyramid = mavcore::features::BuildPyramid(set->pyramids[i++ % set->pyramids.size()][0],
                                                   CornerOptions().num_levels);
    benchmark::DoNotOptimize(pyramid.data());
  }
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  static const std::vector<FrameSet> sets = FrameSets(CornerOptions().num_levels);
  const std::pair<Method, const char*> methods[] = {{Method::kOpenCvAgast, "OpenCV_AGAST"},
                                                    {Method::kMavcoreAgast, "mavcore_AGAST"},
                                                    {Method::kFast, "FAST"}};
  for (const FrameSet& set : sets) {
    for (int levels : {1, 4}) {
      for (const auto& [method, label] : methods) {
        const std::string name =
            set.name + "/" + label + "/" + (levels == 1 ? "level0" : "4levels");
        benchmark::RegisterBenchmark(name.c_str(), BM_Detect, &set, method, levels)
            ->Unit(benchmark::kMillisecond);
      }
    }
    benchmark::RegisterBenchmark((set.name + "/pyramid").c_str(), BM_Pyramid, &set)
        ->Unit(benchmark::kMillisecond);
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
