#include "slam/map.h"

#include <algorithm>

namespace mavcore::slam {

void Map::RemoveKeyFrame(int id) {
  if (keyframes.erase(id) == 0) return;
  for (auto it = points.begin(); it != points.end();) {
    MapPoint& p = it->second;
    auto& obs = p.observations;
    obs.erase(std::remove_if(obs.begin(), obs.end(),
                             [id](const Observation& o) { return o.keyframe == id; }),
              obs.end());
    if (obs.empty()) {
      it = points.erase(it);
      continue;
    }
    if (p.source_keyframe == id) {
      // The finest remaining observation becomes the patch source.
      const Observation* best = &obs.front();
      for (const Observation& o : obs) {
        if (o.level < best->level) best = &o;
      }
      p.source_keyframe = best->keyframe;
      p.source_level = best->level;
      p.source_uv = best->uv;
    }
    ++it;
  }
  ++version;
}

}  // namespace mavcore::slam
