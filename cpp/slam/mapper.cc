#include "slam/mapper.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>
#include <sstream>

#include "common/check.h"
#include "common/timing.h"
#include "slam/bundle_adjustment.h"
#include "slam/epipolar.h"
#include "slam/point_culling.h"
#include "slam/scale.h"

namespace mavcore::slam {

namespace {

double LevelSigma(int level) { return static_cast<double>(1 << level); }

// Occupancy grid of already mapped image positions, so that new points keep a
// minimum separation from existing ones.
class Occupancy {
 public:
  Occupancy(int width, int height, double cell)
      : cell_(cell),
        cols_(static_cast<int>(width / cell) + 1),
        rows_(static_cast<int>(height / cell) + 1),
        taken_(static_cast<size_t>(cols_) * rows_, 0) {}
  bool Taken(const Eigen::Vector2d& uv) const { return taken_[Index(uv)] != 0; }
  void Take(const Eigen::Vector2d& uv) { taken_[Index(uv)] = 1; }

 private:
  size_t Index(const Eigen::Vector2d& uv) const {
    const int c = std::clamp(static_cast<int>(uv.x() / cell_), 0, cols_ - 1);
    const int r = std::clamp(static_cast<int>(uv.y() / cell_), 0, rows_ - 1);
    return static_cast<size_t>(r) * cols_ + c;
  }
  double cell_;
  int cols_, rows_;
  std::vector<char> taken_;
};

// Largest angle at the point between the rays from the keyframes observing it.
double MaxParallax(const Map& map, const MapPoint& point) {
  std::vector<Eigen::Vector3d> rays;
  for (const Observation& o : point.observations) {
    auto it = map.keyframes.find(o.keyframe);
    if (it != map.keyframes.end())
      rays.push_back((point.position - it->second.T_world_cam.translation()).normalized());
  }
  double min_cos = 1.0;
  for (size_t i = 0; i < rays.size(); ++i) {
    for (size_t j = i + 1; j < rays.size(); ++j) min_cos = std::min(min_cos, rays[i].dot(rays[j]));
  }
  return std::acos(std::clamp(min_cos, -1.0, 1.0));
}

struct KeyFrameView {
  int id = -1;
  std::shared_ptr<const Frame> frame;
  Intrinsics K;
  Pose T_world_cam;
  double mean_depth = 1.0;
};

}  // namespace

Mapper::Mapper(std::shared_ptr<Map> map, const SlamOptions& options)
    : map_(std::move(map)), options_(options), relocalizer_(options.relocalizer) {
  MAVCORE_CHECK(map_ != nullptr, "mapper needs a map");
  if (!options_.mapper.synchronous) thread_ = std::thread([this] { Run(); });
}

Mapper::~Mapper() {
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    stop_ = true;
  }
  // A BA held at the test gate must finish for the thread to stop.
  if (options_.mapper.debug_ba_gate) options_.mapper.debug_ba_gate->Open();
  queue_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void Mapper::Submit(KeyFrameCandidate keyframe) {
  if (options_.mapper.synchronous) {
    ThrowIfFailed();
    if (!ProcessOrFail(std::move(keyframe))) ThrowIfFailed();
    return;
  }
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    if (!failure_.empty()) return;  // the caller's next Track or WaitIdle reports it
    queue_.push_back(std::move(keyframe));
    if (options_.mapper.debug_ba_gate) options_.mapper.debug_ba_gate->Busy();
  }
  queue_cv_.notify_one();
}

void Mapper::WaitIdle() {
  {
    std::unique_lock<std::mutex> lock(queue_mutex_);
    idle_cv_.wait(lock, [this] { return queue_.empty() && busy_ == 0; });
  }
  ThrowIfFailed();
}

bool Mapper::Failed() const {
  std::lock_guard<std::mutex> lock(queue_mutex_);
  return !failure_.empty();
}

void Mapper::ThrowIfFailed() const {
  std::lock_guard<std::mutex> lock(queue_mutex_);
  if (!failure_.empty()) throw MapperError(failure_);
}

