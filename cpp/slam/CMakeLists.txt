find_package(ZLIB REQUIRED)
mavcore_add_library(slam
  SOURCES frame.cc map.cc patch.cc pose_optimizer.cc scale.cc bundle_adjustment.cc mapper.cc
          tracker.cc system.cc persistence.cc options.cc small_image.cc relocalizer.cc
  DEPS mavcore::features Ceres::ceres opencv_core opencv_imgproc opencv_calib3d opencv_video opencv_features2d
       ZLIB::ZLIB Threads::Threads)
mavcore_add_gtest(slam_test
  SOURCES pose_optimizer_test.cc scale_test.cc patch_test.cc bundle_adjustment_test.cc system_test.cc
          map_motion_test.cc failure_test.cc relocalizer_test.cc
  DEPS mavcore::slam Ceres::ceres)
# Concurrent tracking and mapping (two trackers, threaded mapper, saves, the maps
# fed and read concurrently): meant for a
# ThreadSanitizer tree (-DMAVCORE_TSAN=ON), see cpp/slam/README.md.
mavcore_add_gtest(slam_race_test SOURCES race_test.cc DEPS mavcore::slam mavcore::mapping)
