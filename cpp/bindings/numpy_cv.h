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

// The image and depth of a tracked frame as cv::Mat views: `image` uint8 (H, W, 3)
// RGB or (H, W) grey, `depth` float32 (H, W) metres or None (an empty Mat). The
// arrays it views are kept in the struct: keep it alive while the views are used.
struct FrameViews {
  py::array_t<uint8_t, py::array::c_style> image_array;
  py::array_t<float, py::array::c_style> depth_array;
  cv::Mat image;  // CV_8UC3 (RGB) or CV_8UC1
  cv::Mat depth;  // CV_32FC1 or empty
};

inline FrameViews ViewFrame(const py::array& image, const py::object& depth) {
  // The Python facade checks dtypes; here only C-contiguity is ensured.
  FrameViews v;
  v.image_array = py::array_t<uint8_t, py::array::c_style>::ensure(image);
  if (!v.image_array) throw py::value_error("image must be a uint8 array");
  v.image = v.image_array.ndim() == 3 ? ColorView(v.image_array, "rgb")
                                      : GrayView(v.image_array, "image");
  if (!depth.is_none()) {
    v.depth_array = py::array_t<float, py::array::c_style>::ensure(depth);
    if (!v.depth_array) throw py::value_error("depth must be a float32 array");
    v.depth = DepthView(v.depth_array, CV_32FC1, "depth");
  }
  return v;
}

}  // namespace mavcore::bindings
