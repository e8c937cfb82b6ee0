// Target profiles and calibration files (lib/target): round trips, the Pose2Sim calibration,
// and errors that name the file and what is wrong.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <vector>

#include <libexif/exif-data.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>
#include <opencv2/videoio.hpp>

#include <Eigen/Geometry>

#include "common/error.h"
#include "target/calibration.h"
#include "target/target_profile.h"
#include "target/photo_exif.h"
#include "target/keyframes.h"
#include "target/learned_inpaint.h"
#include "target/patch_inpaint.h"
#include "target/plate.h"
#include "perception/blazepose.h"
#include "test_data.h"
#include "test_model.h"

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
    if (i == 1) v.appearance = "appearance_01.png";
    p.views.push_back(v);
  }
  p.mainView = 1;
  p.floorAnchor = Eigen::Vector3d(0.2, 0, -0.05);
  p.surfaceOffsets = {0.0f, 0.0123f, -0.02f, 0.08f};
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
  EXPECT_EQ(q.views[0].appearance, "");
  EXPECT_EQ(q.views[1].appearance, "appearance_01.png");
  ASSERT_EQ(q.surfaceOffsets.size(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(q.surfaceOffsets[i], p.surfaceOffsets[i], 1e-4);  // kept to 0.1 mm
  // Broken profiles name the file, and what is wrong.
  {
    std::ifstream in(dir + "/profile.json");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t at = text.find("80", text.find("surface_offsets_mm"));
    ASSERT_NE(at, std::string::npos);
    text.replace(at, 2, "800");  // 80 cm of clothing
    std::ofstream(dir + "/profile.json") << text;
    try {
      loadTargetProfile(dir);
      FAIL();
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("surface_offsets_mm[3] is 800"), std::string::npos) << e.what();
    }
  }
  {  // A view's appearance image is a file of the profile's folder, not a path out of it.
    std::ifstream in(dir + "/profile.json");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string name = "\"appearance_01.png\"";
    text.replace(text.find(name), name.size(), "\"../../etc/passwd\"");
    std::ofstream(dir + "/profile.json") << text;
    try {
      loadTargetProfile(dir);
      FAIL();
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("views[1]: appearance must name a file in the profile's folder"), std::string::npos)
          << e.what();
    }
  }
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

namespace {

// A JPEG with an EXIF block holding the given 35 mm equivalent focal length (libexif writes it,
// as a camera would, in an APP1 segment after the start of image).
std::string jpegWithFocal35(const std::string& name, int width, int height, int focal35) {
  ExifData* exif = exif_data_new();
  exif_data_set_byte_order(exif, EXIF_BYTE_ORDER_INTEL);
  ExifEntry* e = exif_entry_new();
  exif_content_add_entry(exif->ifd[EXIF_IFD_EXIF], e);
  exif_entry_initialize(e, EXIF_TAG_FOCAL_LENGTH_IN_35MM_FILM);
  exif_set_short(e->data, EXIF_BYTE_ORDER_INTEL, static_cast<ExifShort>(focal35));
  exif_entry_unref(e);
  unsigned char* block = nullptr;
  unsigned int size = 0;
  exif_data_save_data(exif, &block, &size);
  exif_data_unref(exif);
  std::vector<unsigned char> jpeg;
  cv::imencode(".jpg", cv::Mat(height, width, CV_8UC3, cv::Scalar(90, 120, 150)), jpeg);
  std::vector<unsigned char> out(jpeg.begin(), jpeg.begin() + 2);  // SOI
  out.push_back(0xFF);
  out.push_back(0xE1);
  out.push_back(static_cast<unsigned char>((size + 2) >> 8));
  out.push_back(static_cast<unsigned char>((size + 2) & 0xFF));
  out.insert(out.end(), block, block + size);
  out.insert(out.end(), jpeg.begin() + 2, jpeg.end());
  free(block);
  const std::string path = writeTemp(name, std::string(out.begin(), out.end()));
  return path;
}

}  // namespace

