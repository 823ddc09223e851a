mavcore_add_library(mapping
  SOURCES subsampling.cc occupancy.cc cube_map.cc
  DEPS mavcore::common opencv_core ${OCTOMAP_LIBRARIES} Threads::Threads)
target_include_directories(mavcore_mapping SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS})
mavcore_add_gtest(mapping_test
  SOURCES subsampling_test.cc occupancy_test.cc cube_map_test.cc
  DEPS mavcore::mapping)