bool Mapper::ProcessOrFail(KeyFrameCandidate keyframe) {
  int number;
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    number = keyframes_started_++;
  }
  const double timestamp = keyframe.frame ? keyframe.frame->timestamp : 0.0;
  std::string what;
  try {
    MAVCORE_CHECK(number != options_.mapper.debug_fail_at_keyframe,
                  "test hook debug_fail_at_keyframe=" << number);
    Process(std::move(keyframe));
    return true;
  } catch (const std::exception& e) {
    what = e.what();
  } catch (...) {
    what = "unknown exception";
  }
  std::ostringstream os;
  os << "the SLAM mapper failed on keyframe candidate " << number << " (frame at t=" << timestamp
     << " s): " << what << "; the SLAM system is unusable, start a new one (its map is still "
     << "readable)";
  std::lock_guard<std::mutex> lock(queue_mutex_);
  failure_ = os.str();
  queue_.clear();
  return false;
}

bool Mapper::KeyFrameWaiting() const {
  std::lock_guard<std::mutex> lock(queue_mutex_);
  return !queue_.empty();
}

int Mapper::Pending() const {
  std::lock_guard<std::mutex> lock(queue_mutex_);
  return static_cast<int>(queue_.size()) + busy_;
}

MapperStats Mapper::Stats() const {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  return stats_;
}

void Mapper::Run() {
  for (;;) {
    KeyFrameCandidate keyframe;
    {
      std::unique_lock<std::mutex> lock(queue_mutex_);
      if (queue_.empty() && options_.mapper.debug_ba_gate) options_.mapper.debug_ba_gate->Idle();
      queue_cv_.wait(lock, [this] { return stop_ || !queue_.empty(); });
      if (stop_) return;
      keyframe = std::move(queue_.front());
      queue_.pop_front();
      ++busy_;
    }
    // Nothing escapes the thread (that would std::terminate the process): a
    // failure is kept and reported to the callers (ThrowIfFailed).
    ProcessOrFail(std::move(keyframe));
    {
      std::lock_guard<std::mutex> lock(queue_mutex_);
      --busy_;
    }
    idle_cv_.notify_all();
  }
}

int Mapper::InitializeFromDepth(KeyFrameCandidate keyframe) {
  MAVCORE_CHECK(keyframe.frame && keyframe.frame->HasDepth(),
                "depth initialization needs a depth image");
  std::lock_guard<std::mutex> process(process_mutex_);
  const int id = InsertKeyFrame(keyframe);
  AddPoints(id, true);
  int points = 0;
  {
    auto lock = map_->ReadLock();
    points = static_cast<int>(map_->points.size());
  }
  if (points < options_.tracker.min_inliers) {
    auto lock = map_->WriteLock();
    map_->RemoveKeyFrame(id);
    MAVCORE_CHECK(false,
                  "depth initialization found only " << points << " corners with valid depth");
  }
  DescribeKeyFrame(id);
  return id;
}

void Mapper::InitializeFromTwoViews(KeyFrameCandidate first, KeyFrameCandidate second,
                                    const std::vector<PointSeed>& seeds) {
  std::lock_guard<std::mutex> process(process_mutex_);
  const int a = InsertKeyFrame(first);
  const int b = InsertKeyFrame(second);
  {
    auto lock = map_->WriteLock();
    for (const PointSeed& seed : seeds) {
      MapPoint p;
      p.id = map_->next_point_id++;
      p.position = seed.position;
      p.source_keyframe = a;
      p.source_level = seed.first.level;
      p.source_uv = seed.first.uv;
      Observation o1 = seed.first, o2 = seed.second;
      o1.keyframe = a;
      o2.keyframe = b;
      p.observations = {o1, o2};
      map_->points.emplace(p.id, std::move(p));
    }
    ++map_->version;
  }
  BundleAdjust({a, b}, options_.mapper.global_ba_iterations, true);
  AddPoints(b, false);
  DescribeKeyFrame(a);
  DescribeKeyFrame(b);
}

