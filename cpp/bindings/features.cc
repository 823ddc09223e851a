#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "bindings/bindings.h"
#include "bindings/numpy_cv.h"
#include "features/corners.h"

namespace py = pybind11;

namespace mavcore::bindings {

void BindFeatures(py::module_& m) {
  using features::CornerDetector;
  using features::CornerOptions;

  py::enum_<CornerDetector>(m, "CornerDetector")
      .value("FAST", CornerDetector::kFast)
      .value("AGAST", CornerDetector::kAgast);

  py::class_<CornerOptions>(m, "CornerOptions")
      .def(py::init<>())
      .def_readwrite("detector", &CornerOptions::detector, "FAST-9 or AGAST (OAST 9/16)")
      .def_readwrite("num_levels", &CornerOptions::num_levels, "pyramid levels (half size each)")
      .def_readwrite("threshold", &CornerOptions::threshold, "segment-test intensity threshold")
      .def_readwrite("nonmax_suppression", &CornerOptions::nonmax_suppression,
                     "non-maximum suppression in the detector")
      .def_readwrite("cell_size", &CornerOptions::cell_size,
                     "bucketing cell side (px of the level)")
      .def_readwrite("max_per_cell", &CornerOptions::max_per_cell,
                     "strongest corners kept per cell (0 = all)")
      .def_readwrite("border", &CornerOptions::border, "border margin (px of the level)");

  m.def(
      "detect_corners",
      [](const py::array_t<uint8_t, py::array::c_style>& image, const CornerOptions& options) {
        cv::Mat gray = GrayView(image);
        std::vector<features::Corner> corners;
        {
          py::gil_scoped_release release;
          corners = features::DetectCorners(gray, options);
        }
        py::array_t<float> out({static_cast<py::ssize_t>(corners.size()), py::ssize_t{4}});
        auto view = out.mutable_unchecked<2>();
        for (size_t i = 0; i < corners.size(); ++i) {
          view(i, 0) = corners[i].x;
          view(i, 1) = corners[i].y;
          view(i, 2) = static_cast<float>(corners[i].level);
          view(i, 3) = corners[i].score;
        }
        return out;
      },
      py::arg("image"), py::arg("options") = CornerOptions(),
      "Corners of a uint8 (H, W) image over its pyramid: float32 array (N, 4) of "
      "x, y (level-0 pixels), level, score.");
}

}  // namespace mavcore::bindings
