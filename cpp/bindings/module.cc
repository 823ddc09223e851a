// mavcore._core: private bindings of the C++ core. The public, typed API is the
// Python package around it (python/mavcore).
#include <pybind11/pybind11.h>

#include "bindings/bindings.h"

PYBIND11_MODULE(_core, m) {
  m.doc() = "mavcore C++ core (private; use the mavcore package)";
  m.attr("__version__") = MAVCORE_VERSION;
  pybind11::dict versions;
  versions["opencv"] = MAVCORE_OPENCV_VERSION;
  versions["ceres"] = MAVCORE_CERES_VERSION;
  versions["octomap"] = MAVCORE_OCTOMAP_VERSION;
  versions["visp"] = MAVCORE_VISP_VERSION;
  versions["eigen"] = MAVCORE_EIGEN_VERSION;
  versions["pybind11"] =
      PYBIND11_VERSION_MAJOR * 10000 + PYBIND11_VERSION_MINOR * 100 + PYBIND11_VERSION_PATCH;
  m.attr("linked_libraries") = versions;

  mavcore::bindings::BindFeatures(m);
  mavcore::bindings::BindMapping(m);
  mavcore::bindings::BindPlanning(m);
  mavcore::bindings::BindServo(m);
  mavcore::bindings::BindSlam(m);
  mavcore::bindings::BindRemote(m);
}
