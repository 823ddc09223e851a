find_package(ZLIB REQUIRED)
mavcore_add_library(slam
  SOURCES frame.cc map.cc patch.cc epipolar.cc point_culling.cc pose_optimizer.cc scale.cc bundle_adjustment.cc mapper.cc
          tracker.cc system.cc persistence.cc options.cc small_image.cc relocalizer.cc
          remote.cc merge.cc
  DEPS mavcore::features Ceres::ceres opencv_core opencv_imgproc opencv_calib3d opencv_video opencv_features2d
       ZLIB::ZLIB Threads::Threads)
# The ray-cast test room (test_scene.h) for the tests and benchmarks. Never
# instrumented: in the sanitizer trees its renderer took most of the tests' time
# (test_scene.cc), and it is not code under test.
if(MAVCORE_BUILD_TESTS OR MAVCORE_BUILD_BENCHMARKS)
  add_library(mavcore_slam_testing STATIC test_scene.cc)
  target_link_libraries(mavcore_slam_testing PUBLIC mavcore::slam)
  target_compile_options(mavcore_slam_testing PRIVATE -fno-sanitize=all -Wall -Wextra)
endif()
mavcore_add_gtest(slam_test
  SOURCES frame_test.cc pose_optimizer_test.cc scale_test.cc patch_test.cc epipolar_test.cc
          point_culling_test.cc bundle_adjustment_test.cc system_test.cc map_motion_test.cc
          failure_test.cc relocalizer_test.cc merge_test.cc
  DEPS mavcore::slam mavcore_slam_testing Ceres::ceres)
# Concurrent tracking and mapping (two trackers, threaded mapper, saves, the maps
# fed and read concurrently): meant for a
# ThreadSanitizer tree (-DMAVCORE_TSAN=ON), see cpp/slam/README.md.
mavcore_add_gtest(slam_race_test SOURCES race_test.cc DEPS mavcore::slam mavcore_slam_testing
                  mavcore::mapping)