TEST(PhotoExif, FocalLengthFromThe35mmEquivalent) {
  // A phone's 26 mm equivalent on a 3000x4000 portrait photo: 26 / 43.27 of the 5000 px diagonal.
  const std::string photo = jpegWithFocal35("exif26.jpg", 300, 400, 26);
  const auto f = at::exifFocalPixels(photo, 3000, 4000);
  ASSERT_TRUE(f.has_value());
  EXPECT_NEAR(*f, 26.0 * 5000.0 / std::hypot(36.0, 24.0), 0.5);
  EXPECT_NEAR(*at::exifFocalPixels(photo, 4000, 3000), *f, 1e-9);  // either orientation
  EXPECT_FALSE(at::exifFocalPixels(jpegWithFocal35("exif1.jpg", 300, 400, 1), 300, 400));  // implausible
  std::vector<unsigned char> plain;
  cv::imencode(".jpg", cv::Mat(40, 30, CV_8UC3, cv::Scalar(1, 2, 3)), plain);
  EXPECT_FALSE(at::exifFocalPixelsFromData(plain.data(), plain.size(), 30, 40));
  EXPECT_FALSE(at::exifFocalPixels("/no/such/photo.jpg", 30, 40));
  const std::string junk(1000, '\xff');
  EXPECT_FALSE(at::exifFocalPixelsFromData(reinterpret_cast<const unsigned char*>(junk.data()), junk.size(), 30, 40));
}

namespace {
// A room: a smooth gradient with stripes, and a person-sized block standing in it.
cv::Mat room(int w, int h) {
  cv::Mat m(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      m.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(40 + 150 * x / w), static_cast<uchar>(60 + 100 * y / h),
                                        (x / 16) % 2 ? 200 : 120);
  return m;
}
}  // namespace

TEST(Plate, EveryMethodFillsOnlyTheHoleAndTeleaOnTheHolesNeighbourhoodIsTeleaOnTheFrame) {
  const cv::Mat empty = room(320, 240);
  cv::Mat photo = empty.clone(), hole = cv::Mat::zeros(empty.size(), CV_8U);
  const cv::Rect person(140, 60, 40, 120);
  photo(person).setTo(cv::Scalar(250, 250, 250));
  hole(person).setTo(255);
  for (PlateInpaint m : {PlateInpaint::Telea, PlateInpaint::NavierStokes, PlateInpaint::ShiftMap, PlateInpaint::FsrFast}) {
    const cv::Mat plate = inpaintPlate(photo, hole, m);
    // Outside the hole the photo is kept exactly; inside, the white person is gone.
    cv::Mat outside;
    cv::absdiff(plate, photo, outside);
    outside.setTo(cv::Scalar::all(0), hole);
    EXPECT_EQ(cv::countNonZero(outside.reshape(1)), 0) << plateInpaintName(m);
    const cv::Scalar inside = cv::mean(plate(person));
    EXPECT_LT(inside[0], 230) << plateInpaintName(m) << ": the person is still there";
    cv::Mat err;
    cv::absdiff(plate(person), empty(person), err);
    EXPECT_LT(cv::mean(err)[0], 60) << plateInpaintName(m);
  }
  // The crop changes nothing for Telea: it draws on 7 pixels around the hole.
  cv::Mat whole;
  cv::inpaint(photo, hole, whole, 7, cv::INPAINT_TELEA);
  cv::Mat d;
  cv::absdiff(whole, inpaintPlate(photo, hole, PlateInpaint::Telea), d);
  double most;
  cv::minMaxLoc(d.reshape(1), nullptr, &most);
  EXPECT_LE(most, 1.0);
  EXPECT_THROW(inpaintPlate(photo, hole(cv::Rect(0, 0, 10, 10)).clone()), std::invalid_argument);
}

TEST(Plate, TheMedianOfTheFramesWhereNobodyStandsIsTheRoom) {
  const cv::Mat empty = room(160, 120);
  std::vector<cv::Mat> frames, covered;
  cv::RNG rng(3);
  for (int i = 0; i < 9; ++i) {
    // A person walking across, and sensor noise.
    cv::Mat f = empty.clone(), c = cv::Mat::zeros(empty.size(), CV_8U);
    const cv::Rect person(10 + 15 * i, 20, 20, 80);
    f(person).setTo(cv::Scalar(250, 20, 20));
    c(person).setTo(255);
    cv::Mat noise(f.size(), CV_8SC3);
    rng.fill(noise, cv::RNG::UNIFORM, -3, 4);
    cv::add(f, noise, f, cv::noArray(), CV_8UC3);
    frames.push_back(f), covered.push_back(c);
  }
  const MedianBackground b = medianBackground(frames, covered, 3);
  EXPECT_EQ(cv::countNonZero(b.seen), 160 * 120) << "every pixel is clear in at least 3 frames";
  cv::Mat err;
  cv::absdiff(b.plate, empty, err);
  double most;
  cv::minMaxLoc(err.reshape(1), nullptr, &most);
  EXPECT_LE(most, 3.0) << "no ghost of the walker";
  // Pixels that too few frames show are left out, not guessed.
  const MedianBackground strict = medianBackground(frames, covered, 9);
  EXPECT_LT(cv::countNonZero(strict.seen), 160 * 120);
  EXPECT_EQ(strict.plate.at<cv::Vec3b>(50, 25), cv::Vec3b(0, 0, 0));
  EXPECT_THROW(medianBackground(frames, std::vector<cv::Mat>(frames.size() - 1)), std::invalid_argument);
}

