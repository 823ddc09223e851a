mavcore_add_library(features
  SOURCES corners.cc
  DEPS mavcore::common opencv_core opencv_imgproc opencv_features2d)
mavcore_add_gtest(features_test SOURCES corners_test.cc DEPS mavcore::features)