void Mapper::Process(KeyFrameCandidate keyframe) {
  std::lock_guard<std::mutex> process(process_mutex_);
  const int id = InsertKeyFrame(keyframe);
  if (options_.mode == DepthMode::kDepthEveryFrame) CorrectScale(id, keyframe);
  AddPoints(id, keyframe.use_depth_for_points);
  DescribeKeyFrame(id);
  // The keyframe and its points are in the map: the trackers can use them now. BA
  // only refines, so it yields to the next waiting keyframe (stops early; the global
  // BA waits for an empty queue). Otherwise a slow BA (a loaded machine) holds the
  // mapper while the trackers, unable to add keyframes, leave the mapped region.
  const std::vector<int> window = NewestKeyFrames(options_.mapper.local_ba_keyframes);
  BundleAdjust(window, options_.mapper.local_ba_iterations, false);
  ++keyframes_since_global_ba_;
  if (options_.mapper.global_ba_interval > 0 &&
      keyframes_since_global_ba_ >= options_.mapper.global_ba_interval && !KeyFrameWaiting()) {
    keyframes_since_global_ba_ = 0;
    std::vector<int> all;
    {
      auto lock = map_->ReadLock();
      for (const auto& [kid, kf] : map_->keyframes) all.push_back(kid);
    }
    BundleAdjust(all, options_.mapper.global_ba_iterations, true);
  }
  CullKeyFrames(window);
  std::lock_guard<std::mutex> lock(stats_mutex_);
  ++stats_.keyframes_processed;
}

int Mapper::InsertKeyFrame(const KeyFrameCandidate& candidate) {
  MAVCORE_CHECK(candidate.frame != nullptr, "keyframe without a frame");
  auto lock = map_->WriteLock();
  KeyFrame kf;
  kf.id = map_->next_keyframe_id++;
  kf.tracker = candidate.tracker;
  kf.frame = candidate.frame;
  kf.camera = candidate.camera;
  kf.T_world_cam = candidate.T_world_cam;
  // The candidate may have waited in the queue while a BA moved the map it was
  // tracked against: re-anchor it to its reference keyframe's current pose.
  if (candidate.reference_keyframe >= 0) {
    auto ref = map_->keyframes.find(candidate.reference_keyframe);
    if (ref != map_->keyframes.end()) {
      kf.T_world_cam = MoveWithReference(kf.T_world_cam, candidate.reference_T_world_kf,
                                         ref->second.T_world_cam);
    }
  }
  double depth_sum = 0.0;
  int depth_count = 0;
  const Pose T_cw = kf.T_world_cam.inverse();
  for (const auto& [point_id, obs] : candidate.matches) {
    auto it = map_->points.find(point_id);
    if (it == map_->points.end()) continue;  // culled since the tracker matched it
    Observation o = obs;
    o.keyframe = kf.id;
    it->second.observations.push_back(o);
    const double z = (T_cw * it->second.position).z();
    if (z > 0) {
      depth_sum += z;
      ++depth_count;
    }
  }
  if (depth_count > 0) kf.mean_depth = depth_sum / depth_count;
  const int id = kf.id;
  map_->keyframes.emplace(id, std::move(kf));
  ++map_->version;
  return id;
}

