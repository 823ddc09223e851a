// Map files: "MAVCSLAM" magic, format version, payload size, payload, CRC-32 of
// the payload (zlib). The payload holds the metadata text, the trackers' cameras
// and states, the keyframes (level-0 image and depth; pyramids and corners are
// rebuilt deterministically on load) and the points with their observations.
#include <zlib.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include "common/atomic_file.h"
#include "slam/system.h"

namespace mavcore::slam {

namespace {

constexpr char kMagic[8] = {'M', 'A', 'V', 'C', 'S', 'L', 'A', 'M'};
// Version 2 added each tracker's keyframe_inliers (the weak-tracking yardstick);
// version 1 files still load (the yardstick is measured again on the next frame).
constexpr uint32_t kVersion = 2;
constexpr uint32_t kOldestVersion = 1;

class Writer {
 public:
  template <typename T>
  void Put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    buffer_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void PutBytes(const void* data, size_t n) { buffer_.append(static_cast<const char*>(data), n); }
  void PutString(const std::string& s) {
    Put<uint64_t>(s.size());
    PutBytes(s.data(), s.size());
  }
  void PutPose(const Pose& T) {
    const Eigen::Quaterniond q(T.linear());
    for (double v : {q.x(), q.y(), q.z(), q.w(), T.translation().x(), T.translation().y(),
                     T.translation().z()}) {
      Put(v);
    }
  }
  void PutCamera(const Intrinsics& K) {
    Put(K.fx);
    Put(K.fy);
    Put(K.cx);
    Put(K.cy);
    Put<int32_t>(K.width);
    Put<int32_t>(K.height);
  }
  void PutMat(const cv::Mat& m) {
    Put<int32_t>(m.rows);
    Put<int32_t>(m.cols);
    Put<int32_t>(m.empty() ? 0 : m.type());
    for (int r = 0; r < m.rows; ++r) PutBytes(m.ptr(r), m.cols * m.elemSize());
  }
  const std::string& buffer() const { return buffer_; }

