cmake_minimum_required(VERSION 3.18...3.31)
project(mavcore VERSION 0.1.0 DESCRIPTION "Vision-based autonomy for micro aerial vehicles" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MAVCORE_BUILD_PYTHON "Build the mavcore._core Python extension" ON)
option(MAVCORE_BUILD_TESTS "Build the GoogleTest tests (run by ctest)" OFF)
option(MAVCORE_BUILD_BENCHMARKS "Build the Google Benchmark programs in benchmarks/" OFF)
option(MAVCORE_INPLACE "Copy the built extension into python/mavcore (developer builds)" OFF)
option(MAVCORE_TSAN "Build with ThreadSanitizer (race-detector test target)" OFF)

if(MAVCORE_TSAN)
  add_compile_options(-fsanitize=thread -O1)
  add_link_options(-fsanitize=thread)
endif()
option(MAVCORE_ASAN "Build with AddressSanitizer + UndefinedBehaviorSanitizer (test trees)" OFF)
if(MAVCORE_ASAN)
  # Any UB report ends the test (no recovery), so a clean ctest run means clean.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # Eigen stops trusting malloc's 16-byte alignment under ASan and frees through its
  # own aligned header, while Debian's libceres (built without ASan) allocates with
  # plain malloc: an Eigen matrix made in Ceres and freed here (GradientChecker's
  # ProbeResults) reads before the block. glibc's and ASan's malloc both align to 16
  # on x86-64 / aarch64, so tell Eigen so and both sides agree again.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cpp/cmake")
include(MavcoreDependencies)
include(MavcoreTargets)

if(MAVCORE_BUILD_TESTS)
  enable_testing()
endif()

add_subdirectory(cpp)

if(MAVCORE_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

if(MAVCORE_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 2.10 CONFIG QUIET)
  if(NOT pybind11_FOUND)
    message(FATAL_ERROR "pybind11 not found: 'pip install pybind11' (or Debian 'pybind11-dev') "
                        "and pass -Dpybind11_DIR=$(python -m pybind11 --cmakedir)")
  endif()
  add_subdirectory(cpp/bindings)
endif()

# Small data the package needs at run time (the default sequence recipe).
if(MAVCORE_BUILD_PYTHON)
  install(FILES data/default_sequence.yaml DESTINATION mavcore/data)
endif()
