// The mapper's point culling rule (after each bundle adjustment): points left
// without support, and points the trackers rarely find where they look for them
// (PTAM's outlier rule: bad patches, occluded or wrongly triangulated points).
#pragma once

#include <map>
#include <set>
#include <vector>

#include "slam/map.h"

namespace mavcore::slam {

struct PointCullOptions {
  // A point searched at least this often by the trackers ...
  int min_searches = 20;
  // ... is culled when it was found in fewer than one of this many searches.
  int searches_per_find = 4;
};

// Removes from `points` those without observations, the triangulated ones among
// `adjusted` (the points of the bundle adjustment that just dropped outlier
// observations) left with fewer than two observations, and the unreliable ones
// (PointCullOptions). A surviving point whose patch source keyframe no longer
// observes it takes its first observation as the new source. Returns the culled
// ids, in increasing order.
std::vector<int> CullPoints(std::map<int, MapPoint>* points, const std::set<int>& adjusted,
                            const PointCullOptions& options = {});

}  // namespace mavcore::slam
