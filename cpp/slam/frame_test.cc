// ToGray: what the frame pyramid is built from.
#include "slam/frame.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace mavcore::slam {
namespace {

TEST(SlamFrame, ToGrayKeepsGreyAndConvertsRgb) {
  cv::Mat gray(4, 6, CV_8UC1);
  cv::randu(gray, 0, 256);
  const cv::Mat same = ToGray(gray);
  EXPECT_EQ(same.data, gray.data);  // no copy
  // Pure red, green and blue pixels in RGB order: the ITU-R 601 luma weights
  // 0.299, 0.587, 0.114 of 255, rounded.
  cv::Mat rgb(1, 3, CV_8UC3, cv::Scalar(0, 0, 0));
  rgb.at<cv::Vec3b>(0, 0) = {255, 0, 0};
  rgb.at<cv::Vec3b>(0, 1) = {0, 255, 0};
  rgb.at<cv::Vec3b>(0, 2) = {0, 0, 255};
  const cv::Mat luma = ToGray(rgb);
  ASSERT_EQ(luma.type(), CV_8UC1);
  ASSERT_EQ(luma.size(), rgb.size());
  EXPECT_EQ(luma.at<uint8_t>(0, 0), 76);
  EXPECT_EQ(luma.at<uint8_t>(0, 1), 150);
  EXPECT_EQ(luma.at<uint8_t>(0, 2), 29);
}

TEST(SlamFrame, ToGrayRejectsOtherImages) {
  EXPECT_THROW(ToGray(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(ToGray(cv::Mat(4, 6, CV_8UC4, cv::Scalar::all(1))), std::invalid_argument);
  EXPECT_THROW(ToGray(cv::Mat(4, 6, CV_8UC2, cv::Scalar::all(1))), std::invalid_argument);
  EXPECT_THROW(ToGray(cv::Mat(4, 6, CV_16UC1, cv::Scalar::all(1))), std::invalid_argument);
  EXPECT_THROW(ToGray(cv::Mat(4, 6, CV_32FC3, cv::Scalar::all(1))), std::invalid_argument);
}

}  // namespace
}  // namespace mavcore::slam
