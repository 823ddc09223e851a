// Bindings of cpp/planning: the D* Lite grid planner. Masks cross as C-order uint8 numpy
// arrays of shape (nx, ny, nz); cells as (N, 3) int32 arrays of (ix, iy, iz).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <vector>

#include "bindings/bindings.h"
#include "planning/dstar_lite.h"

namespace py = pybind11;

namespace mavcore::bindings {

namespace {

using planning::Cell;
using planning::DStarLite;
using Mask = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>;

std::vector<uint8_t> MaskVector(const Mask& mask, int* dims) {
  if (mask.ndim() != 3)
    throw py::value_error("blocked mask must be a 3-D (nx, ny, nz) array, got " +
                          std::to_string(mask.ndim()) + " dimensions");
  for (int k = 0; k < 3; ++k) dims[k] = static_cast<int>(mask.shape(k));
  return std::vector<uint8_t>(mask.data(), mask.data() + mask.size());
}

py::array_t<int32_t> CellArray(const std::vector<Cell>& cells) {
  py::array_t<int32_t> out({static_cast<py::ssize_t>(cells.size()), py::ssize_t{3}});
  auto r = out.mutable_unchecked<2>();
  for (size_t i = 0; i < cells.size(); ++i)
    for (int k = 0; k < 3; ++k) r(i, k) = cells[i][k];
  return out;
}

std::vector<Cell> CellVector(
    const py::array_t<int32_t, py::array::c_style | py::array::forcecast>& a) {
  if (a.ndim() != 2 || a.shape(1) != 3) throw py::value_error("cells must be an (N, 3) array");
  std::vector<Cell> cells(a.shape(0));
  auto r = a.unchecked<2>();
  for (py::ssize_t i = 0; i < a.shape(0); ++i) cells[i] = {r(i, 0), r(i, 1), r(i, 2)};
  return cells;
}

}  // namespace

void BindPlanning(py::module_& m) {
  py::class_<DStarLite>(m, "DStarLite",
                        "D* Lite on a 26-connected 3-D grid (see cpp/planning/dstar_lite.h)")
      .def(py::init([](const Mask& blocked, double epsilon) {
             int dims[3];
             auto v = MaskVector(blocked, dims);
             return new DStarLite(dims[0], dims[1], dims[2], std::move(v), epsilon);
           }),
           py::arg("blocked"), py::arg("epsilon") = 1.0,
           "epsilon >= 1: every path returned costs at most epsilon x the shortest "
           "(AD*-style inflated keys; 1 is D* Lite exactly)")
      .def("set_goal", &DStarLite::SetGoal, py::arg("goal"))
      .def(
          "update_grid",
          [](DStarLite& self, const Mask& blocked) {
            int dims[3];
            auto v = MaskVector(blocked, dims);
            if (dims[0] != self.nx() || dims[1] != self.ny() || dims[2] != self.nz())
              throw py::value_error("new mask shape differs from the planner's grid");
            py::gil_scoped_release release;
            return self.UpdateGrid(v);
          },
          py::arg("blocked"), "Replace the mask; returns how many cells changed")
      .def(
          "plan",
          [](DStarLite& self, const Cell& start) {
            std::vector<Cell> path;
            {
              py::gil_scoped_release release;
              path = self.Plan(start);
            }
            return CellArray(path);
          },
          py::arg("start"), "Cells from start to goal ((0, 3) when there is no path)")
      .def(
          "shortcut",
          [](const DStarLite& self,
             const py::array_t<int32_t, py::array::c_style | py::array::forcecast>& path) {
            auto cells = CellVector(path);
            std::vector<Cell> out;
            {
              py::gil_scoped_release release;
              out = planning::ShortcutPath(self, cells);
            }
            return CellArray(out);
          },
          py::arg("path"), "Drop the cells a free straight segment can skip")
      .def(
          "line_of_sight",
          [](const DStarLite& self, const Cell& a, const Cell& b) {
            return planning::LineOfSight(self, a, b);
          },
          py::arg("a"), py::arg("b"))
      .def_property_readonly("last_cost", &DStarLite::last_cost,
                             "length in cells of the path returned (<= epsilon x shortest)")
      .def_property_readonly("epsilon", &DStarLite::epsilon)
      .def_property_readonly("last_expansions", &DStarLite::last_expansions)
      .def_property_readonly(
          "shape", [](const DStarLite& s) { return py::make_tuple(s.nx(), s.ny(), s.nz()); });
}

}  // namespace mavcore::bindings
