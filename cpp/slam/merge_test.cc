// Map merging (merge.h) on the ray-cast room: two maps of overlapping pans, each in
// its own frame (its first camera), merged into one.
#include "slam/merge.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "slam/system.h"
#include "slam/test_scene.h"

namespace mavcore::slam {
namespace {

using testing::Looking;

// A pan from yaw0 to yaw1 (degrees) while moving from p0 to p1, room frame.
std::vector<Pose> Pan(int frames, double yaw0, double yaw1, const Eigen::Vector3d& p0,
                      const Eigen::Vector3d& p1) {
  std::vector<Pose> poses;
  for (int i = 0; i < frames; ++i) {
    const double s = static_cast<double>(i) / (frames - 1);
    poses.push_back(Looking(yaw0 + (yaw1 - yaw0) * s, 3 * std::sin(5 * s), p0 + s * (p1 - p0)));
  }
  return poses;
}

SlamOptions Options() {
  SlamOptions options;
  options.mode = DepthMode::kRgbd;
  options.mapper.synchronous = true;
  return options;
}

struct Built {
  std::unique_ptr<SlamSystem> slam;
  std::vector<Pose> truth;  // room frame; the map's origin is truth[0]
};

Built Build(const testing::Room& room, std::vector<Pose> truth) {
  Built b{std::make_unique<SlamSystem>(testing::TestCamera(), Options()), std::move(truth)};
  for (size_t i = 0; i < b.truth.size(); ++i) {
    cv::Mat gray, depth;
    room.Render(testing::TestCamera(), b.truth[i], &gray, &depth);
    EXPECT_EQ(b.slam->Track(gray, depth, i / 30.0).state, TrackingState::kOk) << i;
  }
  return b;
}

const testing::Room& RoomA() {
  static const testing::Room room(3);
  return room;
}

// A: the left half of the room; B: the right half, from elsewhere; ~20 degrees shared.
std::vector<Pose> TruthA() { return Pan(60, -35, 5, {0, 0, 0}, {0.2, 0, 0.05}); }
std::vector<Pose> TruthB() { return Pan(60, -15, 35, {0.15, -0.05, 0.25}, {0.4, 0.0, 0.1}); }

// The true B-to-A transform: both maps start at their first camera.
Pose TrueTab() { return TruthA()[0].inverse() * TruthB()[0]; }

double AngleDeg(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle() * 180 / M_PI; }

// The maps are built once and saved; each test loads its own copies.
std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("mavcore_merge_test_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

struct SavedMaps {
  std::map<std::string, std::string> paths;
  ~SavedMaps() {
    for (const auto& [name, path] : paths) std::filesystem::remove(path);
  }
};

const std::string& SavedMap(const std::string& which) {
  static const SavedMaps saved{[] {
    std::map<std::string, std::string> p;
    for (const std::string& name : {"a", "b", "other_room"}) p[name] = TempPath(name + ".mavmap");
    Build(RoomA(), TruthA()).slam->Save(p["a"]);
    Build(RoomA(), TruthB()).slam->Save(p["b"]);
    // The same geometry with other textures: nothing of A to be seen.
    const testing::Room other(11);
    Build(other, TruthB()).slam->Save(p["other_room"]);
    return p;
  }()};
  return saved.paths.at(which);
}

std::unique_ptr<SlamSystem> LoadMap(const std::string& which) {
  return SlamSystem::Load(SavedMap(which), Options());
}

TEST(MergeMaps, AlignsTwoOverlappingMapsAndFusesTheirSharedPoints) {
  Built a{LoadMap("a"), TruthA()};
  const Built b{LoadMap("b"), TruthB()};
  int a_keyframes, a_points, b_keyframes, b_points, a_next_point;
  {
    auto la = a.slam->map()->ReadLock();
    auto lb = b.slam->map()->ReadLock();
    a_keyframes = static_cast<int>(a.slam->map()->keyframes.size());
    a_points = static_cast<int>(a.slam->map()->points.size());
    a_next_point = a.slam->map()->next_point_id;
    b_keyframes = static_cast<int>(b.slam->map()->keyframes.size());
    b_points = static_cast<int>(b.slam->map()->points.size());
  }
  const MergeReport report = a.slam->MergeFrom(*b.slam, MergeOptions{});
  // Measured: all 6 keyframes tried verify (2 when the check compared the moved pose
  // with the PnP pose, which the narrow overlap leaves 7-34 cm uncertain).
  EXPECT_GE(report.keyframes_matched, 5);
  EXPECT_EQ(report.keyframes_rejected, 0);
  EXPECT_EQ(report.keyframes_added, b_keyframes);
  EXPECT_EQ(report.points_added + report.points_fused, b_points);
  EXPECT_GT(report.points_fused, 50);

  // Alignment against the truth.
  const Pose T_true = TrueTab();
  const Eigen::Matrix3d R = report.T_a_b.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = report.T_a_b.topRightCorner<3, 1>();
  const double t_err = (t - T_true.translation()).norm();
  const double r_err = AngleDeg(R.transpose() * T_true.linear());
  std::printf(
      "merge: %d/%d keyframes matched, %d inliers, rms %.2f mm, fused %d, t_err %.2f mm, "
      "r_err %.3f deg, %.1f ms (overlap %.1f, fuse %.1f, seam BA %.1f ms)\n",
      report.keyframes_matched, report.keyframes_tried, report.inliers, 1e3 * report.inlier_rms_m,
      report.points_fused, 1e3 * t_err, r_err, report.total_ms, report.overlap_ms, report.fuse_ms,
      report.seam_ba_ms);
  EXPECT_NEAR(report.scale, 1.0, 1e-12);  // SE(3) for metric maps
  EXPECT_LT(t_err, 0.008);                // measured 4.9-5.0 mm (6/6 keyframes)
  EXPECT_LT(r_err, 0.2);                  // measured 0.10 deg

  const Map& map = *a.slam->map();
  auto lock = map.ReadLock();
  EXPECT_EQ(static_cast<int>(map.keyframes.size()), a_keyframes + b_keyframes);
  // Ids: unique by construction of the maps; every reference resolves, no keyframe
  // observes a point twice.
  for (const auto& [id, kf] : map.keyframes) {
    EXPECT_EQ(kf.id, id);
    EXPECT_LT(id, map.next_keyframe_id);
    ASSERT_TRUE(kf.signature != nullptr);
  }
  for (const auto& [id, p] : map.points) {
    EXPECT_EQ(p.id, id);
    EXPECT_LT(id, map.next_point_id);
    EXPECT_TRUE(map.keyframes.count(p.source_keyframe)) << id;
    std::set<int> seen;
    for (const Observation& o : p.observations) {
      EXPECT_TRUE(map.keyframes.count(o.keyframe)) << id;
      EXPECT_TRUE(seen.insert(o.keyframe).second) << "point " << id << " twice in " << o.keyframe;
    }
  }
  EXPECT_LE(static_cast<int>(map.points.size()), a_points + report.points_added);
  // No duplicates left at the seam: no point that came from B lies within 1 cm of a
  // point of A (fused ones became that A point).
  int near_pairs = 0;
  std::vector<double> surface;
  for (const auto& [id, p] : map.points) {
    surface.push_back(testing::RoomSurfaceDistance(TruthA()[0] * p.position));
    if (id < a_next_point) continue;
    for (const auto& [other, q] : map.points) {
      if (other >= a_next_point) break;
      near_pairs += (p.position - q.position).norm() < 0.01;
    }
  }
  std::sort(surface.begin(), surface.end());
  std::printf("surface distance: median %.2f mm, p95 %.2f mm, max %.2f mm; pairs < 1 cm: %d\n",
              1e3 * surface[surface.size() / 2], 1e3 * surface[surface.size() * 95 / 100],
              1e3 * surface.back(), near_pairs);
  int a_pairs = 0;
  for (const auto& [id, p] : map.points) {
    if (id >= a_next_point) break;
    for (const auto& [other, q] : map.points) {
      if (other >= id) break;
      a_pairs += (p.position - q.position).norm() < 0.01;
    }
  }
  std::printf("A-A pairs < 1 cm: %d of %d points\n", a_pairs, a_points);
  // Distinct corners of one map lie that close too (121 pairs among A's 2066 points,
  // measured): the B points left next to A points are no denser than that, where
  // unfused duplicates would add about one pair per fused point (1180 fused).
  EXPECT_LE(near_pairs * a_points, a_pairs * report.points_added);
  EXPECT_LT(surface[surface.size() * 95 / 100], 0.01);
}

TEST(MergeMaps, MergedMapSavesLoadsAndANewTrackerRelocalizesInIt) {
  auto a = LoadMap("a");
  const auto b = LoadMap("b");
  a->MergeFrom(*b, MergeOptions{});
  const std::string path = TempPath("merged.mavmap");
  a->Save(path);
  auto merged = SlamSystem::Load(path, Options());
  std::filesystem::remove(path);
  // A new camera where only B had mapped (B's last view, 35 degrees right): it joins
  // by relocalization and is tracked in A's frame.
  const int tracker = merged->AddTracker(testing::TestCamera());
  const std::vector<Pose> truth = TruthB();
  int first_tracked = -1;
  for (int i = 0; i < 5; ++i) {
    const Pose T_room_cam = truth[truth.size() - 1 - i];
    cv::Mat gray, depth;
    RoomA().Render(testing::TestCamera(), T_room_cam, &gray, &depth);
    const TrackingResult r = merged->Track(gray, depth, 100.0 + i / 30.0, tracker);
    if (r.state != TrackingState::kOk) continue;
    if (first_tracked < 0) first_tracked = i;
    const Pose expected = TruthA()[0].inverse() * T_room_cam;
    EXPECT_LT((r.T_world_cam.translation() - expected.translation()).norm(), 0.02) << i;
    EXPECT_LT(AngleDeg(r.T_world_cam.linear().transpose() * expected.linear()), 1.0) << i;
  }
  EXPECT_EQ(first_tracked, 0);
}

// B as a monocular map would have it: half the size, no depth readings.
void ScaleMap(Map* map, double s) {
  auto lock = map->WriteLock();
  for (auto& [id, kf] : map->keyframes) {
    kf.T_world_cam.translation() *= s;
    kf.mean_depth *= s;
  }
  for (auto& [id, p] : map->points) {
    p.position *= s;
    for (Observation& o : p.observations) o.depth = 0.0;
  }
}

TEST(MergeMaps, EstimatesTheScaleOfAMapWithAnotherScaleAsSim3) {
  auto a = LoadMap("a");
  const auto b = LoadMap("b");
  ScaleMap(b->map().get(), 0.5);
  MergeOptions options;
  options.estimate_scale = true;
  const MergeReport report = a->MergeFrom(*b, options);
  std::printf("sim3: scale %.5f, %d keyframes, %d inliers, fused %d\n", report.scale,
              report.keyframes_matched, report.inliers, report.points_fused);
  EXPECT_NEAR(report.scale, 2.0, 0.01);
  const Pose T_true = TrueTab();
  const Eigen::Vector3d t = report.T_a_b.topRightCorner<3, 1>();
  EXPECT_LT((t - T_true.translation()).norm(), 0.01);
  EXPECT_GT(report.points_fused, 50);
  // Without scale estimation the same maps do not align: never merged on a guess.
  auto a2 = LoadMap("a");
  EXPECT_THROW(a2->MergeFrom(*b, MergeOptions{}), std::runtime_error);
}

TEST(MergeMaps, MapsWithoutOverlapAreNotMerged) {
  auto a = LoadMap("a");
  const auto other = LoadMap("other_room");
  int keyframes = 0, points = 0;
  {
    auto lock = a->map()->ReadLock();
    keyframes = static_cast<int>(a->map()->keyframes.size());
    points = static_cast<int>(a->map()->points.size());
  }
  try {
    a->MergeFrom(*other, MergeOptions{});
    ADD_FAILURE() << "merged maps of two different rooms";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no verified overlap"), std::string::npos) << e.what();
  }
  auto lock = a->map()->ReadLock();
  EXPECT_EQ(static_cast<int>(a->map()->keyframes.size()), keyframes);
  EXPECT_EQ(static_cast<int>(a->map()->points.size()), points);
}

// Repeated merges of fresh copies, each merged map saved and loaded again: for the
// AddressSanitizer tree (issue target: 0 crashes in 50 runs). Every other run merges
// while A is in use, as during a run: A's mapper runs in its own thread and a tracker
// of A flies A's path back and forth in another thread throughout the merge
// (relocalizing, tracking, proposing keyframes against the map being merged into).
// Disabled by default (a few minutes there); run it with
//   build/asan/cpp/slam/slam_test --gtest_also_run_disabled_tests \
//     --gtest_filter='MergeMaps.DISABLED_RepeatedMerges'
// (MAVCORE_MERGE_RUNS overrides the 50 runs).
TEST(MergeMaps, DISABLED_RepeatedMerges) {
  const char* env = std::getenv("MAVCORE_MERGE_RUNS");
  const int runs = env ? std::atoi(env) : 50;
  const std::string path = TempPath("repeated.mavmap");
  // A's views for the concurrent tracker: its path there and back, rendered once.
  std::vector<std::pair<cv::Mat, cv::Mat>> views;
  const std::vector<Pose> truth = TruthA();
  for (int i = 0; i < static_cast<int>(truth.size()); i += 3) {
    cv::Mat gray, depth;
    RoomA().Render(testing::TestCamera(), truth[i], &gray, &depth);
    views.emplace_back(gray, depth);
  }
  for (int i = static_cast<int>(views.size()) - 2; i > 0; --i) views.push_back(views[i]);
  int merges = 0, concurrent_merges = 0, concurrent_frames = 0, concurrent_tracked = 0;
  for (int run = 0; run < runs; ++run) {
    const bool concurrent = run % 2 == 1;
    SlamOptions options = Options();
    options.mapper.synchronous = !concurrent;
    auto a = SlamSystem::Load(SavedMap("a"), options);
    const auto b = LoadMap("b");
    std::atomic<bool> merged{false};
    std::string tracking_error;
    std::thread tracking;
    if (concurrent) {
      tracking = std::thread([&] {
        try {
          // At least one pass over the views, then on until the merge is done.
          for (size_t i = 0; !merged || i < views.size(); ++i) {
            const auto& [gray, depth] = views[i % views.size()];
            const TrackingResult r = a->Track(gray, depth, 1000.0 + i / 30.0);
            ++concurrent_frames;
            concurrent_tracked += r.state == TrackingState::kOk;
          }
        } catch (const std::exception& e) {
          tracking_error = e.what();
        }
      });
    }
    MergeReport report;
    try {
      report = a->MergeFrom(*b, MergeOptions{});
    } catch (...) {
      merged = true;
      if (tracking.joinable()) tracking.join();
      throw;
    }
    merged = true;
    if (tracking.joinable()) tracking.join();
    ASSERT_TRUE(tracking_error.empty()) << "run " << run << ": " << tracking_error;
    ASSERT_GE(report.keyframes_matched, 2) << "run " << run;
    ++merges;
    concurrent_merges += concurrent;
    a->WaitForMapper();
    a->Save(path);
    auto merged_map = SlamSystem::Load(path, Options());
    auto lock = merged_map->map()->ReadLock();
    auto a_lock = a->map()->ReadLock();
    ASSERT_EQ(merged_map->map()->keyframes.size(), a->map()->keyframes.size()) << "run " << run;
    ASSERT_EQ(merged_map->map()->points.size(), a->map()->points.size()) << "run " << run;
  }
  std::printf("%d merges (%d while A tracked %d frames, %d of them tracked)\n", merges,
              concurrent_merges, concurrent_frames, concurrent_tracked);
  EXPECT_EQ(merges, runs);
  std::filesystem::remove(path);
}

TEST(MergeMaps, RejectsMergingAMapWithItself) {
  auto a = LoadMap("a");
  EXPECT_THROW(a->MergeFrom(*a, MergeOptions{}), std::invalid_argument);
}

}  // namespace
}  // namespace mavcore::slam