// A Pose2Sim camera's frame 0 as the target's photo, and the empty room (the median of its frames
// where the man is not) as the photo of the empty scene: taken as it is, and as another shot
// would give it (closer, turned a little, smaller, darker and warmer). Either way the plate behind
// him is the room, far nearer than his place inpainted; a photo of another place is refused.
namespace {
// Pose2Sim cam01 at half size, every third frame of its 100: the frames (RGB), the man's mask in
// frame 0, and the room: the median of the frames where he is not (his mask grown by 20 px).
struct Cam01Room {
  std::vector<cv::Mat> frames;
  cv::Mat person;
  MedianBackground room;
};
void cam01Room(const std::string& video, Cam01Room& out) {
  cv::VideoCapture capture(video);
  ASSERT_TRUE(capture.isOpened());
  PoseTrackerOptions o;
  o.mask = true;
  o.smoothing = false;
  PoseTracker tracker(BlazePoseFiles::in(testPoseModelDir(), BlazePoseVariant::Full), o);
  std::vector<cv::Mat> covered;
  cv::Mat bgr;
  for (int i = 0; i < 100 && capture.read(bgr); ++i) {
    if (i % 3) continue;
    cv::Mat rgb;
    cv::resize(bgr, bgr, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    const PoseLandmarks l = tracker.process(rgb, i / 60.0);
    ASSERT_TRUE(l.found) << "frame " << i;
    cv::Mat c = l.mask > 0.5;
    if (i == 0) out.person = c.clone();
    cv::dilate(c, c, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(41, 41)));
    out.frames.push_back(rgb), covered.push_back(c);
  }
  out.room = medianBackground(out.frames, covered, 3);
}
}  // namespace

