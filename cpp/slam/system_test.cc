// End-to-end tests on the ray-cast textured room (exact images and depth).
#include "slam/system.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <iterator>

#include "slam/test_scene.h"

namespace mavcore::slam {
namespace {

using Sequence = testing::RenderedSequence;

const Sequence& Room90() {
  static const Sequence seq = testing::RenderSequence(testing::SwayTrajectory(90, 1.5));
  return seq;
}

SlamOptions Options(DepthMode mode) {
  SlamOptions o;
  o.mode = mode;
  o.mapper.synchronous = true;  // deterministic
  return o;
}

std::vector<TrackingResult> TrackFrames(SlamSystem& slam, const Sequence& seq, size_t begin,
                                        size_t end) {
  std::vector<TrackingResult> out;
  for (size_t i = begin; i < end; ++i)
    out.push_back(slam.Track(seq.gray[i], seq.depth[i], i / 30.0));
  return out;
}

double Ate(const std::vector<TrackingResult>& results, const std::vector<Pose>& truth, int* ok) {
  std::vector<Pose> est, gt;
  *ok = 0;
  for (size_t i = 0; i < results.size(); ++i) {
    if (results[i].state != TrackingState::kOk) continue;
    ++*ok;
    est.push_back(results[i].T_world_cam);
    gt.push_back(truth[i]);
  }
  return est.empty() ? 1e9 : testing::TranslationRmse(est, gt);
}

class SlamDepthModes : public ::testing::TestWithParam<DepthMode> {};

// Depth from the first frame only leaves the monocular scale drift of the
// triangulated points (thesis Table 3.2, first column): a looser bound there.
double AteBound(DepthMode mode) { return mode == DepthMode::kDepthFirstFrame ? 0.015 : 0.005; }

TEST_P(SlamDepthModes, NoiseFreeRoomIsTrackedWithinBound) {
  const Sequence& seq = Room90();
  SlamSystem slam(testing::TestCamera(), Options(GetParam()));
  const auto results = TrackFrames(slam, seq, 0, seq.gray.size());
  int ok = 0;
  const double ate = Ate(results, seq.truth, &ok);
  EXPECT_EQ(ok, static_cast<int>(seq.gray.size()));
  EXPECT_LT(ate, AteBound(GetParam())) << DepthModeName(GetParam());
  EXPECT_GT(slam.mapper_stats().keyframes_processed, 2);
  // Covariance is a symmetric positive-definite 6x6 with sub-centimetre position sigma.
  const auto& cov = results.back().covariance;
  EXPECT_LT((cov - cov.transpose()).norm(), 1e-9 * cov.norm());
  EXPECT_GT(cov.llt().matrixLLT().diagonal().minCoeff(), 0.0);
  EXPECT_LT(std::sqrt(cov(0, 0)), 0.01);
}

INSTANTIATE_TEST_SUITE_P(Slam, SlamDepthModes,
                         ::testing::Values(DepthMode::kRgbd, DepthMode::kDepthEveryFrame,
                                           DepthMode::kDepthFirstFrame),
                         [](const auto& info) {
                           std::string name = DepthModeName(info.param);
                           for (char& c : name) c = c == '-' ? '_' : c;
                           return name;
                         });

TEST(Slam, AlgorithmOneScaleIsOneOnAMetricMap) {
  const Sequence& seq = Room90();
  SlamSystem slam(testing::TestCamera(), Options(DepthMode::kDepthEveryFrame));
  const auto results = TrackFrames(slam, seq, 0, 30);
  for (size_t i = 1; i < results.size(); ++i) {
    ASSERT_EQ(results[i].state, TrackingState::kOk);
    EXPECT_NEAR(results[i].scale, 1.0, 0.01) << "frame " << i;
  }
}

TEST(Slam, BlackFramesAreReportedLost) {
  const Sequence& seq = Room90();
  SlamSystem slam(testing::TestCamera(), Options(DepthMode::kRgbd));
  TrackFrames(slam, seq, 0, 10);
  const cv::Mat black(480, 640, CV_8UC1, cv::Scalar(0));
  const cv::Mat no_depth(480, 640, CV_32FC1, cv::Scalar(0));
  for (int i = 0; i < 3; ++i) {
    const TrackingResult r = slam.Track(black, no_depth, 1.0 + i);
    EXPECT_EQ(r.state, TrackingState::kLost);
    EXPECT_EQ(r.inliers, 0);
    EXPECT_GT(r.covariance(0, 0), 1.0);  // no information, and saying so
  }
}

TEST(Slam, BlackFirstFrameDoesNotInitialize) {
  SlamSystem slam(testing::TestCamera(), Options(DepthMode::kRgbd));
  const cv::Mat black(480, 640, CV_8UC1, cv::Scalar(0));
  const cv::Mat depth(480, 640, CV_32FC1, cv::Scalar(2.0f));
  EXPECT_EQ(slam.Track(black, depth, 0.0).state, TrackingState::kNotInitialized);
}

TEST(Slam, BadInputIsAnError) {
  SlamSystem slam(testing::TestCamera(), Options(DepthMode::kRgbd));
  const cv::Mat small(240, 320, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(slam.Track(small, cv::Mat(), 0.0), std::invalid_argument);
  const Sequence& seq = Room90();
  EXPECT_THROW(slam.Track(seq.gray[0], cv::Mat(), 0.0), std::invalid_argument);  // no depth in rgbd
  slam.Track(seq.gray[0], seq.depth[0], 1.0);
  EXPECT_THROW(slam.Track(seq.gray[1], seq.depth[1], 0.5),
               std::invalid_argument);  // time goes back
  EXPECT_THROW(ParseDepthMode("stereo"), std::invalid_argument);
}

TEST(Slam, MonocularTrajectoryMatchesUpToScale) {
  const Sequence& seq = Room90();
  SlamSystem slam(testing::TestCamera(), Options(DepthMode::kMono));
  const auto results = TrackFrames(slam, seq, 0, seq.gray.size());
  std::vector<Eigen::Vector3d> est, gt;
  for (size_t i = 0; i < results.size(); ++i) {
    if (results[i].state != TrackingState::kOk) continue;
    est.push_back(results[i].T_world_cam.translation());
    gt.push_back(seq.truth[i].translation());
  }
  ASSERT_GT(est.size(), seq.gray.size() / 2);
  Eigen::Matrix3Xd a(3, est.size()), b(3, est.size());
  for (size_t i = 0; i < est.size(); ++i) {
    a.col(i) = est[i];
    b.col(i) = gt[i];
  }
  const Eigen::Matrix4d S = Eigen::umeyama(a, b, true);  // Sim(3) alignment
  double sum = 0;
  for (size_t i = 0; i < est.size(); ++i) {
    sum +=
        ((S.topLeftCorner<3, 3>() * a.col(i) + S.topRightCorner<3, 1>()) - b.col(i)).squaredNorm();
  }
  EXPECT_LT(std::sqrt(sum / est.size()), 0.02);
}

TEST(Slam, SaveLoadContinueGivesTheSamePoses) {
  const Sequence& seq = Room90();
  const std::string path = ::testing::TempDir() + "/slam_test_map.mavmap";
  SlamSystem slam(testing::TestCamera(), Options(DepthMode::kRgbd));
  TrackFrames(slam, seq, 0, 45);
  slam.Save(path, "mode: rgbd");
  const auto continued = TrackFrames(slam, seq, 45, 70);
  EXPECT_EQ(SlamSystem::ReadMetadata(path), "mode: rgbd");
  auto loaded = SlamSystem::Load(path, Options(DepthMode::kRgbd));
  {
    auto a = slam.map()->ReadLock();
    auto b = loaded->map()->ReadLock();
    EXPECT_GT(loaded->map()->points.size(), 100u);
  }
  const auto replayed = TrackFrames(*loaded, seq, 45, 70);
  ASSERT_EQ(continued.size(), replayed.size());
  for (size_t i = 0; i < continued.size(); ++i) {
    EXPECT_EQ(replayed[i].state, TrackingState::kOk);
    EXPECT_LT((continued[i].T_world_cam.matrix() - replayed[i].T_world_cam.matrix()).norm(), 1e-9)
        << i;
  }
  std::remove(path.c_str());
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
void WriteAll(const std::string& path, const std::string& data) {
  std::ofstream(path, std::ios::binary) << data;
}

TEST(Slam, BrokenMapFilesAreClearErrors) {
  const Sequence& seq = Room90();
  const std::string path = ::testing::TempDir() + "/slam_test_broken.mavmap";
  SlamSystem slam(testing::TestCamera(), Options(DepthMode::kRgbd));
  TrackFrames(slam, seq, 0, 5);
  slam.Save(path);
  const std::string good = ReadAll(path);
  auto expect_error = [&](const std::string& data, const std::string& needle) {
    WriteAll(path, data);
    try {
      SlamSystem::Load(path, Options(DepthMode::kRgbd));
      ADD_FAILURE() << "no error for " << needle;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  };
  expect_error(good.substr(0, good.size() / 2), "truncated");
  std::string flipped = good;
  flipped[good.size() / 2] ^= 0x5a;
  expect_error(flipped, "checksum");
  std::string version = good;
  version[8] = 9;
  expect_error(version, "version 9");
  expect_error("hello", "not a mavcore map");
  WriteAll(path, good);
  EXPECT_THROW(SlamSystem::Load(path, Options(DepthMode::kMono)),
               std::runtime_error);  // other mode
  std::remove(path.c_str());
  EXPECT_THROW(SlamSystem::Load(path, Options(DepthMode::kRgbd)), std::runtime_error);  // missing
}

}  // namespace
}  // namespace mavcore::slam