 private:
  std::string buffer_;
};

class Reader {
 public:
  Reader(const std::string& data, std::string path) : data_(data), path_(std::move(path)) {}
  template <typename T>
  T Get() {
    T v;
    Need(sizeof(T));
    std::memcpy(&v, data_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string GetString() {
    const uint64_t n = Get<uint64_t>();
    Need(n);
    std::string s = data_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  Pose GetPose() {
    double v[7];
    for (double& x : v) x = Get<double>();
    Pose T = Pose::Identity();
    const Eigen::Quaterniond q(v[3], v[0], v[1], v[2]);
    Check(std::abs(q.norm() - 1.0) < 1e-6, "bad rotation in pose");
    T.linear() = q.normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(v[4], v[5], v[6]);
    return T;
  }
  Intrinsics GetCamera() {
    Intrinsics K;
    K.fx = Get<double>();
    K.fy = Get<double>();
    K.cx = Get<double>();
    K.cy = Get<double>();
    K.width = Get<int32_t>();
    K.height = Get<int32_t>();
    Check(K.fx > 0 && K.fy > 0 && K.width > 0 && K.height > 0, "bad camera intrinsics");
    return K;
  }
  cv::Mat GetMat() {
    const int rows = Get<int32_t>(), cols = Get<int32_t>(), type = Get<int32_t>();
    if (rows == 0 || cols == 0) return cv::Mat();
    Check(rows > 0 && cols > 0 && rows < 100000 && cols < 100000 &&
              (type == CV_8UC1 || type == CV_32FC1),
          "bad image header");
    cv::Mat m(rows, cols, type);
    const size_t n = static_cast<size_t>(cols) * m.elemSize();
    for (int r = 0; r < rows; ++r) {
      Need(n);
      std::memcpy(m.ptr(r), data_.data() + pos_, n);
      pos_ += n;
    }
    return m;
  }
  void Check(bool ok, const std::string& what) const {
    if (!ok) throw std::runtime_error(path_ + ": corrupt map file (" + what + ")");
  }
  bool AtEnd() const { return pos_ == data_.size(); }

 private:
  void Need(size_t n) const {
    // n comes from the file: compare without pos_ + n, which a huge n wraps around.
    if (n > data_.size() - pos_) throw std::runtime_error(path_ + ": truncated map file");
  }
  const std::string& data_;
  std::string path_;
  size_t pos_ = 0;
};

// Reads the file and returns the verified payload.
std::string ReadPayload(const std::string& path, uint32_t* version_out = nullptr) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open map file");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string file = ss.str();
  const size_t header = sizeof(kMagic) + sizeof(uint32_t) + sizeof(uint64_t);
  if (file.size() < header || std::memcmp(file.data(), kMagic, sizeof(kMagic)) != 0) {
    throw std::runtime_error(path + ": not a mavcore map file");
  }
  uint32_t version;
  uint64_t size;
  std::memcpy(&version, file.data() + sizeof(kMagic), sizeof(version));
  std::memcpy(&size, file.data() + sizeof(kMagic) + sizeof(version), sizeof(size));
  if (version < kOldestVersion || version > kVersion) {
    throw std::runtime_error(path + ": map file format version " + std::to_string(version) +
                             " is not supported (this build reads versions " +
                             std::to_string(kOldestVersion) + "-" + std::to_string(kVersion) + ")");
  }
  if (version_out != nullptr) *version_out = version;
  if (file.size() < header + size + sizeof(uint32_t))
    throw std::runtime_error(path + ": truncated map file");
  if (file.size() > header + size + sizeof(uint32_t)) {
    throw std::runtime_error(path + ": corrupt map file (trailing bytes)");
  }
  std::string payload = file.substr(header, size);
  uint32_t stored;
  std::memcpy(&stored, file.data() + header + size, sizeof(stored));
  const uint32_t crc = static_cast<uint32_t>(
      crc32(0L, reinterpret_cast<const Bytef*>(payload.data()), static_cast<uInt>(payload.size())));
  if (crc != stored) throw std::runtime_error(path + ": corrupt map file (checksum mismatch)");
  return payload;
}

}  // namespace

void SlamSystem::Save(const std::string& path, const std::string& metadata) {
  mapper_->WaitIdle();
  // The trackers pause while their states are saved (Track may run in other threads).
  std::vector<std::unique_lock<std::mutex>> paused;
  for (std::mutex& m : tracker_mutexes_) paused.emplace_back(m);
  // The saved tracker poses must refer to the map as saved (the loaded trackers
  // have no reference keyframe to follow).
  for (auto& t : trackers_) t->Reanchor();
  Writer w;
  w.PutString(metadata);
  w.Put<int32_t>(static_cast<int32_t>(options_.mode));
  w.Put<int32_t>(mapper_->KeyFramesSinceGlobalBa());
  w.Put<int32_t>(NumTrackers());
  for (const auto& t : trackers_) {
    w.PutCamera(t->camera());
    const TrackerState& s = t->State();
    w.Put<int32_t>(static_cast<int32_t>(s.state));
    w.PutPose(s.T_world_cam);
    for (int i = 0; i < 6; ++i) w.Put(s.velocity(i));
    w.Put(s.last_timestamp);
    w.Put<uint8_t>(s.has_last);
    w.Put(s.sigma_translation);
    w.Put(s.sigma_rotation);
    w.Put<int32_t>(s.frames_since_keyframe);
    w.Put<int32_t>(s.keyframe_inliers);
  }
  {
    auto lock = map_->ReadLock();
    w.Put<int32_t>(map_->next_keyframe_id);
    w.Put<int32_t>(map_->next_point_id);
    w.Put<uint64_t>(map_->keyframes.size());
    for (const auto& [id, kf] : map_->keyframes) {
      w.Put<int32_t>(kf.id);
      w.Put<int32_t>(kf.tracker);
      w.PutCamera(kf.camera);
      w.PutPose(kf.T_world_cam);
      w.Put(kf.mean_depth);
      w.Put(kf.frame->timestamp);
      w.PutMat(kf.frame->levels[0].image);
      w.PutMat(kf.frame->depth);
    }
    w.Put<uint64_t>(map_->points.size());
    for (const auto& [id, p] : map_->points) {
      w.Put<int32_t>(p.id);
      for (int i = 0; i < 3; ++i) w.Put(p.position(i));
      w.Put<int32_t>(p.source_keyframe);
      w.Put<int32_t>(p.source_level);
      w.Put(p.source_uv.x());
      w.Put(p.source_uv.y());
      w.Put<uint8_t>(p.from_depth);
      w.Put<int32_t>(p.times_searched);
      w.Put<int32_t>(p.times_found);
      w.Put<uint64_t>(p.observations.size());
      for (const Observation& o : p.observations) {
        w.Put<int32_t>(o.keyframe);
        w.Put<int32_t>(o.level);
        w.Put(o.uv.x());
        w.Put(o.uv.y());
        w.Put(o.depth);
      }
    }
  }
  const std::string& payload = w.buffer();
  const uint32_t crc = static_cast<uint32_t>(
      crc32(0L, reinterpret_cast<const Bytef*>(payload.data()), static_cast<uInt>(payload.size())));
  std::string file;
  file.reserve(sizeof(kMagic) + sizeof(kVersion) + sizeof(uint64_t) + payload.size() + sizeof(crc));
  const uint64_t size = payload.size();
  file.append(kMagic, sizeof(kMagic));
  file.append(reinterpret_cast<const char*>(&kVersion), sizeof(kVersion));
  file.append(reinterpret_cast<const char*>(&size), sizeof(size));
  file.append(payload);
  file.append(reinterpret_cast<const char*>(&crc), sizeof(crc));
  // Readers (and a process killed meanwhile) see the old file or the complete new one.
  WriteFileAtomically(path, file);
}

std::string SlamSystem::ReadMetadata(const std::string& path) {
  const std::string payload = ReadPayload(path);
  Reader r(payload, path);
  return r.GetString();
}

std::unique_ptr<SlamSystem> SlamSystem::Load(const std::string& path, const SlamOptions& options) {
  uint32_t version = 0;
  const std::string payload = ReadPayload(path, &version);
  Reader r(payload, path);
  r.GetString();  // metadata
  const int mode = r.Get<int32_t>();
  r.Check(mode == static_cast<int>(options.mode),
          std::string("map was built in mode ") + DepthModeName(static_cast<DepthMode>(mode)) +
              ", options ask for " + DepthModeName(options.mode));
  const int since_global = r.Get<int32_t>();
  const int num_trackers = r.Get<int32_t>();
  r.Check(num_trackers >= 1 && num_trackers < 1000, "bad tracker count");
  std::vector<Intrinsics> cameras;
  std::vector<TrackerState> states;
  for (int i = 0; i < num_trackers; ++i) {
    cameras.push_back(r.GetCamera());
    TrackerState s;
    const int state = r.Get<int32_t>();
    r.Check(state >= 0 && state <= static_cast<int>(TrackingState::kLost), "bad tracking state");
    s.state = static_cast<TrackingState>(state);
    s.T_world_cam = r.GetPose();
    for (int k = 0; k < 6; ++k) s.velocity(k) = r.Get<double>();
    s.last_timestamp = r.Get<double>();
    s.has_last = r.Get<uint8_t>() != 0;
    s.sigma_translation = r.Get<double>();
    s.sigma_rotation = r.Get<double>();
    s.frames_since_keyframe = r.Get<int32_t>();
    if (version >= 2) {
      s.keyframe_inliers = r.Get<int32_t>();
      r.Check(s.keyframe_inliers >= 0, "bad tracker keyframe inliers");
    }
    // A tracker saved mid-initialization restarts its initialization.
    if (s.state == TrackingState::kInitializing) s.state = TrackingState::kNotInitialized;
    states.push_back(s);
  }
  auto system = std::make_unique<SlamSystem>(cameras[0], options);
  for (int i = 1; i < num_trackers; ++i) system->AddTracker(cameras[i]);
  for (int i = 0; i < num_trackers; ++i) system->trackers_[i]->RestoreState(states[i]);
  system->mapper_->RestoreKeyFramesSinceGlobalBa(since_global);

  Map& map = *system->map_;
  auto lock = map.WriteLock();
  map.next_keyframe_id = r.Get<int32_t>();
  map.next_point_id = r.Get<int32_t>();
  const uint64_t num_keyframes = r.Get<uint64_t>();
  r.Check(num_keyframes < 1000000, "bad keyframe count");
  for (uint64_t i = 0; i < num_keyframes; ++i) {
    KeyFrame kf;
    kf.id = r.Get<int32_t>();
    kf.tracker = r.Get<int32_t>();
    kf.camera = r.GetCamera();
    kf.T_world_cam = r.GetPose();
    kf.mean_depth = r.Get<double>();
    const double timestamp = r.Get<double>();
    const cv::Mat image = r.GetMat();
    const cv::Mat depth = r.GetMat();
    r.Check(!image.empty() && image.type() == CV_8UC1, "keyframe without image");
    r.Check(kf.id >= 0 && kf.id < map.next_keyframe_id, "keyframe id out of range");
    kf.frame =
        std::make_shared<Frame>(Frame::Create(image, depth, timestamp, options.tracker.corners));
    map.keyframes.emplace(kf.id, std::move(kf));
  }
  const uint64_t num_points = r.Get<uint64_t>();
  r.Check(num_points < 100000000, "bad point count");
  for (uint64_t i = 0; i < num_points; ++i) {
    MapPoint p;
    p.id = r.Get<int32_t>();
    for (int k = 0; k < 3; ++k) p.position(k) = r.Get<double>();
    p.source_keyframe = r.Get<int32_t>();
    p.source_level = r.Get<int32_t>();
    p.source_uv.x() = r.Get<double>();
    p.source_uv.y() = r.Get<double>();
    p.from_depth = r.Get<uint8_t>() != 0;
    p.times_searched = r.Get<int32_t>();
    p.times_found = r.Get<int32_t>();
    const uint64_t n = r.Get<uint64_t>();
    r.Check(n < 100000, "bad observation count");
    for (uint64_t k = 0; k < n; ++k) {
      Observation o;
      o.keyframe = r.Get<int32_t>();
      o.level = r.Get<int32_t>();
      o.uv.x() = r.Get<double>();
      o.uv.y() = r.Get<double>();
      o.depth = r.Get<double>();
      r.Check(map.keyframes.count(o.keyframe) > 0, "observation of a missing keyframe");
      p.observations.push_back(o);
    }
    r.Check(map.keyframes.count(p.source_keyframe) > 0, "point without its source keyframe");
    r.Check(p.source_level >= 0 && p.source_level < options.tracker.corners.num_levels,
            "bad point level");
    map.points.emplace(p.id, std::move(p));
  }
  r.Check(r.AtEnd(), "unexpected trailing data");
  // The relocalizer's signatures are not saved: they follow from the images and points.
  if (options.relocalizer.enabled) {
    const Relocalizer relocalizer(options.relocalizer);
    for (auto& [id, kf] : map.keyframes) {
      kf.signature =
          relocalizer.Describe(*kf.frame, kf.camera, Relocalizer::ObservedPoints(map, id));
    }
  }
  return system;
}

}  // namespace mavcore::slam