TEST(Plate, AnEmptyScenesPhotoIsAlignedAndColourMatchedBehindThePerson) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(video, "multiview/pose2sim_single/videos/cam01.mp4");
  AT_DATA_FILE(elsewhere, "images/coco_skier/000000000785.jpg");
  Cam01Room r;
  cam01Room(video, r);
  if (HasFatalFailure()) return;
  const auto& [frames, person, room] = r;
  ASSERT_GE(frames.size(), 30u);
  const cv::Mat empty = inpaintPlate(room.plate, room.seen == 0);
  const cv::Mat& photo = frames[0];
  // Judged where he stands in frame 0 and the other frames show the room.
  cv::Mat hole;
  cv::dilate(person, hole, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(21, 21)));
  const cv::Mat judged = hole & room.seen;
  ASSERT_GT(cv::countNonZero(judged), 5000);
  const auto error = [&](const cv::Mat& plate) {
    cv::Mat d;
    cv::absdiff(plate, room.plate, d);
    const cv::Scalar e = cv::mean(d, judged);
    return (e[0] + e[1] + e[2]) / 3;
  };
  const double inpainted = error(inpaintPlate(photo, hole));

  const EmptyPlate same = plateFromEmptyPhoto(photo, person, empty, "empty.jpg");
  std::vector<cv::Point2f> corners = {{0, 0}, {float(photo.cols), float(photo.rows)}}, landed;
  cv::perspectiveTransform(corners, landed, same.homography);
  EXPECT_LT(cv::norm(landed[0] - corners[0]), 3.0);
  EXPECT_LT(cv::norm(landed[1] - corners[1]), 3.0);
  EXPECT_TRUE(same.warnings.empty());
  cv::Mat outside;
  cv::absdiff(same.plate, photo, outside);
  double most = 0;
  cv::Mat far;
  cv::dilate(hole, far, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(61, 61)));
  std::vector<cv::Mat> outsideChannels;
  cv::split(outside, outsideChannels);
  cv::minMaxLoc(cv::max(cv::max(outsideChannels[0], outsideChannels[1]), outsideChannels[2]), nullptr, &most, nullptr, nullptr,
                far == 0);

  // Another shot: 15% closer, turned 3 degrees, at 3/4 of the size, darker and warmer.
  const cv::Point2f centre(empty.cols / 2.0f, empty.rows / 2.0f);
  cv::Mat shot, turn = cv::getRotationMatrix2D(centre, 3.0, 1.15);
  cv::warpAffine(empty, shot, turn, empty.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  cv::resize(shot, shot, cv::Size(), 0.75, 0.75, cv::INTER_AREA);
  shot.convertTo(shot, CV_8UC3, 0.8, 10);
  std::vector<cv::Mat> c3;
  cv::split(shot, c3);
  c3[0] += cv::Scalar(12);
  cv::merge(c3, shot);
  const EmptyPlate other = plateFromEmptyPhoto(photo, person, shot, "other.jpg");
  std::printf("plate behind the man: mean error %.1f (same shot, %d of %d features), %.1f (another shot, %d of %d), %.1f inpainted; "
              "outside him at most %.0f levels changed\n",
              error(same.plate), same.inliers, same.matches, error(other.plate), other.inliers, other.matches, inpainted, most);
  EXPECT_LT(error(same.plate), 0.5 * inpainted);
  EXPECT_LT(error(other.plate), 0.6 * inpainted);
  EXPECT_LE(most, 0.0);  // the photo itself away from him
  ASSERT_FALSE(other.warnings.empty());
  EXPECT_NE(other.warnings[0].find("other.jpg"), std::string::npos);

  // A photo of somewhere else.
  cv::Mat snow = cv::imread(elsewhere);
  cv::cvtColor(snow, snow, cv::COLOR_BGR2RGB);
  try {
    plateFromEmptyPhoto(photo, person, snow, elsewhere);
    ADD_FAILURE() << "a photo of another place was taken";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(elsewhere), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("match"), std::string::npos) << e.what();
  }
  cv::Mat look;
  cv::hconcat(std::vector<cv::Mat>{photo, inpaintPlate(photo, hole), other.plate}, look);
  cv::cvtColor(look, look, cv::COLOR_RGB2BGR);
  cv::resize(look, look, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  cv::imwrite("plate_from_empty_photo.jpg", look);
}

// The man's place in Pose2Sim cam01's frame 0 (half size), filled by the learned completion and by
// Telea's diffusion, judged against the room the other frames show there. Both are far from the
// truth where it holds what nothing around the hole tells (the skeleton model behind him), so the
// error alone does not choose; the detail does: Telea's smear has a third of the room's gradient
// there, the learned completion most of it (windows, cabinets, the platform's edges go on).
TEST(Plate, ALearnedCompletionFillsAPersonsPlaceWithTheRoomWhereTeleaSmearsIt) {
  NEED_POSE_MODELS();
  AT_DATA_FILE(video, "multiview/pose2sim_single/videos/cam01.mp4");
  try {
    LearnedInpainter("/no/such/dir/migan.onnx");
    ADD_FAILURE() << "a missing network was taken";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/no/such/dir/migan.onnx"), std::string::npos) << e.what();
  }
  const std::string network = LearnedInpainter::fileIn(testPoseModelDir());
  if (!std::ifstream(network).good()) GTEST_SKIP() << network << ": no inpainting network (scripts/setup fetches MI-GAN)";
  Cam01Room r;
  cam01Room(video, r);
  if (HasFatalFailure()) return;
  const auto& [frames, person, room] = r;
  const cv::Mat& photo = frames[0];
  cv::Mat hole;
  cv::dilate(person, hole, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(21, 21)));
  const cv::Mat judged = hole & room.seen;
  ASSERT_GT(cv::countNonZero(judged), 5000);
  const auto detail = [&](const cv::Mat& rgb) {
    cv::Mat grey, gx, gy, magnitude;
    cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
    cv::Sobel(grey, gx, CV_32F, 1, 0);
    cv::Sobel(grey, gy, CV_32F, 0, 1);
    cv::magnitude(gx, gy, magnitude);
    return cv::mean(magnitude, judged)[0];
  };
  const auto error = [&](const cv::Mat& plate) {
    cv::Mat d;
    cv::absdiff(plate, room.plate, d);
    const cv::Scalar e = cv::mean(d, judged);
    return (e[0] + e[1] + e[2]) / 3;
  };
  LearnedInpainter learned(network);
  const cv::Mat filled = learned.inpaint(photo, hole), smeared = inpaintPlate(photo, hole, PlateInpaint::Telea);
  const double truth = detail(room.plate);
  std::printf("the man's place: detail (gradient against the room's) %.2f learned, %.2f Telea; mean error %.1f vs %.1f\n",
              detail(filled) / truth, detail(smeared) / truth, error(filled), error(smeared));
  EXPECT_GT(detail(filled), 0.5 * truth);
  EXPECT_GT(detail(filled), 2 * detail(smeared));
  EXPECT_LT(error(filled), 1.5 * error(smeared));
  // The man is gone: his place is not his colours (his shorts are dark, the room there light).
  cv::Mat d;
  cv::absdiff(filled, photo, d);
  EXPECT_GT(cv::mean(d, person)[0], 20);
  // Away from the hole the photo is kept exactly.
  cv::Mat near, changed;
  cv::dilate(hole, near, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(15, 15)));
  cv::absdiff(filled, photo, changed);
  std::vector<cv::Mat> channels;
  cv::split(changed, channels);
  EXPECT_EQ(cv::countNonZero((channels[0] | channels[1] | channels[2]) & (near == 0)), 0);
  EXPECT_EQ(cv::norm(filled, learned.inpaint(photo, hole), cv::NORM_INF), 0.0) << "the same input, the same plate";
  cv::Mat look;
  cv::hconcat(std::vector<cv::Mat>{photo, room.plate, smeared, filled}, look);
  cv::cvtColor(look, look, cv::COLOR_RGB2BGR);
  cv::resize(look, look, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  cv::imwrite("plate_learned.jpg", look);
}

