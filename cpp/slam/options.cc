#include "slam/options.h"

#include "common/check.h"

namespace mavcore::slam {

const char* DepthModeName(DepthMode mode) {
  switch (mode) {
    case DepthMode::kMono:
      return "mono";
    case DepthMode::kDepthFirstFrame:
      return "depth-first-frame";
    case DepthMode::kDepthEveryFrame:
      return "depth-every-frame";
    case DepthMode::kRgbd:
      return "rgbd";
  }
  return "unknown";
}

DepthMode ParseDepthMode(const std::string& name) {
  for (DepthMode m : {DepthMode::kMono, DepthMode::kDepthFirstFrame, DepthMode::kDepthEveryFrame,
                      DepthMode::kRgbd}) {
    if (name == DepthModeName(m)) return m;
  }
  MAVCORE_CHECK(false, "unknown SLAM mode '"
                           << name
                           << "': choose mono, depth-first-frame, depth-every-frame or rgbd");
  return DepthMode::kRgbd;
}

}  // namespace mavcore::slam
