// Target profiles and calibration files (lib/target): round trips, the Pose2Sim calibration,
// and errors that name the file and what is wrong.
#include <gtest/gtest.h>

#include <filesystem>

#include <Eigen/Geometry>

#include "common/error.h"
#include "target/calibration.h"
#include "target/target_profile.h"
#include "test_data.h"

using namespace at;

TEST(Calibration, ReadsThePose2SimCameras) {
  AT_DATA_FILE(toml, "multiview/pose2sim_single/calibration/Calib_cams01-03.toml");
  const auto cameras = readCalibration(toml);
  ASSERT_EQ(cameras.size(), 3u);  // [metadata] is not a camera
  const CalibratedCamera& c = calibratedCamera(cameras, "cam02", toml);
  EXPECT_EQ(c.camera.width, 1088);
  EXPECT_EQ(c.camera.height, 1920);
  EXPECT_NEAR(c.camera.K(0, 0), 1673.7296, 1e-3);
  EXPECT_NEAR(c.camera.K(1, 2), 963.2259, 1e-3);
  EXPECT_NEAR((c.camera.R * c.camera.R.transpose() - Eigen::Matrix3d::Identity()).norm(), 0, 1e-9);
  EXPECT_NEAR(c.camera.t.z(), 3.0675519, 1e-6);
  EXPECT_EQ(c.distortion.size(), 4u);
  EXPECT_FALSE(c.fisheye);
  // The three cameras stand around the same spot, 3 to 5 m from the world origin.
  for (const auto& cam : cameras) {
    const double d = cam.camera.centre().norm();
    EXPECT_GT(d, 2.0) << cam.name;
    EXPECT_LT(d, 6.0) << cam.name;
  }
  // Turned Y-up, the cameras look at the same pixels: a lab point and its Y-up image agree.
  auto turned = cameras;
  calibrationToYUp(turned);
  const Eigen::Vector3d lab(0.3, -0.2, 1.0), ours(lab.y(), lab.z(), lab.x());
  EXPECT_NEAR((cameras[0].camera.project(lab) - turned[0].camera.project(ours)).norm(), 0, 1e-9);
  EXPECT_GT(turned[0].camera.centre().y(), 0.5) << "cameras stand above the floor";
  try {
    calibratedCamera(cameras, "cam09", toml);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cam01, cam02, cam03"), std::string::npos) << e.what();
  }
}

TEST(Calibration, BadFilesNameWhatIsWrong) {
  const std::string broken = writeTemp("broken.toml", "[cam01]\nsize = [10, 10\n");
  EXPECT_THROW(readCalibration(broken), InputError);
  const std::string noRotation = writeTemp("norot.toml", "[cam01]\nsize = [10, 10]\nmatrix = [[1,0,5],[0,1,5],[0,0,1]]\ntranslation = [0,0,1]\n");
  try {
    readCalibration(noRotation);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("[cam01]: rotation"), std::string::npos) << e.what();
  }
  EXPECT_THROW(readCalibration(writeTemp("empty.toml", "[metadata]\nerror = 0.0\n")), InputError);
  EXPECT_THROW(readCalibration("/no/such/calibration.toml"), InputError);
}

TEST(TargetProfile, RoundTripsAndRejectsBrokenFiles) {
  TargetProfile p;
  p.bodyModel = "makehuman-hm08";
  p.shape = {0.5, 0.7, 0.2};
  p.boneLengths = {{"left_knee", 0.43}, {"right_knee", 0.44}};
  for (int i = 0; i < 2; ++i) {
    TargetView v;
    v.name = "cam0" + std::to_string(i + 1);
    v.photo = v.name + ".jpg";
    v.camera.width = 1088;
    v.camera.height = 1920;
    v.camera.K << 1600, 0, 540, 0, 1600, 960, 0, 0, 1;
    v.camera.R = Eigen::AngleAxisd(0.3 * (i + 1), Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
    v.camera.t = Eigen::Vector3d(0.1, 0.9, 3 + i);
    v.pose[18] = Eigen::Vector3d(0, -0.4 * (i + 1), 0);
    v.translation = Eigen::Vector3d(0.2, 0.95, -0.1);
    p.views.push_back(v);
  }
  p.mainView = 1;
  p.floorAnchor = Eigen::Vector3d(0.2, 0, -0.05);
  const std::string dir = writeTemp("person.target", "") + ".d";
  saveTargetProfile(p, dir);
  const TargetProfile q = loadTargetProfile(dir);
  EXPECT_EQ(q.bodyModel, p.bodyModel);
  EXPECT_EQ(q.shape, p.shape);
  EXPECT_EQ(q.boneLengths, p.boneLengths);
  ASSERT_EQ(q.views.size(), 2u);
  EXPECT_EQ(q.mainView, 1);
  EXPECT_EQ(q.views[1].name, "cam02");
  EXPECT_NEAR((q.views[1].camera.R - p.views[1].camera.R).norm(), 0, 1e-12);
  EXPECT_NEAR((q.views[1].camera.K - p.views[1].camera.K).norm(), 0, 1e-12);
  EXPECT_NEAR((q.views[0].pose[18] - p.views[0].pose[18]).norm(), 0, 1e-12);
  EXPECT_NEAR((q.floorAnchor - p.floorAnchor).norm(), 0, 1e-12);
  EXPECT_EQ(q.texture, "texture.png");
  // Broken profiles name the file.
  std::ofstream(dir + "/profile.json") << R"({"format": "actiontransfer.target", "body_model": "x", "shape": [], "views": [], "floor_anchor": [0,0,0]})";
  try {
    loadTargetProfile(dir);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("profile.json"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("main_view"), std::string::npos) << e.what();
  }
  EXPECT_THROW(loadTargetProfile("/no/such.target"), InputError);
  std::filesystem::remove_all(dir);
}