void Mapper::AddPoints(int keyframe_id, bool use_depth) {
  const MapperOptions& mo = options_.mapper;
  KeyFrameView self;
  KeyFrameView neighbour;
  std::vector<Eigen::Vector2d> mapped;
  {
    auto lock = map_->ReadLock();
    const KeyFrame& kf = map_->keyframes.at(keyframe_id);
    self = {kf.id, kf.frame, kf.camera, kf.T_world_cam, kf.mean_depth};
    const Pose T_cw = kf.T_world_cam.inverse();
    for (const auto& [pid, p] : map_->points) {
      const Eigen::Vector3d pc = T_cw * p.position;
      if (pc.z() <= 0) continue;
      const Eigen::Vector2d uv = kf.camera.Project(pc);
      if (kf.camera.InImage(uv, 0)) mapped.push_back(uv);
    }
    // The closest other keyframe is the epipolar search partner.
    double best = 1e300;
    for (const auto& [kid, other] : map_->keyframes) {
      if (kid == keyframe_id) continue;
      const double d = (other.T_world_cam.translation() - kf.T_world_cam.translation()).norm();
      if (d < best) {
        best = d;
        neighbour = {other.id, other.frame, other.camera, other.T_world_cam, other.mean_depth};
      }
    }
  }

  const Frame& frame = *self.frame;
  Occupancy occupancy(frame.Width(), frame.Height(), mo.min_point_separation);
  for (const Eigen::Vector2d& uv : mapped) occupancy.Take(uv);

  const bool can_triangulate = neighbour.frame != nullptr;
  const Pose T_nb_self =
      can_triangulate ? neighbour.T_world_cam.inverse() * self.T_world_cam : Pose::Identity();
  const double baseline = T_nb_self.translation().norm();
  const bool enough_baseline = can_triangulate && baseline > 0.02 * self.mean_depth;
  EpipolarOptions epipolar;
  epipolar.max_zmssd_per_pixel = options_.tracker.max_zmssd_per_pixel;

  std::vector<MapPoint> created;
  int from_depth = 0, triangulated = 0;
  // The first keyframe is the whole initial map: it gets a larger share.
  const int max_points = neighbour.frame == nullptr ? 3 * mo.max_new_points : mo.max_new_points;
  const int num_levels = static_cast<int>(frame.levels.size());
  // Coarse levels first: their corners are the most repeatable (thesis 3.1.2).
  for (int level = num_levels - 1; level >= mo.map_min_level; --level) {
    const Level& lv = frame.levels[level];
    for (const cv::Point2f& c : lv.corners) {
      if (static_cast<int>(created.size()) >= max_points) break;
      const Eigen::Vector2d uv0 = LevelToZero(Eigen::Vector2d(c.x, c.y), level);
      if (occupancy.Taken(uv0)) continue;
      MapPoint p;
      p.source_level = level;
      p.source_uv = uv0;
      Observation obs{keyframe_id, level, uv0, 0.0};
      const float z = frame.DepthAt(uv0.x(), uv0.y());
      const bool depth_ok = z >= mo.min_depth && z <= mo.max_depth;
      if (depth_ok) obs.depth = z;
      if (use_depth && depth_ok) {
        p.position = self.T_world_cam * self.K.Backproject(uv0, z);
        p.from_depth = true;
        ++from_depth;
      } else if (enough_baseline) {
        // Epipolar search in the neighbour keyframe.
        const EpipolarMatchResult m =
            EpipolarMatch(EpipolarView{self.frame.get(), self.K, self.T_world_cam},
                          EpipolarView{neighbour.frame.get(), neighbour.K, neighbour.T_world_cam},
                          level, Eigen::Vector2d(c.x, c.y), self.mean_depth, epipolar);
        if (!m.found) continue;
        p.position = m.position;
        p.observations.push_back(
            Observation{neighbour.id, level, m.target_uv,
                        neighbour.frame->DepthAt(m.target_uv.x(), m.target_uv.y())});
        ++triangulated;
      } else {
        continue;
      }
      p.source_keyframe = keyframe_id;
      p.observations.insert(p.observations.begin(), obs);
      occupancy.Take(uv0);
      created.push_back(std::move(p));
    }
  }

  {
    auto lock = map_->WriteLock();
    if (map_->keyframes.count(keyframe_id) == 0) return;
    for (MapPoint& p : created) {
      // The neighbour may have been culled meanwhile (only the mapper culls, so
      // this is defensive): keep observations of existing keyframes only.
      auto& obs = p.observations;
      obs.erase(std::remove_if(obs.begin(), obs.end(),
                               [this](const Observation& o) {
                                 return map_->keyframes.count(o.keyframe) == 0;
                               }),
                obs.end());
      p.id = map_->next_point_id++;
      map_->points.emplace(p.id, std::move(p));
    }
    // Mean depth of the keyframe's points, for later searches and keyframe selection.
    KeyFrame& kf = map_->keyframes.at(keyframe_id);
    const Pose T_cw = kf.T_world_cam.inverse();
    double sum = 0.0;
    int count = 0;
    for (const auto& [pid, p] : map_->points) {
      for (const Observation& o : p.observations) {
        if (o.keyframe != keyframe_id) continue;
        const double z = (T_cw * p.position).z();
        if (z > 0) {
          sum += z;
          ++count;
        }
      }
    }
    if (count > 0) kf.mean_depth = sum / count;
    ++map_->version;
  }
  std::lock_guard<std::mutex> lock(stats_mutex_);
  stats_.points_created_from_depth += from_depth;
  stats_.points_triangulated += triangulated;
}

