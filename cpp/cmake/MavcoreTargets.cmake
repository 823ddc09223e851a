# Helpers that keep each capability folder's CMakeLists.txt to a few lines.

# All capability libraries; the extension, the tests and the benchmarks link it.
add_library(mavcore_core INTERFACE)
add_library(mavcore::core ALIAS mavcore_core)

# mavcore_add_library(<area> SOURCES a.cc ... [DEPS target ...])
# creates the static library mavcore_<area> (alias mavcore::<area>) with cpp/ as
# its include root, and adds it to mavcore::core.
function(mavcore_add_library area)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(mavcore_${area} STATIC ${ARG_SOURCES})
  add_library(mavcore::${area} ALIAS mavcore_${area})
  target_include_directories(mavcore_${area} PUBLIC ${PROJECT_SOURCE_DIR}/cpp)
  target_link_libraries(mavcore_${area} PUBLIC ${ARG_DEPS})
  target_compile_options(mavcore_${area} PRIVATE -Wall -Wextra)
  target_link_libraries(mavcore_core INTERFACE mavcore_${area})
endfunction()

# mavcore_add_gtest(<name> SOURCES a_test.cc ... [DEPS target ...])
function(mavcore_add_gtest name)
  if(NOT MAVCORE_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()
