// Map merging (cpp/slam/merge.h) on two maps of the ray-cast room built apart by the
// RGB-D SLAM (320x240, synchronous mapper): merge time per stage (wall and process
// CPU), alignment error against the truth, and the seam: distances of the fused
// point pairs, distance of the points to the room's true surfaces, and pairs of
// points from the two maps left within 1 cm.
//   bench_merge [--keyframes N] [--runs R] [--maps DIR] [--seam-keyframes N]
//               [--seam-fixed N] [--seam-iterations N]
// builds two maps of about N keyframes each (default 200) and merges fresh copies R
// times (default 5; each copy loaded from a saved file). With --maps the two map
// files are kept in DIR and reused by the next run (building them takes minutes). The
// --seam-* options override MergeOptions' seam bundle adjustment.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <string>
#include <vector>

#include "slam/system.h"
#include "slam/test_scene.h"

namespace {

using namespace mavcore::slam;

Intrinsics Camera() { return Intrinsics{262.5, 262.5, 159.5, 119.5, 320, 240}; }

SlamOptions Options() {
  SlamOptions o;
  o.mode = DepthMode::kRgbd;
  o.mapper.synchronous = true;
  // Many keyframes in a small room: one every ~8 cm of travel, none culled as
  // redundant, no periodic global BA (its cost would dominate building the maps).
  o.mapper.keyframe_distance_ratio = 0.03;
  o.mapper.redundant_keyframe_ratio = 2.0;
  o.mapper.global_ba_interval = 0;
  return o;
}

// A lawnmower-like sweep across the room facing the back wall, from depth z0 to z1.
std::vector<Pose> Sweep(int frames, double z0, double z1, double phase) {
  std::vector<Pose> poses;
  for (int i = 0; i < frames; ++i) {
    const double s = static_cast<double>(i) / (frames - 1);
    const double w = 2 * M_PI * s;
    Pose T = Pose::Identity();
    T.translation() = Eigen::Vector3d(1.1 * std::sin(3 * w + phase), 0.2 * std::sin(2 * w + phase),
                                      z0 + (z1 - z0) * s);
    T.linear() = (Eigen::AngleAxisd(0.4 * std::sin(5 * w + phase), Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(0.08 * std::sin(4 * w), Eigen::Vector3d::UnitX()))
                     .toRotationMatrix();
    poses.push_back(T);
  }
  return poses;
}

struct Built {
  std::string path;
  std::vector<Pose> truth;
  int keyframes = 0, points = 0, lost = 0;
  double seconds = 0;
};

Built Build(const testing::Room& room, std::vector<Pose> truth, int target_keyframes,
            const std::string& path) {
  Built b;
  b.truth = std::move(truth);
  b.path = path;
  if (std::filesystem::exists(path)) {  // kept from an earlier run (--maps)
    const auto slam = SlamSystem::Load(path, Options());
    auto lock = slam->map()->ReadLock();
    b.keyframes = static_cast<int>(slam->map()->keyframes.size());
    b.points = static_cast<int>(slam->map()->points.size());
    return b;
  }
  const auto start = std::chrono::steady_clock::now();
  SlamSystem slam(Camera(), Options());
  for (size_t i = 0; i < b.truth.size(); ++i) {
    cv::Mat gray, depth;
    room.Render(Camera(), b.truth[i], &gray, &depth);
    b.lost += slam.Track(gray, depth, i / 30.0).state != TrackingState::kOk;
    auto lock = slam.map()->ReadLock();
    if (static_cast<int>(slam.map()->keyframes.size()) >= target_keyframes) break;
  }
  slam.Save(path);
  auto lock = slam.map()->ReadLock();
  b.keyframes = static_cast<int>(slam.map()->keyframes.size());
  b.points = static_cast<int>(slam.map()->points.size());
  b.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return b;
}

double ProcessCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

// Time this thread was runnable but waited for a core (ms; /proc/thread-self/schedstat:
// run time, run-queue wait, time slices): on a loaded machine wall = CPU + this.
double RunQueueWaitMs() {
  std::FILE* f = std::fopen("/proc/thread-self/schedstat", "r");
  if (f == nullptr) return 0.0;
  unsigned long long run = 0, wait = 0;
  const int n = std::fscanf(f, "%llu %llu", &run, &wait);
  std::fclose(f);
  return n == 2 ? wait * 1e-6 : 0.0;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p / 100.0 * v.size()))];
}

}  // namespace