// A wall of tiles (straight joints every 16 px) behind a person-shaped hole: the exemplar-based
// completion carries the joints on across the hole, where Telea's diffusion smears them; the
// same input gives the same plate.
TEST(Plate, ExemplarCompletionContinuesTheRoomsStructureWhereDiffusionSmears) {
  cv::Mat wall(160, 200, CV_8UC3, cv::Scalar(200, 180, 150));
  for (int x = 0; x < wall.cols; x += 16) cv::line(wall, {x, 0}, {x, wall.rows - 1}, cv::Scalar(90, 80, 70), 2);
  for (int y = 0; y < wall.rows; y += 16) cv::line(wall, {0, y}, {wall.cols - 1, y}, cv::Scalar(90, 80, 70), 2);
  cv::Mat noisy = wall.clone();
  cv::Mat noise(wall.size(), CV_8SC3);
  cv::RNG(5).fill(noise, cv::RNG::UNIFORM, -4, 5);
  cv::add(wall, noise, noisy, cv::noArray(), CV_8UC3);
  cv::Mat hole = cv::Mat::zeros(wall.size(), CV_8U);
  cv::ellipse(hole, cv::Point(100, 80), cv::Size(22, 50), 0, 0, 360, cv::Scalar(255), cv::FILLED);
  const auto errors = [&](const cv::Mat& plate, double& gradient) {
    cv::Mat d;
    cv::absdiff(plate, wall, d);
    const cv::Scalar e = cv::mean(d, hole);
    cv::Mat pg, wg, gx, gy, hx, hy;
    cv::cvtColor(plate, pg, cv::COLOR_RGB2GRAY);
    cv::cvtColor(wall, wg, cv::COLOR_RGB2GRAY);
    cv::Sobel(pg, gx, CV_32F, 1, 0);
    cv::Sobel(wg, hx, CV_32F, 1, 0);
    cv::Sobel(pg, gy, CV_32F, 0, 1);
    cv::Sobel(wg, hy, CV_32F, 0, 1);
    gradient = cv::mean(cv::abs(gx - hx), hole)[0] + cv::mean(cv::abs(gy - hy), hole)[0];
    return (e[0] + e[1] + e[2]) / 3;
  };
  double telea = 0, exemplar = 0;
  const cv::Mat smeared = inpaintPlate(noisy, hole, PlateInpaint::Telea);
  const cv::Mat completed = patchInpaint(noisy, hole);
  const double teleaError = errors(smeared, telea), exemplarError = errors(completed, exemplar);
  std::printf("tiled wall: mean error %.1f exemplar vs %.1f Telea; gradient error %.1f vs %.1f\n", exemplarError, teleaError,
              exemplar, telea);
  EXPECT_LT(exemplar, 0.7 * telea);
  EXPECT_LT(exemplarError, teleaError);
  cv::Mat changed;
  cv::absdiff(completed, noisy, changed);
  std::vector<cv::Mat> channels;
  cv::split(changed, channels);
  EXPECT_EQ(cv::countNonZero((channels[0] | channels[1] | channels[2]) & (hole == 0)), 0) << "only the hole is filled";
  EXPECT_EQ(cv::norm(completed, patchInpaint(noisy, hole), cv::NORM_INF), 0.0);
  cv::Mat look;
  cv::hconcat(std::vector<cv::Mat>{noisy, smeared, completed}, look);
  cv::imwrite("plate_exemplar_wall.png", look);
  EXPECT_THROW(patchInpaint(noisy, hole(cv::Rect(0, 0, 10, 10)).clone()), std::invalid_argument);
}

