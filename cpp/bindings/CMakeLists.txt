# The one extension module, mavcore._core: one binding file per C++ area.
# Add an area's binding file to this list, one line each.
pybind11_add_module(_core
  module.cc
  features.cc
  mapping.cc
)
target_link_libraries(_core PRIVATE mavcore::core)
target_compile_definitions(_core PRIVATE MAVCORE_VERSION="${PROJECT_VERSION}"
  MAVCORE_OPENCV_VERSION="${OpenCV_VERSION}" MAVCORE_CERES_VERSION="${Ceres_VERSION}"
  MAVCORE_OCTOMAP_VERSION="${octomap_VERSION}" MAVCORE_VISP_VERSION="${VISP_VERSION}"
  MAVCORE_EIGEN_VERSION="${Eigen3_VERSION}")
install(TARGETS _core LIBRARY DESTINATION mavcore)

if(MAVCORE_INPLACE)
  add_custom_command(TARGET _core POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:_core> ${PROJECT_SOURCE_DIR}/python/mavcore/
    COMMENT "Copying _core into python/mavcore")
endif()
