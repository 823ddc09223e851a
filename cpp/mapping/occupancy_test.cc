#include "mapping/occupancy.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <stdexcept>

namespace mavcore::mapping {
namespace {

// Points on the cell centres of a wall z = 2.05 (the middle of the cell row 2.0-2.1),
// x and y in [-0.45, 0.45]: 10 x 10 cells at 10 cm.
std::vector<float> Wall() {
  std::vector<float> xyz;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j)
      xyz.insert(xyz.end(), {-0.45f + 0.1f * i, -0.45f + 0.1f * j, 2.05f});
  return xyz;
}

bool SameCells(std::vector<Eigen::Vector3d> a, std::vector<Eigen::Vector3d> b) {
  auto less = [](const Eigen::Vector3d& p, const Eigen::Vector3d& q) {
    return std::lexicographical_compare(p.data(), p.data() + 3, q.data(), q.data() + 3);
  };
  std::sort(a.begin(), a.end(), less);
  std::sort(b.begin(), b.end(), less);
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if ((a[i] - b[i]).norm() > 1e-6) return false;  // OctoMap coordinates are float
  return true;
}

TEST(MappingOccupancyMap, WallIsOccupiedRaysFreeBehindUnknown) {
  OccupancyMap map;
  const auto wall = Wall();
  map.Insert(wall.data(), wall.size() / 3, Eigen::Vector3d(0.05, 0.05, 0.05));
  const auto occupied = map.Cells(Occupancy::kOccupied);
  EXPECT_EQ(occupied.size(), 100u);
  for (const auto& c : occupied) EXPECT_NEAR(c.z(), 2.05, 1e-6);
  EXPECT_EQ(map.At({0.05, 0.05, 2.05}), Occupancy::kOccupied);
  EXPECT_EQ(map.At({0.05, 0.05, 1.0}), Occupancy::kFree);     // on the central ray
  EXPECT_EQ(map.At({0.05, 0.05, 2.5}), Occupancy::kUnknown);  // behind the wall
  EXPECT_EQ(map.At({3.0, 0.05, 1.0}), Occupancy::kUnknown);   // never seen
}

TEST(MappingOccupancyMap, AlongASegmentReportsEveryCellInOrder) {
  OccupancyMap map;
  const auto wall = Wall();
  map.Insert(wall.data(), wall.size() / 3, Eigen::Vector3d(0.05, 0.05, 0.05));
  std::vector<Eigen::Vector3d> centres;
  const auto states = map.Along({0.05, 0.05, 0.05}, {0.05, 0.05, 2.55}, &centres);
  ASSERT_EQ(states.size(), 26u);  // cells z = 0.05 ... 2.55
  ASSERT_EQ(centres.size(), states.size());
  for (size_t i = 0; i < states.size(); ++i) {
    EXPECT_NEAR(centres[i].z(), 0.05 + 0.1 * i, 1e-6);
    const Occupancy expected = i < 20    ? Occupancy::kFree
                               : i == 20 ? Occupancy::kOccupied
                                         : Occupancy::kUnknown;
    EXPECT_EQ(states[i], expected) << i;
  }
}

TEST(MappingOccupancyMap, FilesReadBackEqual) {
  OccupancyMap map;
  const auto wall = Wall();
  map.Insert(wall.data(), wall.size() / 3, Eigen::Vector3d(0.05, 0.05, 0.05));
  const auto dir = std::filesystem::temp_directory_path();
  for (const char* name : {"mavcore_occupancy_test.bt", "mavcore_occupancy_test.ot"}) {
    const std::string path = (dir / name).string();
    map.Save(path);
    const auto back = OccupancyMap::Load(path);
    EXPECT_DOUBLE_EQ(back->resolution(), 0.1);
    EXPECT_TRUE(SameCells(back->Cells(Occupancy::kOccupied), map.Cells(Occupancy::kOccupied)))
        << name;
    EXPECT_TRUE(SameCells(back->Cells(Occupancy::kFree), map.Cells(Occupancy::kFree))) << name;
    std::remove(path.c_str());
  }
}

TEST(MappingOccupancyMap, RejectsBadOptionsAndNames) {
  OccupancyOptions o;
  o.resolution = 0.0;
  EXPECT_THROW(OccupancyMap{o}, std::invalid_argument);
  o = OccupancyOptions();
  o.prob_hit = 0.3;
  EXPECT_THROW(OccupancyMap{o}, std::invalid_argument);
  OccupancyMap map;
  EXPECT_THROW(map.Save("/tmp/map.txt"), std::invalid_argument);
  // Non-finite points or origins are refused, not skipped with a warning.
  std::vector<float> wall = Wall();
  wall[4] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(map.Insert(wall.data(), wall.size() / 3, Eigen::Vector3d::Zero()),
               std::invalid_argument);
  wall = Wall();
  EXPECT_THROW(map.Insert(wall.data(), wall.size() / 3, Eigen::Vector3d(INFINITY, 0, 0)),
               std::invalid_argument);
  EXPECT_EQ(map.num_leaves(), 0u);
  EXPECT_THROW(OccupancyMap::Load("/nonexistent/map.bt"), std::runtime_error);
}

}  // namespace
}  // namespace mavcore::mapping