TEST(Plate, BackgroundSamplesStayBoundedSpreadOverTheVideoAndTellAMovingCamera) {
  AT_DATA_FILE(video, "multiview/pose2sim_single/videos/cam01.mp4");
  cv::VideoCapture capture(video);
  cv::Mat empty;
  ASSERT_TRUE(capture.read(empty));
  // The lab's upper half (the man stands lower): a real room's texture, for the moving camera.
  cv::resize(empty(cv::Rect(0, 0, empty.cols, empty.rows / 2)), empty, cv::Size(160, 120), 0, 0, cv::INTER_AREA);
  BackgroundSamples fixed(4), moving(4);
  for (int i = 0; i < 37; ++i) {
    cv::Mat f = empty.clone(), c = cv::Mat::zeros(empty.size(), CV_8U);
    const cv::Rect person(10 + 3 * i, 20, 20, 80);
    f(person).setTo(cv::Scalar(250, 20, 20));
    c(person).setTo(255);
    fixed.add(f, c);
    // The same room panned a pixel a frame.
    cv::Mat panned;
    const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, i, 0, 1, 0);
    cv::warpAffine(empty, panned, shift, empty.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
    moving.add(panned, cv::Mat::zeros(empty.size(), CV_8U));
    EXPECT_LE(fixed.size(), 4);
  }
  EXPECT_GE(fixed.size(), 3);
  const MedianBackground plate = fixed.median(2);
  cv::Mat err;
  cv::absdiff(plate.plate, empty, err);
  EXPECT_LT(cv::mean(err, plate.seen)[0], 1.0) << "the walker leaves no ghost";
  // Frames from the whole walk are kept: the walker has left every pixel in at least two.
  EXPECT_GT(cv::countNonZero(plate.seen), 0.95 * 160 * 120);
  EXPECT_LT(fixed.stray(), 1.0);
  EXPECT_GT(moving.stray(), kMovingCameraStray);
  EXPECT_THROW(BackgroundSamples(2), std::invalid_argument);
  EXPECT_THROW(fixed.add(cv::Mat(10, 10, CV_8UC3), cv::Mat(10, 10, CV_8U)), std::invalid_argument);
}

namespace {

ViewDescriptor viewAt(double yaw, double sharpness = 1, double arms = 10) {
  ViewDescriptor d;
  d.yawDegrees = yaw;
  d.limbDegrees = {arms, arms, 5, 5};
  d.sharpness = sharpness;
  return d;
}

}  // namespace

