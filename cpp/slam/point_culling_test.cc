// The point culling rule on hand-made points: rarely found points and points left
// without support go, the others stay (and keep or re-take their patch source).
#include "slam/point_culling.h"

#include <gtest/gtest.h>

namespace mavcore::slam {
namespace {

MapPoint Point(int id, int keyframes, int searched, int found, bool from_depth = false) {
  MapPoint p;
  p.id = id;
  p.from_depth = from_depth;
  p.source_keyframe = 0;
  for (int k = 0; k < keyframes; ++k) {
    p.observations.push_back(Observation{k, 0, Eigen::Vector2d(10.0 + k, 20.0), 0.0});
  }
  p.times_searched = searched;
  p.times_found = found;
  return p;
}

TEST(SlamPointCulling, PointsRarelyFoundWhenSearchedAreCulled) {
  std::map<int, MapPoint> points;
  points.emplace(1, Point(1, 2, 20, 4));        // found 1 in 5 after 20 searches: culled
  points.emplace(2, Point(2, 2, 20, 5));        // exactly 1 in 4: kept
  points.emplace(3, Point(3, 2, 19, 0));        // never found, but too few searches yet: kept
  points.emplace(4, Point(4, 2, 100, 24));      // 24 in 100: culled
  points.emplace(5, Point(5, 2, 100, 90));      // reliable: kept
  points.emplace(6, Point(6, 2, 40, 9, true));  // depth points follow the same rule: culled
  const std::vector<int> culled = CullPoints(&points, {1, 2, 3, 4, 5, 6});
  EXPECT_EQ(culled, (std::vector<int>{1, 4, 6}));
  ASSERT_EQ(points.size(), 3u);
  for (int id : {2, 3, 5}) EXPECT_EQ(points.count(id), 1u) << id;
}

TEST(SlamPointCulling, PointsWithoutSupportAreCulled) {
  std::map<int, MapPoint> points;
  points.emplace(1, Point(1, 0, 0, 0, true));  // no observation left: culled
  points.emplace(2, Point(2, 1, 0, 0));        // triangulated, one view, in the BA: culled
  points.emplace(3, Point(3, 1, 0, 0));        // the same outside the BA: kept
  points.emplace(4, Point(4, 1, 0, 0, true));  // from depth, one view: kept
  points.emplace(5, Point(5, 2, 0, 0));        // triangulated, two views: kept
  const std::vector<int> culled = CullPoints(&points, {1, 2, 4, 5});
  EXPECT_EQ(culled, (std::vector<int>{1, 2}));
  EXPECT_EQ(points.size(), 3u);
  std::map<int, MapPoint> none;
  EXPECT_TRUE(CullPoints(&none, {}).empty());
  EXPECT_THROW(CullPoints(nullptr, {}), std::invalid_argument);
}

TEST(SlamPointCulling, SurvivorsLosingTheirSourceObservationTakeTheFirstOne) {
  std::map<int, MapPoint> points;
  MapPoint moved = Point(1, 0, 0, 0);
  moved.source_keyframe = 7;  // its observation in keyframe 7 was an outlier
  moved.observations = {Observation{3, 2, Eigen::Vector2d(5, 6), 0.0},
                        Observation{4, 1, Eigen::Vector2d(8, 9), 0.0}};
  points.emplace(1, moved);
  MapPoint kept = Point(2, 2, 0, 0);
  kept.source_keyframe = 1;
  kept.source_level = 3;
  kept.source_uv = Eigen::Vector2d(1, 2);
  points.emplace(2, kept);
  EXPECT_TRUE(CullPoints(&points, {1, 2}).empty());
  const MapPoint& p = points.at(1);
  EXPECT_EQ(p.source_keyframe, 3);
  EXPECT_EQ(p.source_level, 2);
  EXPECT_EQ(p.source_uv, Eigen::Vector2d(5, 6));
  const MapPoint& q = points.at(2);
  EXPECT_EQ(q.source_keyframe, 1);
  EXPECT_EQ(q.source_level, 3);
  EXPECT_EQ(q.source_uv, Eigen::Vector2d(1, 2));
}

}  // namespace
}  // namespace mavcore::slam
