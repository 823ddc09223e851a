// SLAM hot paths on the ray-cast textured room (640x480): frame preparation
// (pyramid + corners), tracking per frame against the map built so far (the
// mapper thread runs as in real use; times are the tracking thread's CPU time),
// one local bundle adjustment of the size the mapper solves, and the relocalizer
// (one small-image comparison; the candidates for a lost frame among 1000 keyframes).
#include <benchmark/benchmark.h>

#include <random>

#include "slam/bundle_adjustment.h"
#include "slam/relocalizer.h"
#include "slam/system.h"
#include "slam/test_scene.h"

namespace {

using namespace mavcore::slam;

struct Frames {
  std::vector<cv::Mat> gray, depth;
  std::vector<Pose> truth;
};

const Frames& RoomFrames() {
  static const Frames frames = [] {
    Frames f;
    testing::Room room(1);
    f.truth = testing::SwayTrajectory(150, 1.5);
    for (const Pose& T : f.truth) {
      cv::Mat g, d;
      room.Render(testing::TestCamera(), T, &g, &d);
      f.gray.push_back(g);
      f.depth.push_back(d);
    }
    return f;
  }();
  return frames;
}

void BM_FrameCreate(benchmark::State& state) {
  const Frames& f = RoomFrames();
  SlamOptions options;
  options.tracker.corners.detector = state.range(0) ? mavcore::features::CornerDetector::kAgast
                                                    : mavcore::features::CornerDetector::kFast;
  size_t i = 0, corners = 0;
  for (auto _ : state) {
    const Frame frame = Frame::Create(f.gray[i % f.gray.size()], f.depth[i % f.gray.size()], i,
                                      options.tracker.corners);
    corners = 0;
    for (const Level& l : frame.levels) corners += l.corners.size();
    benchmark::DoNotOptimize(corners);
    ++i;
  }
  state.counters["corners"] = static_cast<double>(corners);
  state.SetLabel(state.range(0) ? "AGAST, 4 levels" : "FAST, 4 levels");
}
BENCHMARK(BM_FrameCreate)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

void BM_TrackFrame(benchmark::State& state) {
  const Frames& f = RoomFrames();
  SlamOptions options;
  options.mode = static_cast<DepthMode>(state.range(0));
  options.tracker.corners.detector = state.range(1) ? mavcore::features::CornerDetector::kAgast
                                                    : mavcore::features::CornerDetector::kFast;
  options.tracker.detect_min_level = static_cast<int>(state.range(2));
  std::unique_ptr<SlamSystem> slam;
  size_t i = 0;
  int lost = 0;
  for (auto _ : state) {
    if (!slam || i == f.gray.size()) {
      state.PauseTiming();
      if (slam) slam->WaitForMapper();
      slam = std::make_unique<SlamSystem>(testing::TestCamera(), options);
      // Map start (and monocular initialization) is not per-frame tracking.
      for (i = 0; i < 40; ++i) slam->Track(f.gray[i], f.depth[i], i / 30.0);
      state.ResumeTiming();
    }
    const TrackingResult r = slam->Track(f.gray[i], f.depth[i], i / 30.0);
    lost += r.state != TrackingState::kOk;
    ++i;
  }
  if (slam) slam->WaitForMapper();
  state.counters["lost"] = lost;
  state.SetLabel(std::string(DepthModeName(options.mode)) +
                 (state.range(1) ? ", AGAST" : ", FAST") + ", corners from level " +
                 std::to_string(state.range(2)));
}
// Third argument: TrackerOptions::detect_min_level (finer levels searched densely).
BENCHMARK(BM_TrackFrame)
    ->Args({static_cast<int>(DepthMode::kRgbd), 1, 0})
    ->Args({static_cast<int>(DepthMode::kRgbd), 1, 1})
    ->Args({static_cast<int>(DepthMode::kRgbd), 1, 2})
    ->Args({static_cast<int>(DepthMode::kRgbd), 0, 0})
    ->Args({static_cast<int>(DepthMode::kDepthFirstFrame), 1, 0})
    ->Args({static_cast<int>(DepthMode::kMono), 1, 0})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(300);

// A local BA of the mapper's size: 6 keyframes, ~1500 points seen 4 times, noisy.
void BM_LocalBundleAdjustment(benchmark::State& state) {
  const Intrinsics K = testing::TestCamera();
  const auto traj = testing::SwayTrajectory(120, 1.5);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.7);
  BaProblem base;
  for (int c = 0; c < 6; ++c) base.cameras[c] = BaCamera{traj[c * 20], K, c == 0};
  for (int p = 0; p < 1500; ++p) {
    const Eigen::Vector3d X(u(rng) * 2, u(rng) * 1.2, 2.8 + u(rng));
    base.points[p] = BaPoint{X, false};
    for (int c = 0; c < 6; ++c) {
      const Eigen::Vector3d pc = traj[c * 20].inverse() * X;
      const Eigen::Vector2d uv = K.Project(pc) + Eigen::Vector2d(noise(rng), noise(rng));
      if (K.InImage(uv, 0))
        base.observations.push_back(BaObservation{c, p, uv, 1.0, pc.z(), 0.005});
    }
  }
  BaOptions options;
  options.max_iterations = 8;
  options.use_depth = state.range(0) != 0;
  for (auto _ : state) {
    BaProblem problem = base;
    benchmark::DoNotOptimize(SolveBundleAdjustment(&problem, options));
  }
  state.counters["observations"] = static_cast<double>(base.observations.size());
  state.SetLabel(options.use_depth ? "rgbd (reprojection + depth)" : "reprojection only");
}
BENCHMARK(BM_LocalBundleAdjustment)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

