// Zero-copy views between numpy arrays and cv::Mat for the bindings.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <opencv2/core.hpp>
#include <string>

namespace mavcore::bindings {

namespace py = pybind11;

// A cv::Mat header over a C-contiguous 2-D uint8 array (no copy). The array
// must outlive the Mat: keep the py::array alive while the view is used.
inline cv::Mat GrayView(const py::array_t<uint8_t, py::array::c_style>& image,
                        const char* name = "image") {
  if (image.ndim() != 2) {
    throw py::value_error(std::string(name) + " must be a 2-D uint8 array (H, W), got " +
                          std::to_string(image.ndim()) + " dimensions");
  }
  return cv::Mat(static_cast<int>(image.shape(0)), static_cast<int>(image.shape(1)), CV_8UC1,
                 const_cast<uint8_t*>(image.data()), static_cast<size_t>(image.strides(0)));
}

// A cv::Mat header over a C-contiguous 3-D uint8 array (H, W, 3), no copy.
inline cv::Mat ColorView(const py::array_t<uint8_t, py::array::c_style>& image,
                         const char* name = "image") {
  if (image.ndim() != 3 || image.shape(2) != 3) {
    throw py::value_error(std::string(name) + " must be a (H, W, 3) uint8 array");
  }
  return cv::Mat(static_cast<int>(image.shape(0)), static_cast<int>(image.shape(1)), CV_8UC3,
                 const_cast<uint8_t*>(image.data()), static_cast<size_t>(image.strides(0)));
}

// A cv::Mat header over a C-contiguous 2-D array of T (depth images), no copy.
template <typename T>
cv::Mat DepthView(const py::array_t<T, py::array::c_style>& image, int cv_type,
                  const char* name = "depth") {
  if (image.ndim() != 2) {
    throw py::value_error(std::string(name) + " must be a 2-D array (H, W)");
  }
  return cv::Mat(static_cast<int>(image.shape(0)), static_cast<int>(image.shape(1)), cv_type,
                 const_cast<T*>(image.data()), static_cast<size_t>(image.strides(0)));
}

}  // namespace mavcore::bindings
