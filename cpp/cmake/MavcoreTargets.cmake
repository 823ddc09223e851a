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
# One ctest test per gtest test (discovered), or with MAVCORE_TEST_SHARDS=N one per
# shard of the whole binary: the tests of a shard share one process, so the fixtures
# they share (the ray-cast rooms) are built once per shard instead of once per test
# (what makes the sanitizer trees affordable).
set(MAVCORE_TEST_SHARDS 0 CACHE STRING "ctest runs each gtest binary as this many shards (0: one test each)")
function(mavcore_add_gtest name)
  if(NOT MAVCORE_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  if(MAVCORE_TEST_SHARDS GREATER 0)
    math(EXPR last "${MAVCORE_TEST_SHARDS} - 1")
    foreach(shard RANGE ${last})
      add_test(NAME ${name}/shard${shard} COMMAND ${name} --gtest_brief=1)
      set_tests_properties(${name}/shard${shard} PROPERTIES ENVIRONMENT
        "GTEST_TOTAL_SHARDS=${MAVCORE_TEST_SHARDS};GTEST_SHARD_INDEX=${shard}")
    endforeach()
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
  endif()
endfunction()
