// C++ time per 640x480 frame of the mapping hot paths: (3.12) subsampling, OctoMap
// insertion of the full and of the subsampled cloud, cube map insertion. The frame is
// an analytic room corner (wall at 3 m, floor 1.2 m below the camera, a box at 1.5 m).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "mapping/cube_map.h"
#include "mapping/occupancy.h"
#include "mapping/subsampling.h"

namespace {

using mavcore::mapping::ColoredCloud;
using mavcore::mapping::PinholeIntrinsics;
using mavcore::mapping::SubsamplingOptions;

const PinholeIntrinsics kCamera{525.0, 525.0, 319.5, 239.5};

cv::Mat RoomDepth() {
  cv::Mat depth(480, 640, CV_32FC1);
  for (int r = 0; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      const double x = (c - kCamera.cx) / kCamera.fx, y = (r - kCamera.cy) / kCamera.fy;
      double z = 3.0;                       // wall
      if (y > 0) z = std::min(z, 1.2 / y);  // floor (y points down)
      if (std::abs(1.5 * x) < 0.4 && 1.5 * y > -0.3 && 1.5 * y < 0.5) z = std::min(z, 1.5);  // box
      depth.at<float>(r, c) = static_cast<float>(z);
    }
  }
  return depth;
}

SubsamplingOptions Variant(int64_t which) {
  return which == 0 ? mavcore::mapping::FullDensityOptions() : SubsamplingOptions();
}

const char* Label(int64_t which) { return which == 0 ? "full cloud" : "(3.12) default"; }

void BM_Subsample(benchmark::State& state) {
  const cv::Mat depth = RoomDepth();
  const SubsamplingOptions options = Variant(state.range(0));
  size_t points = 0;
  for (auto _ : state) {
    points = mavcore::mapping::SubsampleDepth(depth, cv::Mat(), kCamera,
                                              Eigen::Matrix4d::Identity(), options)
                 .size();
    benchmark::DoNotOptimize(points);
  }
  state.counters["points"] = static_cast<double>(points);
  state.SetLabel(Label(state.range(0)));
}
BENCHMARK(BM_Subsample)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// range(0): cloud (0 full, 1 subsampled); range(1): OctoMap discretize.
void BM_OctoMapInsert(benchmark::State& state) {
  const ColoredCloud cloud = mavcore::mapping::SubsampleDepth(
      RoomDepth(), cv::Mat(), kCamera, Eigen::Matrix4d::Identity(), Variant(state.range(0)));
  mavcore::mapping::OccupancyOptions options;  // 10 cm
  options.discretize = state.range(1) != 0;
  mavcore::mapping::OccupancyMap map(options);
  for (auto _ : state) map.Insert(cloud.xyz.data(), cloud.size(), cloud.origin);
  state.counters["points"] = static_cast<double>(cloud.size());
  state.counters["points/s"] = benchmark::Counter(static_cast<double>(cloud.size()),
                                                  benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(std::string(Label(state.range(0))) + (options.discretize ? ", discretize" : ""));
}
BENCHMARK(BM_OctoMapInsert)
    ->Args({0, 0})
    ->Args({0, 1})
    ->Args({1, 0})
    ->Unit(benchmark::kMillisecond);

void BM_CubeMapInsert(benchmark::State& state) {
  const ColoredCloud cloud = mavcore::mapping::SubsampleDepth(
      RoomDepth(), cv::Mat(), kCamera, Eigen::Matrix4d::Identity(), SubsamplingOptions());
  mavcore::mapping::CubeMap map;
  double t = 0.0;
  for (auto _ : state) map.Insert(cloud.xyz.data(), cloud.size(), cloud.origin, t += 0.05);
  state.counters["points"] = static_cast<double>(cloud.size());
  state.SetLabel(Label(1));
}
BENCHMARK(BM_CubeMapInsert)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