void Mapper::DescribeKeyFrame(int keyframe_id) {
  if (!options_.relocalizer.enabled) return;
  std::shared_ptr<const Frame> frame;
  Intrinsics camera;
  std::vector<ObservedPoint> points;
  {
    auto lock = map_->ReadLock();
    auto it = map_->keyframes.find(keyframe_id);
    if (it == map_->keyframes.end()) return;
    frame = it->second.frame;
    camera = it->second.camera;
    points = Relocalizer::ObservedPoints(*map_, keyframe_id);
  }
  std::shared_ptr<const KeyFrameSignature> signature =
      relocalizer_.Describe(*frame, camera, points);
  auto lock = map_->WriteLock();
  auto it = map_->keyframes.find(keyframe_id);
  if (it != map_->keyframes.end()) it->second.signature = std::move(signature);
}

void Mapper::CorrectScale(int keyframe_id, const KeyFrameCandidate& keyframe) {
  // Thesis 3.2: the scale between the visual map and the depth image, (3.7)-(3.9)
  // with Algorithm 1's rejection, re-estimated at each keyframe; a significant
  // deviation from 1 rescales the local map to metric before bundle adjustment.
  const std::vector<int> window = NewestKeyFrames(options_.mapper.local_ba_keyframes);
  if (window.size() < 3) return;
  std::vector<double> visual, metric;
  {
    auto lock = map_->ReadLock();
    const KeyFrame& kf = map_->keyframes.at(keyframe_id);
    const Pose T_cw = kf.T_world_cam.inverse();
    for (const auto& [point_id, obs] : keyframe.matches) {
      auto it = map_->points.find(point_id);
      if (obs.depth <= 0 || it == map_->points.end()) continue;
      visual.push_back((T_cw * it->second.position).norm());              // (3.7)
      metric.push_back(kf.camera.Backproject(obs.uv, obs.depth).norm());  // (3.8)
    }
  }
  if (visual.size() < 20) return;
  const ScaleEstimate s = EstimateScale(visual, metric);
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.last_scale = s.scale;
  }
  if (s.num_kept < 15) return;
  const double standard_error = s.sigma / std::sqrt(static_cast<double>(s.num_kept));
  if (std::abs(s.scale - 1.0) < std::max(3.0 * standard_error, 1e-3)) return;
  // Scaling about the oldest window keyframe's centre leaves its view unchanged;
  // points also seen by older keyframes stay where those fixed views put them.
  const std::set<int> in_window(window.begin(), window.end());
  auto lock = map_->WriteLock();
  auto anchor = map_->keyframes.find(window.back());
  if (anchor == map_->keyframes.end()) return;
  const Eigen::Vector3d centre = anchor->second.T_world_cam.translation();
  for (int kid : window) {
    auto it = map_->keyframes.find(kid);
    if (kid == window.back() || it == map_->keyframes.end()) continue;
    Pose& T = it->second.T_world_cam;
    T.translation() = centre + (T.translation() - centre) / s.scale;
  }
  for (auto& [pid, p] : map_->points) {
    const bool local =
        std::all_of(p.observations.begin(), p.observations.end(),
                    [&](const Observation& o) { return in_window.count(o.keyframe) > 0; });
    if (local) p.position = centre + (p.position - centre) / s.scale;
  }
  ++map_->version;
  std::lock_guard<std::mutex> stats_lock(stats_mutex_);
  ++stats_.scale_corrections;
}

void Mapper::AdjustKeyFrames(const std::vector<int>& keyframes, int iterations,
                             int max_fixed_keyframes) {
  std::lock_guard<std::mutex> process(process_mutex_);
  BundleAdjust(keyframes, iterations, false, max_fixed_keyframes);
}

std::vector<int> Mapper::NewestKeyFrames(int count) const {
  std::vector<int> ids;
  auto lock = map_->ReadLock();
  for (auto it = map_->keyframes.rbegin();
       it != map_->keyframes.rend() && static_cast<int>(ids.size()) < count; ++it) {
    ids.push_back(it->first);
  }
  return ids;
}

