// Bindings of cpp/slam/remote.h: the vehicle tracker with its replica map, the
// server's keyframe insertion, and the map / keyframe records as flat dicts of
// numpy arrays (the payload of mavcore.net.wire messages).
#include "slam/remote.h"

#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>

#include "bindings/bindings.h"
#include "bindings/numpy_cv.h"
#include "slam/system.h"

namespace py = pybind11;

namespace mavcore::bindings {

namespace {

using slam::Pose;

// The pose bits as sent (no re-normalization: the replica must equal the server's map).
Pose RawPose(const Eigen::Matrix4d& m, const std::string& what) {
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  if (!m.allFinite() || (R * R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
      std::abs(R.determinant() - 1) > 1e-6 ||
      (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-12) {
    throw py::value_error(what + " is not a rigid 4x4 transform");
  }
  Pose T = Pose::Identity();
  T.linear() = R;
  T.translation() = m.topRightCorner<3, 1>();
  return T;
}

template <typename T>
py::array_t<T, py::array::c_style> Field(const py::dict& d, const std::string& key,
                                         std::vector<py::ssize_t> shape) {
  if (!d.contains(key.c_str())) throw py::value_error("missing field '" + key + "'");
  auto a = py::array_t<T, py::array::c_style>::ensure(d[key.c_str()]);
  if (!a) throw py::value_error("field '" + key + "' has the wrong type");
  bool ok = a.ndim() == static_cast<py::ssize_t>(shape.size());
  for (size_t i = 0; ok && i < shape.size(); ++i) {
    ok = shape[i] < 0 || a.shape(i) == shape[i];
  }
  if (!ok) throw py::value_error("field '" + key + "' has the wrong shape");
  return a;
}

template <typename T>
T Scalar(const py::dict& d, const char* key) {
  if (!d.contains(key)) throw py::value_error(std::string("missing field '") + key + "'");
  return d[key].cast<T>();
}

py::array_t<double> CameraArray(const slam::Intrinsics& K) {
  py::array_t<double> a(6);
  auto v = a.mutable_unchecked<1>();
  v(0) = K.fx;
  v(1) = K.fy;
  v(2) = K.cx;
  v(3) = K.cy;
  v(4) = K.width;
  v(5) = K.height;
  return a;
}

slam::Intrinsics CameraOf(const double* v, const std::string& what) {
  slam::Intrinsics K;
  K.fx = v[0];
  K.fy = v[1];
  K.cx = v[2];
  K.cy = v[3];
  K.width = static_cast<int>(v[4]);
  K.height = static_cast<int>(v[5]);
  if (!(K.fx > 0 && K.fy > 0 && K.width > 0 && K.height > 0 && K.width < 100000 &&
        K.height < 100000 && K.width == v[4] && K.height == v[5])) {
    throw py::value_error(what + ": bad camera intrinsics");
  }
  return K;
}

py::array MatArray(const cv::Mat& m) {
  if (m.empty()) return py::array_t<float>(std::vector<py::ssize_t>{0, 0});
  if (m.type() == CV_8UC1) {
    py::array_t<uint8_t> a({m.rows, m.cols});
    for (int r = 0; r < m.rows; ++r) std::memcpy(a.mutable_data(r, 0), m.ptr(r), m.cols);
    return a;
  }
  py::array_t<float> a({m.rows, m.cols});
  for (int r = 0; r < m.rows; ++r) {
    std::memcpy(a.mutable_data(r, 0), m.ptr(r), m.cols * sizeof(float));
  }
  return a;
}

cv::Mat ImageOf(const py::dict& d, const std::string& key) {
  return GrayView(Field<uint8_t>(d, key, {-1, -1}), key.c_str()).clone();
}

cv::Mat DepthOf(const py::dict& d, const std::string& key) {
  auto a = Field<float>(d, key, {-1, -1});
  if (a.shape(0) == 0 || a.shape(1) == 0) return cv::Mat();
  return DepthView(a, CV_32FC1, key.c_str()).clone();
}

py::dict CandidateDict(const slam::KeyFrameCandidate& c) {
  py::dict d;
  d["tracker"] = c.tracker;
  d["camera"] = CameraArray(c.camera);
  d["T_world_cam"] = Eigen::Matrix4d(c.T_world_cam.matrix());
  d["use_depth"] = c.use_depth_for_points;
  d["reference_keyframe"] = c.reference_keyframe;
  d["reference_T_world_kf"] = Eigen::Matrix4d(c.reference_T_world_kf.matrix());
  d["timestamp"] = c.frame->timestamp;
  d["image"] = MatArray(c.frame->levels[0].image);
  d["depth"] = MatArray(c.frame->depth);
  const auto n = static_cast<py::ssize_t>(c.matches.size());
  py::array_t<int32_t> ids(n), levels(n);
  py::array_t<double> uv({n, py::ssize_t{2}}), depth(n);
  for (py::ssize_t i = 0; i < n; ++i) {
    const auto& [point, o] = c.matches[i];
    ids.mutable_at(i) = point;
    levels.mutable_at(i) = o.level;
    uv.mutable_at(i, 0) = o.uv.x();
    uv.mutable_at(i, 1) = o.uv.y();
    depth.mutable_at(i) = o.depth;
  }
  d["match_points"] = ids;
  d["match_levels"] = levels;
  d["match_uv"] = uv;
  d["match_depth"] = depth;
  return d;
}

slam::KeyFrameCandidate CandidateOf(const py::dict& d, const slam::SlamOptions& options) {
  slam::KeyFrameCandidate c;
  c.tracker = Scalar<int>(d, "tracker");
  c.camera = CameraOf(Field<double>(d, "camera", {6}).data(), "keyframe");
  c.T_world_cam = RawPose(Scalar<Eigen::Matrix4d>(d, "T_world_cam"), "T_world_cam");
  c.use_depth_for_points = Scalar<bool>(d, "use_depth");
  c.reference_keyframe = Scalar<int>(d, "reference_keyframe");
  c.reference_T_world_kf =
      RawPose(Scalar<Eigen::Matrix4d>(d, "reference_T_world_kf"), "reference_T_world_kf");
  const cv::Mat image = ImageOf(d, "image");
  const cv::Mat depth = DepthOf(d, "depth");
  if (image.cols != c.camera.width || image.rows != c.camera.height) {
    throw py::value_error("keyframe image size differs from its camera");
  }
  if (c.use_depth_for_points && depth.empty()) {
    throw py::value_error("keyframe seeds points from depth but has none");
  }
  c.frame = slam::RebuildFrame(image, depth, Scalar<double>(d, "timestamp"), options);
  auto ids = Field<int32_t>(d, "match_points", {-1});
  const py::ssize_t n = ids.shape(0);
  auto levels = Field<int32_t>(d, "match_levels", {n});
  auto uv = Field<double>(d, "match_uv", {n, 2});
  auto depth_m = Field<double>(d, "match_depth", {n});
  for (py::ssize_t i = 0; i < n; ++i) {
    if (levels.at(i) < 0 || levels.at(i) >= options.tracker.corners.num_levels) {
      throw py::value_error("keyframe match has a bad pyramid level");
    }
    c.matches.emplace_back(
        ids.at(i), slam::Observation{-1, levels.at(i), {uv.at(i, 0), uv.at(i, 1)}, depth_m.at(i)});
  }
  return c;
}

py::dict MapStateDict(const slam::MapState& s) {
  py::dict d;
  d["next_keyframe_id"] = s.next_keyframe_id;
  d["next_point_id"] = s.next_point_id;
  const auto k = static_cast<py::ssize_t>(s.keyframes.size());
  py::array_t<int32_t> kf_id(k), kf_tracker(k);
  py::array_t<double> kf_camera({k, py::ssize_t{6}}), kf_pose({k, py::ssize_t{4}, py::ssize_t{4}});
  py::array_t<double> kf_mean_depth(k), kf_timestamp(k);
  for (py::ssize_t i = 0; i < k; ++i) {
    const slam::KeyFrameRecord& r = s.keyframes[i];
    kf_id.mutable_at(i) = r.id;
    kf_tracker.mutable_at(i) = r.tracker;
    const double cam[6] = {r.camera.fx,
                           r.camera.fy,
                           r.camera.cx,
                           r.camera.cy,
                           double(r.camera.width),
                           double(r.camera.height)};
    for (int j = 0; j < 6; ++j) kf_camera.mutable_at(i, j) = cam[j];
    const Eigen::Matrix4d T = r.T_world_cam.matrix();
    for (int a = 0; a < 4; ++a) {
      for (int b = 0; b < 4; ++b) kf_pose.mutable_at(i, a, b) = T(a, b);
    }
    kf_mean_depth.mutable_at(i) = r.mean_depth;
    kf_timestamp.mutable_at(i) = r.timestamp;
    if (!r.image.empty()) {
      d[("image_" + std::to_string(r.id)).c_str()] = MatArray(r.image);
      d[("depth_" + std::to_string(r.id)).c_str()] = MatArray(r.depth);
    }
  }
  d["kf_id"] = kf_id;
  d["kf_tracker"] = kf_tracker;
  d["kf_camera"] = kf_camera;
  d["kf_pose"] = kf_pose;
  d["kf_mean_depth"] = kf_mean_depth;
  d["kf_timestamp"] = kf_timestamp;
  const auto p = static_cast<py::ssize_t>(s.points.size());
  py::ssize_t o = 0;
  for (const auto& pt : s.points) o += static_cast<py::ssize_t>(pt.observations.size());
  py::array_t<int32_t> pt_id(p), pt_source({p, py::ssize_t{2}}), pt_flags({p, py::ssize_t{3}});
  py::array_t<int32_t> pt_num_obs(p), obs_keyframe(o), obs_level(o);
  py::array_t<double> pt_position({p, py::ssize_t{3}}), pt_source_uv({p, py::ssize_t{2}});
  py::array_t<double> obs_uv({o, py::ssize_t{2}}), obs_depth(o);
  py::ssize_t j = 0;
  for (py::ssize_t i = 0; i < p; ++i) {
    const slam::MapPoint& pt = s.points[i];
    pt_id.mutable_at(i) = pt.id;
    for (int a = 0; a < 3; ++a) pt_position.mutable_at(i, a) = pt.position(a);
    pt_source.mutable_at(i, 0) = pt.source_keyframe;
    pt_source.mutable_at(i, 1) = pt.source_level;
    pt_source_uv.mutable_at(i, 0) = pt.source_uv.x();
    pt_source_uv.mutable_at(i, 1) = pt.source_uv.y();
    pt_flags.mutable_at(i, 0) = pt.from_depth;
    pt_flags.mutable_at(i, 1) = pt.times_searched;
    pt_flags.mutable_at(i, 2) = pt.times_found;
    pt_num_obs.mutable_at(i) = static_cast<int32_t>(pt.observations.size());
    for (const slam::Observation& ob : pt.observations) {
      obs_keyframe.mutable_at(j) = ob.keyframe;
      obs_level.mutable_at(j) = ob.level;
      obs_uv.mutable_at(j, 0) = ob.uv.x();
      obs_uv.mutable_at(j, 1) = ob.uv.y();
      obs_depth.mutable_at(j) = ob.depth;
      ++j;
    }
  }
  d["pt_id"] = pt_id;
  d["pt_position"] = pt_position;
  d["pt_source"] = pt_source;
  d["pt_source_uv"] = pt_source_uv;
  d["pt_flags"] = pt_flags;
  d["pt_num_obs"] = pt_num_obs;
  d["obs_keyframe"] = obs_keyframe;
  d["obs_level"] = obs_level;
  d["obs_uv"] = obs_uv;
  d["obs_depth"] = obs_depth;
  return d;
}

slam::MapState MapStateOf(const py::dict& d) {
  slam::MapState s;
  s.next_keyframe_id = Scalar<int>(d, "next_keyframe_id");
  s.next_point_id = Scalar<int>(d, "next_point_id");
  auto kf_id = Field<int32_t>(d, "kf_id", {-1});
  const py::ssize_t k = kf_id.shape(0);
  auto kf_tracker = Field<int32_t>(d, "kf_tracker", {k});
  auto kf_camera = Field<double>(d, "kf_camera", {k, 6});
  auto kf_pose = Field<double>(d, "kf_pose", {k, 4, 4});
  auto kf_mean_depth = Field<double>(d, "kf_mean_depth", {k});
  auto kf_timestamp = Field<double>(d, "kf_timestamp", {k});
  for (py::ssize_t i = 0; i < k; ++i) {
    slam::KeyFrameRecord r;
    r.id = kf_id.at(i);
    r.tracker = kf_tracker.at(i);
    r.camera = CameraOf(kf_camera.data(i, 0), "keyframe " + std::to_string(r.id));
    Eigen::Matrix4d T;
    for (int a = 0; a < 4; ++a) {
      for (int b = 0; b < 4; ++b) T(a, b) = kf_pose.at(i, a, b);
    }
    r.T_world_cam = RawPose(T, "keyframe " + std::to_string(r.id) + " pose");
    r.mean_depth = kf_mean_depth.at(i);
    r.timestamp = kf_timestamp.at(i);
    const std::string image_key = "image_" + std::to_string(r.id);
    if (d.contains(image_key.c_str())) {
      r.image = ImageOf(d, image_key);
      r.depth = DepthOf(d, "depth_" + std::to_string(r.id));
      if (r.image.cols != r.camera.width || r.image.rows != r.camera.height ||
          (!r.depth.empty() && r.depth.size() != r.image.size())) {
        throw py::value_error("keyframe " + std::to_string(r.id) + " image size differs");
      }
    }
    s.keyframes.push_back(std::move(r));
  }
  auto pt_id = Field<int32_t>(d, "pt_id", {-1});
  const py::ssize_t p = pt_id.shape(0);
  auto pt_position = Field<double>(d, "pt_position", {p, 3});
  auto pt_source = Field<int32_t>(d, "pt_source", {p, 2});
  auto pt_source_uv = Field<double>(d, "pt_source_uv", {p, 2});
  auto pt_flags = Field<int32_t>(d, "pt_flags", {p, 3});
  auto pt_num_obs = Field<int32_t>(d, "pt_num_obs", {p});
  auto obs_keyframe = Field<int32_t>(d, "obs_keyframe", {-1});
  const py::ssize_t o = obs_keyframe.shape(0);
  auto obs_level = Field<int32_t>(d, "obs_level", {o});
  auto obs_uv = Field<double>(d, "obs_uv", {o, 2});
  auto obs_depth = Field<double>(d, "obs_depth", {o});
  py::ssize_t j = 0;
  for (py::ssize_t i = 0; i < p; ++i) {
    slam::MapPoint pt;
    pt.id = pt_id.at(i);
    pt.position = {pt_position.at(i, 0), pt_position.at(i, 1), pt_position.at(i, 2)};
    if (!pt.position.allFinite()) throw py::value_error("point position is not finite");
    pt.source_keyframe = pt_source.at(i, 0);
    pt.source_level = pt_source.at(i, 1);
    pt.source_uv = {pt_source_uv.at(i, 0), pt_source_uv.at(i, 1)};
    pt.from_depth = pt_flags.at(i, 0) != 0;
    pt.times_searched = pt_flags.at(i, 1);
    pt.times_found = pt_flags.at(i, 2);
    const int n = pt_num_obs.at(i);
    if (n < 0 || n > o - j) throw py::value_error("point observation counts exceed the records");
    for (int q = 0; q < n; ++q, ++j) {
      pt.observations.push_back(slam::Observation{obs_keyframe.at(j),
                                                  obs_level.at(j),
                                                  {obs_uv.at(j, 0), obs_uv.at(j, 1)},
                                                  obs_depth.at(j)});
    }
    s.points.push_back(std::move(pt));
  }
  if (j != o) throw py::value_error("observation records not all used");
  return s;
}

}  // namespace

void BindRemote(py::module_& m) {
  using namespace slam;

  py::class_<VehicleTracker>(m, "VehicleTracker",
                             "One tracker against a replica of a map server's map.")
      .def(py::init<const Intrinsics&, const SlamOptions&>(), py::arg("camera"), py::arg("options"))
      .def(
          "track",
          [](VehicleTracker& self, const py::array& image, const py::object& depth,
             double timestamp) {
            const FrameViews frame = ViewFrame(image, depth);
            py::gil_scoped_release release;
            return self.Track(ToGray(frame.image), frame.depth, timestamp);
          },
          py::arg("image"), py::arg("depth"), py::arg("timestamp"))
      .def(
          "take_candidates",
          [](VehicleTracker& self) {
            py::list out;
            for (const RemoteKeyFrameSink::Queued& q : self.sink().Take()) {
              py::dict d = CandidateDict(q.keyframe);
              py::array_t<int32_t> counts(
                  {static_cast<py::ssize_t>(q.searches.size()), py::ssize_t{3}});
              for (size_t i = 0; i < q.searches.size(); ++i) {
                for (int k = 0; k < 3; ++k) counts.mutable_at(i, k) = q.searches[i][k];
              }
              d["searches"] = counts;
              out.append(d);
            }
            return out;
          },
          "The keyframe candidates proposed since the last call, as dicts of arrays.")
      .def(
          "set_in_flight", [](VehicleTracker& self, int n) { self.sink().SetInFlight(n); },
          py::arg("n"))
      .def(
          "set_initializer",
          [](VehicleTracker& self, const std::function<int(py::dict)>& f) {
            // Called in the tracking thread (GIL released there; pybind11 takes it back).
            self.sink().SetInitializer([f](const KeyFrameCandidate& c) {
              py::gil_scoped_acquire gil;
              return f(CandidateDict(c));
            });
          },
          py::arg("initializer"))
      .def(
          "apply",
          [](VehicleTracker& self, const py::dict& state) {
            const MapState s = MapStateOf(state);
            py::gil_scoped_release release;
            return self.Apply(s);
          },
          py::arg("state"),
          "Replaces the replica's contents; returns the ids of keyframes sent without the "
          "image the replica lacks (nothing applied then).")
      .def(
          "replica_state",
          [](const VehicleTracker& self) {
            return MapStateDict(ExportMapState(*self.map(), [](int) { return false; }));
          },
          "The replica map as a dict of arrays (no images).");

  m.def(
      "export_map_state",
      [](const SlamSystem& system, const std::function<bool(int)>& with_image) {
        MapState s = ExportMapState(*system.map(), with_image);
        return MapStateDict(s);
      },
      py::arg("system"), py::arg("with_image"),
      "The map as a dict of arrays; keyframe images where with_image(id).");
  m.def(
      "submit_candidate",
      [](SlamSystem& system, const py::dict& candidate, int tracker) {
        KeyFrameCandidate c = CandidateOf(candidate, system.options());
        c.tracker = tracker;
        std::vector<std::array<int, 3>> searches;
        if (candidate.contains("searches")) {
          auto counts = Field<int32_t>(candidate, "searches", {-1, 3});
          for (py::ssize_t i = 0; i < counts.shape(0); ++i) {
            if (counts.at(i, 1) < 0 || counts.at(i, 2) < 0) {
              throw py::value_error("negative search counts");
            }
            searches.push_back({counts.at(i, 0), counts.at(i, 1), counts.at(i, 2)});
          }
        }
        py::gil_scoped_release release;
        AddSearchCounts(*system.map(), searches);
        system.Submit(std::move(c));
      },
      py::arg("system"), py::arg("candidate"), py::arg("tracker"));
  m.def(
      "initialize_from_candidate",
      [](SlamSystem& system, const py::dict& candidate, int tracker) {
        KeyFrameCandidate c = CandidateOf(candidate, system.options());
        c.tracker = tracker;
        py::gil_scoped_release release;
        try {
          return system.InitializeFromDepth(std::move(c));
        } catch (const std::invalid_argument&) {
          return -1;  // too few depth points: the vehicle tries its next frame
        }
      },
      py::arg("system"), py::arg("candidate"), py::arg("tracker"),
      "The map start from a vehicle's first frame; -1 when it has too few depth points.");
}

}  // namespace mavcore::bindings