int main(int argc, char** argv) {
  int target = 200, runs = 5;
  std::string maps_dir;
  MergeOptions merge;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string arg = argv[i];
    if (arg == "--seam-keyframes")
      merge.max_seam_keyframes = std::atoi(argv[i + 1]);
    else if (arg == "--seam-fixed")
      merge.max_seam_fixed_keyframes = std::atoi(argv[i + 1]);
    else if (arg == "--seam-iterations")
      merge.seam_ba_iterations = std::atoi(argv[i + 1]);
    else if (arg == "--keyframes")
      target = std::atoi(argv[i + 1]);
    else if (arg == "--runs")
      runs = std::atoi(argv[i + 1]);
    else if (arg == "--maps")
      maps_dir = argv[i + 1];
    else {
      std::fprintf(stderr,
                   "usage: bench_merge [--keyframes N] [--runs R] [--maps DIR] "
                   "[--seam-keyframes N] [--seam-fixed N] [--seam-iterations N]\n");
      return 2;
    }
  }
  const testing::Room room(1);
  const std::string dir = !maps_dir.empty() ? maps_dir
                                            : std::filesystem::temp_directory_path().string() +
                                                  "/bench_merge_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  const int frames = 12 * target;  // at most; building stops at the target
  const Built a = Build(room, Sweep(frames, -1.0, 0.6, 0.0), target, dir + "/a.mavmap");
  const Built b = Build(room, Sweep(frames, -0.2, 1.4, 1.3), target, dir + "/b.mavmap");
  std::printf("| map | keyframes | points | lost frames | build s |\n|---|---|---|---|---|\n");
  for (const auto* m : {&a, &b}) {
    std::printf("| %s | %d | %d | %d | %.1f |\n", m == &a ? "A" : "B", m->keyframes, m->points,
                m->lost, m->seconds);
  }
  const Pose T_true = a.truth[0].inverse() * b.truth[0];

  std::printf(
      "\n| run | matched/tried | inliers | fused | added | overlap ms | fuse ms | "
      "seam BA ms (kf) | total ms | CPU ms | run-queue wait ms | t err mm | r err deg |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::vector<double> totals;
  MergeReport last;
  std::unique_ptr<SlamSystem> merged;
  for (int run = 0; run < runs; ++run) {
    auto sa = SlamSystem::Load(a.path, Options());
    const auto sb = SlamSystem::Load(b.path, Options());
    const double cpu0 = ProcessCpuMs(), wait0 = RunQueueWaitMs();
    const MergeReport r = sa->MergeFrom(*sb, merge);
    const double cpu = ProcessCpuMs() - cpu0, wait = RunQueueWaitMs() - wait0;
    const Eigen::Matrix3d R = r.T_a_b.topLeftCorner<3, 3>();
    const double t_err = (r.T_a_b.topRightCorner<3, 1>() - T_true.translation()).norm();
    const double r_err = Eigen::AngleAxisd(R.transpose() * T_true.linear()).angle() * 180.0 / M_PI;
    std::printf(
        "| %d | %d/%d | %d | %d | %d | %.1f | %.1f | %.1f (%zu) | %.1f | %.1f | %.1f | %.2f | "
        "%.3f |\n",
        run, r.keyframes_matched, r.keyframes_tried, r.inliers, r.points_fused, r.points_added,
        r.overlap_ms, r.fuse_ms, r.seam_ba_ms, r.seam_keyframes.size(), r.total_ms, cpu, wait,
        1e3 * t_err, r_err);
    totals.push_back(r.total_ms);
    last = r;
    merged = std::move(sa);
  }
  std::printf("\nmerge time: median %.1f ms, min %.1f ms over %d runs\n", Percentile(totals, 50),
              *std::min_element(totals.begin(), totals.end()), runs);

  // The seam of the last merge.
  const Map& map = *merged->map();
  auto lock = map.ReadLock();
  int a_next_point = 0, a_next_keyframe = 0;
  {
    const auto sa = SlamSystem::Load(a.path, Options());
    a_next_point = sa->map()->next_point_id;
    a_next_keyframe = sa->map()->next_keyframe_id;
  }
  // A fused point: an A point that B keyframes observe too.
  std::vector<double> surface_a, surface_b, surface_fused;
  std::vector<const MapPoint*> from_a, from_b;
  for (const auto& [id, p] : map.points) {
    const double d = testing::RoomSurfaceDistance(a.truth[0] * p.position);
    (id < a_next_point ? surface_a : surface_b).push_back(d);
    (id < a_next_point ? from_a : from_b).push_back(&p);
    const bool fused =
        id < a_next_point &&
        std::any_of(p.observations.begin(), p.observations.end(),
                    [&](const Observation& o) { return o.keyframe >= a_next_keyframe; });
    if (fused) surface_fused.push_back(d);
  }
  int near_pairs = 0;
  for (const MapPoint* p : from_b)
    for (const MapPoint* q : from_a) near_pairs += (p->position - q->position).norm() < 0.01;
  std::printf("\n| seam (last run) | median mm | p95 mm | max mm | n |\n|---|---|---|---|---|\n");
  auto row = [](const char* name, const std::vector<double>& v) {
    std::printf("| %s | %.2f | %.2f | %.2f | %zu |\n", name, 1e3 * Percentile(v, 50),
                1e3 * Percentile(v, 95), 1e3 * Percentile(v, 100), v.size());
  };
  row("fused pair distance (aligned B point to A point)", last.fused_distances);
  row("A points to the true surface", surface_a);
  row("fused points (after the seam BA) to the true surface", surface_fused);
  row("B points (not fused) to the true surface", surface_b);
  std::printf("\nB points left within 1 cm of an A point: %d (of %zu)\n", near_pairs,
              from_b.size());
  if (maps_dir.empty()) std::filesystem::remove_all(dir);
  return 0;
}
