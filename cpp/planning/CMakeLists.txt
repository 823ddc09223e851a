mavcore_add_library(planning
  SOURCES dstar_lite.cc
  DEPS mavcore::common)
mavcore_add_gtest(planning_test
  SOURCES dstar_lite_test.cc
  DEPS mavcore::planning)