void Mapper::BundleAdjust(const std::vector<int>& keyframes, int iterations, bool global,
                          int max_fixed_keyframes) {
  if (keyframes.empty()) return;
  const auto start = std::chrono::steady_clock::now();
  // Depth residuals re-anchor the map's scale at every keyframe in depth-every-frame
  // and rgbd modes; depth-first-frame refines by reprojection only (monocular BA).
  const bool use_depth =
      options_.mode == DepthMode::kRgbd || options_.mode == DepthMode::kDepthEveryFrame;
  BaProblem problem;
  std::vector<int> observation_point;  // point id per BA observation
  std::vector<int> observation_keyframe;
  {
    auto lock = map_->ReadLock();
    const std::set<int> window(keyframes.begin(), keyframes.end());
    auto in_window = [&window](const MapPoint& p) {
      return std::any_of(p.observations.begin(), p.observations.end(),
                         [&window](const Observation& o) { return window.count(o.keyframe) > 0; });
    };
    // The fixed keyframes that take part (all without a limit).
    std::set<int> fixed_used;
    if (max_fixed_keyframes > 0) {
      std::map<int, int> shared;  // fixed keyframe -> window points it observes
      for (const auto& [pid, p] : map_->points) {
        if (!in_window(p)) continue;
        for (const Observation& o : p.observations)
          if (window.count(o.keyframe) == 0) ++shared[o.keyframe];
      }
      std::vector<std::pair<int, int>> ranked;  // (-shared, keyframe): most first
      for (const auto& [kid, n] : shared) ranked.emplace_back(-n, kid);
      std::sort(ranked.begin(), ranked.end());
      if (static_cast<int>(ranked.size()) > max_fixed_keyframes) ranked.resize(max_fixed_keyframes);
      for (const auto& [n, kid] : ranked) fixed_used.insert(kid);
    }
    auto takes_part = [&](int kid) {
      return window.count(kid) > 0 || max_fixed_keyframes <= 0 || fixed_used.count(kid) > 0;
    };
    for (const auto& [pid, p] : map_->points) {
      if (!in_window(p)) continue;
      // Without depth residuals a point seen from (nearly) one place has no depth
      // information: BA would slide it along its rays at will and, keyframe after
      // keyframe, drift the map's scale (a hovering vehicle in depth-first-frame).
      // Such points keep their depth (first-frame depth or triangulation) fixed.
      problem.points[pid] =
          BaPoint{p.position, !use_depth && MaxParallax(*map_, p) < kMinParallaxRad};
      for (const Observation& o : p.observations) {
        if (!takes_part(o.keyframe)) continue;
        auto kit = map_->keyframes.find(o.keyframe);
        if (kit == map_->keyframes.end()) continue;
        if (problem.cameras.count(o.keyframe) == 0) {
          problem.cameras[o.keyframe] =
              BaCamera{kit->second.T_world_cam, kit->second.camera, window.count(o.keyframe) == 0};
        }
        const double z = o.depth;
        const double sz = options_.tracker.depth_sigma_a + options_.tracker.depth_sigma_b * z * z;
        problem.observations.push_back(
            BaObservation{o.keyframe, pid, o.uv, LevelSigma(o.level), z, z > 0 ? sz : 0.0});
        observation_point.push_back(pid);
        observation_keyframe.push_back(o.keyframe);
      }
    }
    // Gauge: the first keyframe is fixed. Without depth residuals reprojection errors
    // leave the scale free too, so the second keyframe is fixed as well (its
    // position carries the scale: from depth, or the arbitrary monocular one).
    const int gauge_keyframes = use_depth ? 1 : 2;
    int fixed_gauge = 0;
    for (const auto& [kid, kf] : map_->keyframes) {
      if (fixed_gauge >= gauge_keyframes) break;
      auto it = problem.cameras.find(kid);
      if (it != problem.cameras.end()) it->second.fixed = true;
      ++fixed_gauge;
    }
    bool any_fixed = false;
    for (const auto& [kid, cam] : problem.cameras) any_fixed |= cam.fixed;
    if (!any_fixed && !problem.cameras.empty()) problem.cameras.begin()->second.fixed = true;
  }
  if (problem.observations.empty()) return;

  BaOptions ba;
  ba.max_iterations = iterations;
  ba.huber_sigmas = options_.mapper.huber_pixels;
  ba.use_depth = use_depth;
  ba.should_stop = [this] { return KeyFrameWaiting(); };
  // Only the mapper thread waits at the gate (the caller's synchronous BAs never).
  if (options_.mapper.debug_ba_gate && std::this_thread::get_id() == thread_.get_id()) {
    ba.on_iteration = [gate = options_.mapper.debug_ba_gate] { gate->AtIteration(); };
  }
  // With depth every keyframe's points are metric when inserted and BA only refines,
  // so it may yield at once; triangulated maps (depth-first-frame, mono) get their
  // depths from BA alone, so half of its iterations always run there.
  ba.min_iterations = use_depth ? 0 : iterations / 2;
  ba.iteration_delay_ms = options_.mapper.debug_ba_iteration_delay_ms;
  const BaSummary summary = SolveBundleAdjustment(&problem, ba);
  if (!summary.usable) return;

  std::set<int> adjusted;  // the points this BA saw (built outside the exclusive lock)
  for (const auto& [pid, bp] : problem.points) adjusted.insert(adjusted.end(), pid);
  int culled = 0;
  {
    auto lock = map_->WriteLock();
    for (const auto& [kid, cam] : problem.cameras) {
      if (cam.fixed) continue;
      auto it = map_->keyframes.find(kid);
      if (it != map_->keyframes.end()) it->second.T_world_cam = cam.T_world_cam;
    }
    for (const auto& [pid, bp] : problem.points) {
      auto it = map_->points.find(pid);
      if (it != map_->points.end()) it->second.position = bp.position;
    }
    // Drop outlier observations, then the points left without support or unreliable.
    for (size_t i = 0; i < summary.outlier.size(); ++i) {
      if (!summary.outlier[i]) continue;
      auto it = map_->points.find(observation_point[i]);
      if (it == map_->points.end()) continue;
      auto& obs = it->second.observations;
      const int kid = observation_keyframe[i];
      obs.erase(std::remove_if(obs.begin(), obs.end(),
                               [kid](const Observation& o) { return o.keyframe == kid; }),
                obs.end());
    }
    culled = static_cast<int>(CullPoints(&map_->points, adjusted).size());
    ++map_->version;
  }
  std::lock_guard<std::mutex> lock(stats_mutex_);
  stats_.points_culled += culled;
  stats_.ba_stopped_early += summary.stopped_early;
  if (global) {
    ++stats_.global_ba_runs;
    stats_.last_global_ba_ms = MillisSince(start);
  } else {
    ++stats_.local_ba_runs;
    stats_.last_local_ba_ms = MillisSince(start);
  }
}