TEST(Keyframes, ATurnKeepsViewsAllAroundAndTheSharpestOfAlikeOnes) {
  KeyframeSelector s(8);
  // Two turns in place, the second one blurred: a frame every 5 degrees.
  for (int turn = 0; turn < 2; ++turn)
    for (int yaw = -180; yaw < 180; yaw += 5) EXPECT_NO_THROW(s.offer(viewAt(yaw, turn ? 0.2 : 0.9)));
  ASSERT_EQ(s.kept().size(), 8u);
  std::vector<double> yaws;
  for (const ViewDescriptor& d : s.kept()) {
    yaws.push_back(d.yawDegrees);
    EXPECT_EQ(d.sharpness, 0.9) << "a blurred frame replaced a sharp one alike";
  }
  std::sort(yaws.begin(), yaws.end());
  for (size_t i = 0; i < yaws.size(); ++i) {
    const double gap = i + 1 < yaws.size() ? yaws[i + 1] - yaws[i] : yaws[0] + 360 - yaws[i];
    EXPECT_GE(gap, 25.0) << "kept views bunch together";
    EXPECT_LE(gap, 70.0) << "a side of the body has no view";
  }
  // A video that stays on one side (a man balancing, facing the camera) spreads its views over
  // his poses: arms down and raised are both kept.
  KeyframeSelector still(8);
  for (int i = 0; i < 100; ++i) still.offer(viewAt(5 * std::sin(i * 0.3), 0.9, 10 + 140 * (0.5 - 0.5 * std::cos(i * 0.1))));
  double lowest = 180, highest = 0;
  for (const ViewDescriptor& d : still.kept()) lowest = std::min(lowest, d.limbDegrees[0]), highest = std::max(highest, d.limbDegrees[0]);
  EXPECT_LT(lowest, 25.0);
  EXPECT_GT(highest, 130.0);
  // While there is room every view stays.
  KeyframeSelector few(3);
  EXPECT_EQ(few.offer(viewAt(0)), 0);
  EXPECT_EQ(few.offer(viewAt(0)), 1);
  EXPECT_EQ(few.offer(viewAt(1)), 2);
  EXPECT_EQ(few.offer(viewAt(0.5, 0.5)), -1) << "alike and blurrier: dropped";
  EXPECT_THROW(KeyframeSelector(0), std::invalid_argument);
  // The order: the sharp, frontal view first, then the farthest.
  const std::vector<int> order = viewOrder({viewAt(90), viewAt(5), viewAt(0, 0.3), viewAt(180), viewAt(100)});
  ASSERT_EQ(order.size(), 5u);
  EXPECT_EQ(order[0], 1);
  EXPECT_EQ(order[1], 3);
  EXPECT_EQ(frameRanges({7, 3, 4, 5, 12, 9, 8}), "3-5, 7-9, 12");
}

TEST(Keyframes, SharpnessTellsABlurredFrameFromASharpOne) {
  AT_DATA_FILE(photo, "images/coco_skier/000000000785.jpg");
  cv::Mat rgb = cv::imread(photo);
  ASSERT_FALSE(rgb.empty());
  cv::cvtColor(rgb, rgb, cv::COLOR_BGR2RGB);
  const cv::Rect all(0, 0, rgb.cols, rgb.rows);
  const double sharp = frameSharpness(rgb, all);
  cv::Mat soft, smeared;
  cv::GaussianBlur(rgb, soft, cv::Size(0, 0), 2.5);
  // Motion blur: a 15-px horizontal streak.
  cv::filter2D(rgb, smeared, -1, cv::Mat::ones(1, 15, CV_32F) / 15.0);
  const double blurred = frameSharpness(soft, all), moved = frameSharpness(smeared, all);
  std::printf("sharpness: photo %.3f, Gaussian 2.5 px %.3f, 15-px motion %.3f\n", sharp, blurred, moved);
  EXPECT_GT(sharp, kBlurredSharpness);
  EXPECT_LT(blurred, kBlurredSharpness);
  EXPECT_LT(moved, kBlurredSharpness);
  // Brighter or darker, the same picture is as sharp.
  cv::Mat dim;
  rgb.convertTo(dim, -1, 0.5);
  EXPECT_NEAR(frameSharpness(dim, all), sharp, 0.08);
  EXPECT_EQ(frameSharpness(cv::Mat(100, 100, CV_8UC3, cv::Scalar(90, 90, 90)), all), 0.0) << "a flat picture";
}

TEST(Keyframes, TheFrameEdgeCutsOffAPersonWhoseLandmarksReachIt) {
  PoseLandmarks l;
  l.found = true;
  for (int i = 0; i < kBlazePoseLandmarks; ++i) {
    l.image[i] = Eigen::Vector3d(300 + (i % 3) * 20, 100 + i * 12, 0);
    l.presence[i] = 0.9;
  }
  EXPECT_FALSE(cutOffByFrameEdge(l, 640, 520));
  EXPECT_TRUE(cutOffByFrameEdge(l, 640, 480)) << "the feet below the frame";
  l.image[0].x() = 636;
  EXPECT_TRUE(cutOffByFrameEdge(l, 640, 520)) << "the nose at the right edge";
  const cv::Rect box = personBox(l, 640, 520);
  EXPECT_LT(box.y, 100);
  EXPECT_GT(box.br().y, 100 + 32 * 12);
}
