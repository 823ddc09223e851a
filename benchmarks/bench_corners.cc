// Corners per 640x480 frame and time per frame, FAST against AGAST.
#include <benchmark/benchmark.h>

#include <opencv2/imgproc.hpp>

#include "features/corners.h"

namespace {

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

void BM_Corners(benchmark::State& state) {
  const cv::Mat frame = TexturedFrame();
  mavcore::features::CornerOptions options;
  options.detector = state.range(0) == 0 ? mavcore::features::CornerDetector::kFast
                                         : mavcore::features::CornerDetector::kAgast;
  size_t corners = 0;
  for (auto _ : state) {
    corners = mavcore::features::DetectCorners(frame, options).size();
    benchmark::DoNotOptimize(corners);
  }
  state.counters["corners"] = static_cast<double>(corners);
  state.SetLabel(state.range(0) == 0 ? "FAST 4 levels" : "AGAST 4 levels");
}
BENCHMARK(BM_Corners)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
