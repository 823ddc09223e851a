// Bindings of cpp/mapping: subsampled clouds (3.12), OctoMap occupancy, the cube map
// (3.5.3). Point arrays cross as (N, 3) float32 numpy arrays; results are handed over
// without copying (the vectors move into capsules owned by the returned arrays).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <optional>
#include <vector>

#include "bindings/bindings.h"
#include "bindings/numpy_cv.h"
#include "mapping/cube_map.h"
#include "mapping/occupancy.h"
#include "mapping/subsampling.h"

namespace py = pybind11;

namespace mavcore::bindings {

namespace {

using mapping::CubeMap;
using mapping::CubeState;
using mapping::Occupancy;
using mapping::OccupancyMap;

using FloatPoints = py::array_t<float, py::array::c_style | py::array::forcecast>;
using DoublePoints = py::array_t<double, py::array::c_style | py::array::forcecast>;

// A numpy array of shape (n, cols) that takes over `values` (no copy).
template <typename T>
py::array_t<T> Adopt(std::vector<T>&& values, py::ssize_t cols) {
  auto* owned = new std::vector<T>(std::move(values));
  py::capsule free_when_done(owned, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  const py::ssize_t rows = static_cast<py::ssize_t>(owned->size()) / cols;
  if (cols == 1) return py::array_t<T>({rows}, {sizeof(T)}, owned->data(), free_when_done);
  return py::array_t<T>(
      {rows, cols},
      {cols * static_cast<py::ssize_t>(sizeof(T)), static_cast<py::ssize_t>(sizeof(T))},
      owned->data(), free_when_done);
}

// Checks an (N, 3) point array and returns N.
size_t PointCount(const py::array& points, const char* name = "points") {
  if (points.ndim() != 2 || points.shape(1) != 3) {
    throw py::value_error(
        std::string(name) + " must be an (N, 3) array, got " + std::to_string(points.ndim()) +
        " dimensions" +
        (points.ndim() == 2 ? " with " + std::to_string(points.shape(1)) + " columns" : ""));
  }
  return static_cast<size_t>(points.shape(0));
}

py::array_t<double> Centres(const std::vector<Eigen::Vector3d>& centres) {
  std::vector<double> flat;
  flat.reserve(3 * centres.size());
  for (const auto& c : centres) flat.insert(flat.end(), {c.x(), c.y(), c.z()});
  return Adopt(std::move(flat), 3);
}

// Per-point lookup: one state code per row of `points`.
template <typename Lookup>
py::array_t<uint8_t> StatesAt(const DoublePoints& points, Lookup lookup) {
  const size_t n = PointCount(points);
  std::vector<uint8_t> out(n);
  auto p = points.unchecked<2>();
  {
    py::gil_scoped_release release;  // the maps lock themselves; `points` stays alive
    for (size_t i = 0; i < n; ++i)
      out[i] = static_cast<uint8_t>(lookup(Eigen::Vector3d(p(i, 0), p(i, 1), p(i, 2))));
  }
  return Adopt(std::move(out), 1);
}

// Cubes as a dict of arrays (the layout of the cube map file).
py::dict CubeArrays(const CubeMap& map, const std::vector<CubeMap::Entry>& entries) {
  std::vector<double> centres, times, odometers;
  std::vector<float> cameras;
  std::vector<uint8_t> states;
  std::vector<uint32_t> inliers;
  for (const auto& [key, q] : entries) {
    const Eigen::Vector3d c = map.Centre(key);
    centres.insert(centres.end(), {c.x(), c.y(), c.z()});
    states.push_back(static_cast<uint8_t>(q.state));
    inliers.push_back(q.inliers);
    cameras.insert(cameras.end(), {q.last_camera.x(), q.last_camera.y(), q.last_camera.z()});
    times.push_back(q.last_time);
    odometers.push_back(q.last_odometer);
  }
  py::dict d;
  d["centres"] = Adopt(std::move(centres), 3);
  d["states"] = Adopt(std::move(states), 1);
  d["inliers"] = Adopt(std::move(inliers), 1);
  d["last_camera"] = Adopt(std::move(cameras), 3);
  d["last_time"] = Adopt(std::move(times), 1);
  d["last_odometer"] = Adopt(std::move(odometers), 1);
  return d;
}

}  // namespace

void BindMapping(py::module_& m) {
  using mapping::CubeMapOptions;
  using mapping::OccupancyOptions;
  using mapping::SubsamplingOptions;

  py::class_<SubsamplingOptions>(m, "SubsamplingOptions")
      .def(py::init<>())
      .def_readwrite("cell_rows", &SubsamplingOptions::cell_rows, "D_R of (3.12): cell height (px)")
      .def_readwrite("cell_cols", &SubsamplingOptions::cell_cols, "D_C of (3.12): cell width (px)")
      .def_readwrite("step_rows_near", &SubsamplingOptions::step_rows_near,
                     "Delta_R at Z_min (Fig 3.6: 5)")
      .def_readwrite("step_rows_far", &SubsamplingOptions::step_rows_far,
                     "Delta_R at Z_max (Fig 3.6: 10)")
      .def_readwrite("step_cols_near", &SubsamplingOptions::step_cols_near,
                     "Delta_C at Z_min (Fig 3.6: 10)")
      .def_readwrite("step_cols_far", &SubsamplingOptions::step_cols_far,
                     "Delta_C at Z_max (Fig 3.6: 20)")
      .def_readwrite("z_min", &SubsamplingOptions::z_min,
                     "Z_min of (3.12): nearest depth of the law (m)")
      .def_readwrite("z_max", &SubsamplingOptions::z_max,
                     "Z_max of (3.12): farthest depth of the law (m)");

  m.def(
      "subsampling_steps",
      [](const SubsamplingOptions& o, double z) {
        const auto s = mapping::StepsForDepth(o, z);
        return py::make_tuple(s.rows, s.cols);
      },
      py::arg("options"), py::arg("z_c"),
      "(3.12) (row step, column step) for a cell of mean depth z_c.");

  m.def(
      "subsample_depth",
      [](const py::array_t<float, py::array::c_style>& depth,
         std::optional<py::array_t<uint8_t, py::array::c_style>> rgb, double fx, double fy,
         double cx, double cy, const Eigen::Matrix4d& T_world_cam,
         const SubsamplingOptions& options) {
        const cv::Mat depth_view = DepthView(depth, CV_32FC1);
        const cv::Mat rgb_view = rgb ? ColorView(*rgb, "rgb") : cv::Mat();
        mapping::ColoredCloud cloud;
        {
          py::gil_scoped_release release;
          cloud =
              mapping::SubsampleDepth(depth_view, rgb_view, {fx, fy, cx, cy}, T_world_cam, options);
        }
        py::object colours = py::none();
        if (rgb) colours = Adopt(std::move(cloud.rgb), 3);
        return py::make_tuple(Adopt(std::move(cloud.xyz), 3), colours);
      },
      py::arg("depth"), py::arg("rgb"), py::arg("fx"), py::arg("fy"), py::arg("cx"), py::arg("cy"),
      py::arg("T_world_cam"), py::arg("options"),
      "Sampled world points of a float32 depth image (metres, 0 = none): (xyz float32 (N, 3), "
      "rgb uint8 (N, 3) or None).");

  py::enum_<Occupancy>(m, "Occupancy")
      .value("UNKNOWN", Occupancy::kUnknown)
      .value("FREE", Occupancy::kFree)
      .value("OCCUPIED", Occupancy::kOccupied);

  py::class_<OccupancyOptions>(m, "OccupancyOptions")
      .def(py::init<>())
      .def_readwrite("resolution", &OccupancyOptions::resolution, "leaf size (m); thesis: 10 cm")
      .def_readwrite("max_range", &OccupancyOptions::max_range,
                     "rays cut at this range (m); <= 0: none")
      .def_readwrite("prob_hit", &OccupancyOptions::prob_hit, "hit probability of the sensor model")
      .def_readwrite("prob_miss", &OccupancyOptions::prob_miss,
                     "miss probability of the sensor model")
      .def_readwrite("clamp_min", &OccupancyOptions::clamp_min, "lower probability clamp")
      .def_readwrite("clamp_max", &OccupancyOptions::clamp_max, "upper probability clamp")
      .def_readwrite("occupied_threshold", &OccupancyOptions::occupied_threshold,
                     "probability above which a cell is occupied")
      .def_readwrite("discretize", &OccupancyOptions::discretize,
                     "one ray per end cell (faster, coarser)");

  py::class_<OccupancyMap>(m, "OccupancyMap")
      .def(py::init<const OccupancyOptions&>(), py::arg("options") = OccupancyOptions())
      .def(
          "insert",
          [](OccupancyMap& self, const FloatPoints& points, const Eigen::Vector3d& origin) {
            const size_t n = PointCount(points);
            py::gil_scoped_release release;
            self.Insert(points.data(), n, origin);
          },
          py::arg("points"), py::arg("origin"), "Insert world points seen from the sensor origin.")
      .def(
          "at",
          [](const OccupancyMap& self, const DoublePoints& p) {
            return StatesAt(p, [&](const Eigen::Vector3d& q) { return self.At(q); });
          },
          py::arg("points"), "Occupancy code (0 unknown, 1 free, 2 occupied) of each (N, 3) point.")
      .def(
          "along",
          [](const OccupancyMap& self, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
            std::vector<Eigen::Vector3d> centres;
            std::vector<uint8_t> codes;
            for (Occupancy s : self.Along(a, b, &centres)) codes.push_back(static_cast<uint8_t>(s));
            return py::make_tuple(Adopt(std::move(codes), 1), Centres(centres));
          },
          py::arg("a"), py::arg("b"), "(codes (K,), centres (K, 3)) of the cells from a to b.")
      .def(
          "cells",
          [](const OccupancyMap& self, Occupancy state) {
            std::vector<Eigen::Vector3d> centres;
            {
              py::gil_scoped_release release;
              centres = self.Cells(state);
            }
            return Centres(centres);
          },
          py::arg("state"), "(N, 3) centres of the FREE or OCCUPIED cells at the map resolution.")
      .def_property_readonly("resolution", &OccupancyMap::resolution)
      .def_property_readonly("num_leaves", &OccupancyMap::num_leaves)
      .def_property_readonly("memory_bytes", &OccupancyMap::memory_bytes)
      .def("save", &OccupancyMap::Save, py::arg("path"), py::call_guard<py::gil_scoped_release>(),
           "Write .bt (binary) or .ot (full).")
      .def_static("load", &OccupancyMap::Load, py::arg("path"),
                  py::call_guard<py::gil_scoped_release>(), "Read a .bt or .ot file.");

  py::enum_<CubeState>(m, "CubeState")
      .value("UNKNOWN", CubeState::kUnknown)
      .value("FREE", CubeState::kFree)
      .value("OCCUPIED", CubeState::kOccupied)
      .value("OBSTACLE", CubeState::kObstacle)
      .value("TARGET", CubeState::kTarget)
      .value("IGNORED", CubeState::kIgnored);

  py::class_<CubeMapOptions>(m, "CubeMapOptions")
      .def(py::init<>())
      .def_readwrite("cube_size", &CubeMapOptions::cube_size, "cube side (m); thesis: 10 cm")
      .def_readwrite("obstacle_threshold", &CubeMapOptions::obstacle_threshold,
                     "inliers that make a cube an obstacle")
      .def_readwrite("mark_free", &CubeMapOptions::mark_free, "cubes crossed by rays are free")
      .def_readwrite("free_weight", &CubeMapOptions::free_weight,
                     "inliers a cube loses per ray that crosses it (see cube_map.h); 0: the "
                     "thesis' pure counting")
      .def_readwrite("max_range", &CubeMapOptions::max_range,
                     "ignore points beyond (m); <= 0: none")
      .def_readwrite("vanish_distance", &CubeMapOptions::vanish_distance,
                     "D: drop a cube after this travel unrefreshed (m); 0: off")
      .def_readwrite("vanish_time", &CubeMapOptions::vanish_time,
                     "tau: drop a cube after this time unrefreshed (s); 0: off");

  py::class_<CubeMap>(m, "CubeMap")
      .def(py::init<const CubeMapOptions&>(), py::arg("options") = CubeMapOptions())
      .def(
          "insert",
          [](CubeMap& self, const FloatPoints& points, const Eigen::Vector3d& camera, double time) {
            const size_t n = PointCount(points);
            py::gil_scoped_release release;
            self.Insert(points.data(), n, camera, time);
          },
          py::arg("points"), py::arg("camera"), py::arg("time"))
      .def(
          "mark_target",
          [](CubeMap& self, const FloatPoints& points, const Eigen::Vector3d& camera, double time) {
            const size_t n = PointCount(points);
            py::gil_scoped_release release;
            self.MarkTarget(points.data(), n, camera, time);
          },
          py::arg("points"), py::arg("camera"), py::arg("time"))
      .def("update_pose", &CubeMap::UpdatePose, py::arg("camera"), py::arg("time"),
           py::call_guard<py::gil_scoped_release>())
      .def("vanish", &CubeMap::Vanish, py::call_guard<py::gil_scoped_release>())
      .def(
          "state_at",
          [](const CubeMap& self, const DoublePoints& p) {
            return StatesAt(p, [&](const Eigen::Vector3d& q) { return self.StateAt(q); });
          },
          py::arg("points"))
      .def(
          "along",
          [](const CubeMap& self, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
            std::vector<CubeMap::Entry> entries;
            {
              py::gil_scoped_release release;
              entries = self.Along(a, b);
            }
            return CubeArrays(self, entries);
          },
          py::arg("a"), py::arg("b"))
      .def(
          "in_box",
          [](const CubeMap& self, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
            std::vector<CubeMap::Entry> entries;
            {
              py::gil_scoped_release release;
              entries = self.InBox(lo, hi);
            }
            return CubeArrays(self, entries);
          },
          py::arg("lo"), py::arg("hi"))
      .def("cubes",
           [](const CubeMap& self) {
             std::vector<CubeMap::Entry> entries;
             {
               py::gil_scoped_release release;
               entries = self.Snapshot();
             }
             return CubeArrays(self, entries);
           })
      .def(
          "restore",
          [](CubeMap& self, const DoublePoints& centres, const py::array_t<uint8_t>& states,
             const py::array_t<uint32_t>& inliers, const FloatPoints& last_camera,
             const py::array_t<double>& last_time, const py::array_t<double>& last_odometer) {
            const size_t n = PointCount(centres, "centres");
            if (PointCount(last_camera, "last_camera") != n ||
                static_cast<size_t>(states.size()) != n ||
                static_cast<size_t>(inliers.size()) != n ||
                static_cast<size_t>(last_time.size()) != n ||
                static_cast<size_t>(last_odometer.size()) != n) {
              throw py::value_error("restore: all cube arrays need the same length");
            }
            auto c = centres.unchecked<2>();
            auto cam = last_camera.unchecked<2>();
            for (size_t i = 0; i < n; ++i) {
              const uint8_t s = states.at(i);
              if (s > static_cast<uint8_t>(CubeState::kIgnored))
                throw py::value_error("restore: bad state code");
              mapping::Cube cube{inliers.at(i), Eigen::Vector3f(cam(i, 0), cam(i, 1), cam(i, 2)),
                                 last_time.at(i), last_odometer.at(i), static_cast<CubeState>(s)};
              self.Set(self.KeyOf(Eigen::Vector3d(c(i, 0), c(i, 1), c(i, 2))), cube);
            }
          },
          py::arg("centres"), py::arg("states"), py::arg("inliers"), py::arg("last_camera"),
          py::arg("last_time"), py::arg("last_odometer"))
      .def("set_clock", &CubeMap::SetClock, py::arg("odometer"), py::arg("time"))
      .def("clear", &CubeMap::Clear)
      .def_property_readonly("size", &CubeMap::size)
      .def_property_readonly("odometer", &CubeMap::odometer)
      .def_property_readonly("time", &CubeMap::time);
}

}  // namespace mavcore::bindings
