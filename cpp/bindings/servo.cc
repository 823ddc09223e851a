#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "bindings/bindings.h"
#include "bindings/numpy_cv.h"
#include "servo/cylinder_tracker.h"

namespace py = pybind11;

namespace mavcore::bindings {

void BindServo(py::module_& m) {
  using servo::CylinderEdges;
  using servo::CylinderEdgeTracker;
  using servo::CylinderTrackerOptions;
  using servo::TrackerCamera;

  py::class_<CylinderTrackerOptions>(m, "CylinderTrackerOptions")
      .def(py::init<>())
      .def_readwrite("range", &CylinderTrackerOptions::range, "moving-edge search range [px]")
      .def_readwrite("threshold", &CylinderTrackerOptions::threshold, "vpMe likelihood threshold")
      .def_readwrite("sample_step", &CylinderTrackerOptions::sample_step,
                     "distance between sites [px]")
      .def_readwrite("mask_size", &CylinderTrackerOptions::mask_size, "vpMe mask size [px]")
      .def_readwrite("border", &CylinderTrackerOptions::border,
                     "rows kept clear of the border [px]")
      .def_readwrite("min_sites", &CylinderTrackerOptions::min_sites, "fewest good sites per edge")
      .def_readwrite("min_width", &CylinderTrackerOptions::min_width, "narrowest band [px]")
      .def_readwrite("detect_blur", &CylinderTrackerOptions::detect_blur,
                     "detection blur sigma [px]")
      .def_readwrite(
          "max_disagreement", &CylinderTrackerOptions::max_disagreement,
          "restart the moving edges when a fresh detection differs by more [px]; 0 = off")
      .def_readwrite(
          "min_contrast", &CylinderTrackerOptions::min_contrast,
          "edge peaks over the profile's median absolute deviation needed for a band; 0 = off");

  py::class_<CylinderEdges>(m, "CylinderEdges")
      .def_readonly("ok", &CylinderEdges::ok)
      .def_readonly("redetected", &CylinderEdges::redetected)
      .def_readonly("u_left", &CylinderEdges::u_left)
      .def_readonly("u_right", &CylinderEdges::u_right)
      .def_readonly("x_left", &CylinderEdges::x_left)
      .def_readonly("x_right", &CylinderEdges::x_right)
      .def_readonly("sites_left", &CylinderEdges::sites_left)
      .def_readonly("sites_right", &CylinderEdges::sites_right);

  py::class_<CylinderEdgeTracker>(m, "CylinderEdgeTracker")
      .def(
          py::init([](double fx, double fy, double cx, double cy, const CylinderTrackerOptions& o) {
            return CylinderEdgeTracker(TrackerCamera{fx, fy, cx, cy}, o);
          }),
          py::arg("fx"), py::arg("fy"), py::arg("cx"), py::arg("cy"),
          py::arg("options") = CylinderTrackerOptions())
      .def(
          "track",
          [](CylinderEdgeTracker& self, const py::array_t<uint8_t, py::array::c_style>& image) {
            cv::Mat gray = GrayView(image);
            py::gil_scoped_release release;
            return self.Track(gray);
          },
          py::arg("image"), "Track both edges in a grey uint8 (H, W) image.")
      .def(
          "initialize",
          [](CylinderEdgeTracker& self, const py::array_t<uint8_t, py::array::c_style>& image,
             double u_left, double u_right) {
            cv::Mat gray = GrayView(image);
            py::gil_scoped_release release;
            return self.Initialize(gray, u_left, u_right);
          },
          py::arg("image"), py::arg("u_left"), py::arg("u_right"))
      .def("reset", &CylinderEdgeTracker::Reset)
      .def_property_readonly("tracking", &CylinderEdgeTracker::tracking);

  m.def(
      "detect_cylinder_band",
      [](const py::array_t<uint8_t, py::array::c_style>& image, double fx, double fy, double cx,
         double cy, const CylinderTrackerOptions& o) {
        cv::Mat gray = GrayView(image);
        py::gil_scoped_release release;
        return servo::DetectCylinderBand(gray, TrackerCamera{fx, fy, cx, cy}, o);
      },
      py::arg("image"), py::arg("fx"), py::arg("fy"), py::arg("cx"), py::arg("cy"),
      py::arg("options") = CylinderTrackerOptions());
}

}  // namespace mavcore::bindings
