#include "slam/point_culling.h"

#include <algorithm>

#include "common/check.h"

namespace mavcore::slam {

std::vector<int> CullPoints(std::map<int, MapPoint>* points, const std::set<int>& adjusted,
                            const PointCullOptions& options) {
  MAVCORE_CHECK(points != nullptr, "CullPoints needs the points");
  std::vector<int> culled;
  for (auto it = points->begin(); it != points->end();) {
    MapPoint& p = it->second;
    // Without depth, a point needs two views to stay constrained.
    const bool unsupported =
        p.observations.empty() ||
        (!p.from_depth && p.observations.size() < 2 && adjusted.count(p.id) > 0);
    const bool unreliable = p.times_searched >= options.min_searches &&
                            p.times_found * options.searches_per_find < p.times_searched;
    if (unsupported || unreliable) {
      culled.push_back(it->first);
      it = points->erase(it);
      continue;
    }
    if (std::none_of(p.observations.begin(), p.observations.end(),
                     [&p](const Observation& o) { return o.keyframe == p.source_keyframe; })) {
      const Observation& o = p.observations.front();
      p.source_keyframe = o.keyframe;
      p.source_level = o.level;
      p.source_uv = o.uv;
    }
    ++it;
  }
  return culled;
}

}  // namespace mavcore::slam
