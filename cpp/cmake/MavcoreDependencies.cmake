# System dependencies, all from Debian packages. A missing one stops the
# configure step with the name of the package that provides it;
# scripts/install-system-deps.sh installs them all.

macro(mavcore_find_package name debian_package)
  find_package(${name} ${ARGN} QUIET)
  if(NOT ${name}_FOUND)
    message(FATAL_ERROR
      "mavcore needs ${name}, which was not found. Install the Debian package "
      "'${debian_package}' (apt-get install ${debian_package}) or run "
      "scripts/install-system-deps.sh.")
  endif()
endmacro()

mavcore_find_package(Eigen3 libeigen3-dev 3.3 NO_MODULE)
mavcore_find_package(OpenCV libopencv-dev 4.2 COMPONENTS core imgproc features2d calib3d video)
mavcore_find_package(Ceres libceres-dev 2.0)
mavcore_find_package(octomap liboctomap-dev)
mavcore_find_package(VISP libvisp-dev 3.3 COMPONENTS visp_core visp_me visp_blob)
find_package(Threads REQUIRED)

if(MAVCORE_BUILD_TESTS)
  mavcore_find_package(GTest libgtest-dev)
  include(GoogleTest)
endif()
if(MAVCORE_BUILD_BENCHMARKS)
  mavcore_find_package(benchmark libbenchmark-dev)
endif()

message(STATUS "mavcore: Eigen ${Eigen3_VERSION}, OpenCV ${OpenCV_VERSION}, Ceres ${Ceres_VERSION}, "
               "OctoMap ${octomap_VERSION}, ViSP ${VISP_VERSION}")
