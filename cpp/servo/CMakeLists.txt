mavcore_add_library(servo
  SOURCES cylinder_tracker.cc
  DEPS mavcore::common opencv_core opencv_imgproc ${VISP_LIBRARIES})
mavcore_add_gtest(servo_test SOURCES cylinder_tracker_test.cc DEPS mavcore::servo)
target_include_directories(mavcore_servo SYSTEM PUBLIC ${VISP_INCLUDE_DIRS})