void Mapper::CullKeyFrames(const std::vector<int>& candidates) {
  // Never the first keyframe (the gauge) nor the two newest (still being extended).
  // The redundancy count runs under the shared lock; only removal is exclusive.
  std::vector<int> redundant_keyframes;
  {
    auto lock = map_->ReadLock();
    if (map_->keyframes.size() < 4) return;
    const int first = map_->keyframes.begin()->first;
    const int newest = map_->keyframes.rbegin()->first;
    for (int kid : candidates) {
      if (kid == first || kid >= newest - 1 || map_->keyframes.count(kid) == 0) continue;
      int seen = 0, redundant = 0;
      for (const auto& [pid, p] : map_->points) {
        bool observed = false;
        for (const Observation& o : p.observations) observed |= o.keyframe == kid;
        if (!observed) continue;
        ++seen;
        if (p.observations.size() >= 4) ++redundant;  // seen by >= 3 other keyframes
      }
      if (seen > 0 && redundant >= options_.mapper.redundant_keyframe_ratio * seen) {
        redundant_keyframes.push_back(kid);
      }
    }
  }
  if (redundant_keyframes.empty()) return;
  {
    auto lock = map_->WriteLock();
    for (int kid : redundant_keyframes) map_->RemoveKeyFrame(kid);
  }
  std::lock_guard<std::mutex> stats_lock(stats_mutex_);
  stats_.keyframes_culled += static_cast<int>(redundant_keyframes.size());
}

}  // namespace mavcore::slam