// Thesis 3.1.3: one 80x60 small-image comparison (SSD) took 16 us there.
void BM_SmallImageDistance(benchmark::State& state) {
  const Frames& f = RoomFrames();
  const SmallImageOptions options;
  const SmallImage a(f.gray[0], testing::TestCamera(), options);
  const SmallImage b(f.gray[75], testing::TestCamera(), options);
  for (auto _ : state) benchmark::DoNotOptimize(a.Distance(b));
  state.SetLabel("80x60 small images, one keyframe comparison");
}
BENCHMARK(BM_SmallImageDistance)->Unit(benchmark::kMicrosecond);

// The relocalizer's candidates for a lost frame in a map of `range(0)` keyframes (0:
// as tracked), from the small images alone or (`range(1)`) with the second stage: the
// keyframes of the tracked sway, copied under new ids (same signatures) up to that
// count. Per query: its small image, SSD against every keyframe, ESM on the
// shortlist, then descriptors + PnP RANSAC against the closest keyframes (the second
// stage runs when the small images' candidates fail). The tracker's verification of each candidate
// (a normal tracking search) comes on top.
void BM_RelocalizationCandidates(benchmark::State& state) {
  const Frames& f = RoomFrames();
  SlamOptions options;
  options.mode = DepthMode::kRgbd;
  options.mapper.synchronous = true;
  SlamSystem slam(testing::TestCamera(), options);
  for (size_t i = 0; i < f.gray.size(); ++i) slam.Track(f.gray[i], f.depth[i], i / 30.0);
  Map& map = *slam.map();
  const int wanted = static_cast<int>(state.range(0));
  int tracked_keyframes = 0;
  {
    auto lock = map.WriteLock();
    std::vector<KeyFrame> originals;
    for (const auto& [id, kf] : map.keyframes)
      if (kf.signature) originals.push_back(kf);
    tracked_keyframes = static_cast<int>(originals.size());
    int next = map.keyframes.rbegin()->first + 1;
    for (size_t k = 0; static_cast<int>(map.keyframes.size()) < wanted; ++k) {
      KeyFrame copy = originals[k % originals.size()];
      copy.id = next++;
      map.keyframes[copy.id] = copy;
    }
  }
  const Relocalizer relocalizer(options.relocalizer);
  // A view between two frames of the sway, 3 cm and 4 degrees off it.
  Pose view = f.truth[72];
  view.linear() = view.linear() * Eigen::AngleAxisd(4 * M_PI / 180, Eigen::Vector3d::UnitY());
  view.translation() += Eigen::Vector3d(0.03, 0.0, 0.0);
  cv::Mat gray, depth;
  testing::Room(1).Render(testing::TestCamera(), view, &gray, &depth);
  const Frame frame = Frame::Create(gray, depth, 0, options.tracker.corners);
  size_t candidates = 0;
  for (auto _ : state) {
    std::vector<int> ranked;
    const SmallImage query(frame.levels[0].image, testing::TestCamera(),
                           options.relocalizer.small_image);
    candidates = relocalizer.SmallImageCandidates(map, query, &ranked).size();
    if (state.range(1))
      candidates +=
          relocalizer.DescriptorCandidate(map, frame, testing::TestCamera(), ranked) ? 1 : 0;
  }
  state.SetLabel(state.range(1) ? "small images + descriptors/PnP" : "small images only");
  state.counters["keyframes"] = static_cast<double>(map.keyframes.size());
  state.counters["distinct"] = tracked_keyframes;
  state.counters["candidates"] = static_cast<double>(candidates);
}
BENCHMARK(BM_RelocalizationCandidates)
    ->Args({0, 0})
    ->Args({1000, 0})
    ->Args({0, 1})
    ->Args({1000, 1})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
