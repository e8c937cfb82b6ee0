// A photo -> pose and camera (lib/fit/view_fit) on the COCO skier: the fitted body, drawn
// through the fitted camera, lies on the person (joints and silhouette); with a known camera the
// same body lands in that camera's world.
#include <gtest/gtest.h>

#include <cstdlib>
#include <map>

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "render/body_framing.h"
#include "fit/correction_smoother.h"
#include "fit/pose_prior.h"
#include "fit/shape_fit.h"
#include "fit/silhouette_match.h"
#include "fit/silhouette_pose.h"
#include "fit/surface_offsets.h"
#include "fit/view_fit.h"
#include "perception/blazepose.h"
#include "render/gl_context.h"
#include "render/mesh_renderer.h"
#include "target/target_builder.h"
#include "test_data.h"
#include "test_model.h"

using namespace at;

TEST(ViewFit, SkierPoseAndCameraLieOnThePhoto) {
  NEED_MODEL();
  NEED_POSE_MODELS();
  AT_DATA_FILE(image, "images/coco_skier/000000000785.jpg");
  cv::Mat bgr = cv::imread(image), rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  PoseTrackerOptions to;
  to.mask = true;
  PoseTracker tracker(BlazePoseFiles::in(testPoseModelDir(), BlazePoseVariant::Full), to);
  const PoseLandmarks l = tracker.process(rgb, 0);
  ASSERT_TRUE(l.found);
  const BodyModel& m = testModel();
  const char* priorPath = std::getenv("ACTIONTRANSFER_PRIOR");
  std::unique_ptr<PosePrior> prior;
  if (priorPath && fileExists(priorPath)) prior = std::make_unique<PosePrior>(loadPosePrior(priorPath));
  ViewFitOptions o;
  o.prior = prior.get();
  const ViewFit fit = fitView(m, m.defaultShape(), l, rgb.cols, rgb.rows, std::nullopt, o);
  std::printf("skier view fit: %d joints, reprojection RMS %.1f px, camera %.2f m away\n", fit.jointsUsed,
              fit.reprojectionRms, fit.camera.toCamera(fit.translation + Eigen::Vector3d(0, 0.9, 0)).z());
  EXPECT_GE(fit.jointsUsed, 10);
  EXPECT_LT(fit.reprojectionRms, 15.0);  // the person is about 350 px tall

  auto context = createGlContext(GlBackend::Auto);
  MeshRenderer renderer(*context, m, m.defaultShape());
  RenderSettings rs;
  rs.mode = RenderMode::Mask;
  const cv::Mat mask = renderer.render(fit.pose, fit.translation, fit.camera, rs);
  std::vector<cv::Mat> ch;
  cv::split(mask, ch);
  const cv::Mat model = ch[3] > 128, person = l.mask > 0.5;
  const double iou = static_cast<double>(cv::countNonZero(model & person)) / cv::countNonZero(model | person);
  std::printf("skier view fit: silhouette IoU with the person mask %.3f\n", iou);
  EXPECT_GT(iou, 0.55);
  // A picture for people: the fitted body's parts over the photo.
  const cv::Mat overlay = fitOverlay(renderer, fit, rgb);
  std::system("mkdir -p test-output");
  cv::imwrite("test-output/view_fit_skier.jpg", overlay);

  // A known camera somewhere else in its own world: the body moves into that world and looks the
  // same through it.
  Camera known = fit.camera;
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitY()).toRotationMatrix();
  known.R = fit.camera.R * turn.transpose();  // the world turned by `turn` and shifted
  known.t = fit.camera.t - known.R * Eigen::Vector3d(1.0, 0.0, -2.0);
  const ViewFit placed = fitView(m, m.defaultShape(), l, rgb.cols, rgb.rows, known, o);
  rs.mode = RenderMode::Mask;
  const cv::Mat again = renderer.render(placed.pose, placed.translation, placed.camera, rs);
  cv::split(again, ch);
  const cv::Mat model2 = ch[3] > 128;
  const double same = static_cast<double>(cv::countNonZero(model & model2)) / cv::countNonZero(model | model2);
  EXPECT_GT(same, 0.9) << "the body seen through the known camera";
  EXPECT_GT((placed.translation - fit.translation).norm(), 0.5) << "and it moved into the known world";
}

TEST(ViewFit, NoPersonIsAClearError) {
  NEED_MODEL();
  PoseLandmarks none;
  EXPECT_THROW(fitView(testModel(), testModel().defaultShape(), none, 640, 480), std::runtime_error);
}

namespace {

// A view of a posed body from a camera `yaw` degrees around it: the camera framing it and its
// silhouette as the person mask.
ShapeFitView maskedView(const BodyModel& m, const Vertices& skinned, const BodyPose& pose, const Eigen::Vector3d& translation,
                        double yaw) {
  const Eigen::Vector3d facing(std::sin(yaw * M_PI / 180), 0, std::cos(yaw * M_PI / 180));
  ShapeFitView v;
  v.camera = cameraFramingBody(480, 640, skinned, facing, 45);
  v.pose = pose;
  v.translation = translation;
  v.mask = bodySilhouette(m, skinned, v.camera);
  return v;
}

// The silhouette pose tests' truth: the default body, its arms down and `more` joints set, at one
// place; and how well a pose of it covers a view's mask (the refinement's comparison size).
struct KnownPose {
  const BodyModel& m;
  Vertices shaped;
  JointPositions rest;
  BodyPose truth;
  Eigen::Vector3d translation;
  PosedSkeleton posedTruth;
  Vertices skinned;
};

KnownPose armsDown(const std::vector<std::pair<int, Eigen::Vector3d>>& more = {}) {
  const BodyModel& m = testModel();
  Vertices shaped = shapedVertices(m, m.defaultShape());
  JointPositions rest = regressJoints(m, shaped);
  BodyPose truth = restPose();
  truth[16] = Eigen::Vector3d(0, 0, -1.0);
  truth[17] = Eigen::Vector3d(0, 0, 1.0);
  for (const auto& [joint, rotation] : more) truth[joint] = rotation;
  const Eigen::Vector3d translation(0.1, 0.0, -0.2);
  PosedSkeleton posed = forwardKinematics(m, rest, truth, translation);
  Vertices skinned = skin(m, shaped, rest, posed, truth);
  return {m, std::move(shaped), std::move(rest), truth, translation, std::move(posed), std::move(skinned)};
}

double iouInView(const KnownPose& k, const ShapeFitView& view, const BodyPose& pose, const Eigen::Vector3d& translation) {
  const PreparedMask pm = prepareMask(view.camera, view.mask, 360);
  const Vertices skinned = skin(k.m, k.shaped, k.rest, forwardKinematics(k.m, k.rest, pose, translation), pose);
  return silhouetteIou(bodySilhouette(k.m, skinned, pm.camera), pm.mask);
}

// A body of a known shape seen by two cameras (front and side, as calibrated cameras would be):
// its silhouettes and projected joints, the data fitShape takes from photos.
std::vector<ShapeFitView> syntheticViews(const BodyModel& m, const std::vector<double>& shape, const BodyPose& pose) {
  const Vertices shaped = shapedVertices(m, shape);
  const JointPositions rest = regressJoints(m, shaped);
  const Eigen::Vector3d translation(0.1, 0.0, -0.2);
  const PosedSkeleton posed = forwardKinematics(m, rest, pose, translation);
  const Vertices skinned = skin(m, shaped, rest, posed, pose);
  std::vector<ShapeFitView> views;
  for (double yaw : {0.0, 80.0}) {
    ShapeFitView v = maskedView(m, skinned, pose, translation, yaw);
    for (int j = 0; j < kBodyJoints; ++j) {
      v.joints[j] = v.camera.project(posed.joints[j]);
      v.confidence[j] = 1;
    }
    views.push_back(v);
  }
  return views;
}

}  // namespace

TEST(ShapeFit, RecoversAKnownBodyFromTwoCalibratedViews) {
  NEED_MODEL();
  const BodyModel& m = testModel();
  const std::vector<double> truth = parseShapeParameters(m, "height=0.7,weight=0.7,gender=0.9");
  BodyPose pose = restPose();
  pose[16] = Eigen::Vector3d(0, 0, -1.0);  // arms down a little, away from the body
  pose[17] = Eigen::Vector3d(0, 0, 1.0);
  std::vector<ShapeFitView> views = syntheticViews(m, truth, pose);
  ShapeFitOptions o;
  o.sharedPlacement = true;
  const ShapeFit fit = fitShape(m, m.defaultShape(), views, o);
  std::printf("shape fit: IoU %.3f -> %.3f in %d evaluations; shape", fit.iouBefore, fit.iouAfter, fit.evaluations);
  for (size_t k = 0; k < 6; ++k) std::printf(" %s %.2f (%.2f)", m.shapeParameters[k].name.c_str(), fit.shape[k], truth[k]);
  std::printf("\n");
  EXPECT_LT(fit.iouBefore, 0.85);
  EXPECT_GT(fit.iouAfter, 0.93);
  EXPECT_LT(fit.objectiveAfter, fit.objectiveBefore);
  // The body's size comes back: stature within 2 cm of the truth's.
  auto stature = [&](const std::vector<double>& s) {
    const Vertices v = shapedVertices(m, s);
    return v.topRows(m.skinVertices).col(1).maxCoeff() - v.topRows(m.skinVertices).col(1).minCoeff();
  };
  std::printf("stature: truth %.3f, start %.3f, fitted %.3f m\n", stature(truth), stature(m.defaultShape()), stature(fit.shape));
  EXPECT_NEAR(stature(fit.shape), stature(truth), 0.02);
  EXPECT_GT(std::abs(stature(m.defaultShape()) - stature(truth)), 0.05);
  // The body stands where it stood.
  EXPECT_LT((fit.translations[0] - views[0].translation).norm(), 0.05);
  // Already at the truth, the fit stays there (the IoU is that of the reduced comparison size).
  o.maxEvaluations = 120;
  const ShapeFit again = fitShape(m, truth, views, o);
  EXPECT_GE(again.iouAfter, again.iouBefore - 0.005);
  EXPECT_NEAR(stature(again.shape), stature(truth), 0.01);
}

// One moment in two calibrated cameras: a known body's limb joints as BlazePose would report
// them in each view. The one body fitted to both lands where it stood, in its pose, from a start
// 30 cm away in the rest pose; landmarks that the views cannot share (one view's 150 px lower, as in
// a photo of another moment) are refused, not fitted.
TEST(ViewFit, OneMomentInTwoCalibratedCamerasIsOneBodyWhereItStood) {
  NEED_MODEL();
  const BodyModel& m = testModel();
  const std::vector<double> shape = m.defaultShape();
  const Vertices shaped = shapedVertices(m, shape);
  const JointPositions rest = regressJoints(m, shaped);
  BodyPose pose = restPose();
  pose[16] = Eigen::Vector3d(0, 0, -1.0);  // arms down, one elbow bent, one knee raised
  pose[17] = Eigen::Vector3d(0, 0, 1.0);
  pose[19] = Eigen::Vector3d(0, -1.2, 0);
  pose[4] = Eigen::Vector3d(0.8, 0, 0);
  pose[1] = Eigen::Vector3d(-0.5, 0, 0);
  const Eigen::Vector3d translation(0.1, 0.0, -0.2);
  const PosedSkeleton posed = forwardKinematics(m, rest, pose, translation);
  const Vertices skinned = skin(m, shaped, rest, posed, pose);
  // smpl-24 joints and the BlazePose landmarks at their places (as view_fit pairs them).
  const std::pair<int, int> limbs[] = {{1, 23}, {2, 24}, {4, 25}, {5, 26}, {7, 27}, {8, 28},
                                       {16, 11}, {17, 12}, {18, 13}, {19, 14}, {20, 15}, {21, 16}};
  std::vector<PoseLandmarks> landmarks(2);
  std::vector<MomentView> views;
  for (int v = 0; v < 2; ++v) {
    const Camera camera = maskedView(m, skinned, pose, translation, v ? 75.0 : 0.0).camera;
    PoseLandmarks& l = landmarks[v];
    l.found = true;
    for (int i = 0; i < kBlazePoseLandmarks; ++i) l.image[i].setZero();
    for (const auto& [joint, landmark] : limbs) {
      l.image[landmark] << camera.project(posed.joints[joint]), 0;
      l.visibility[landmark] = l.presence[landmark] = 1;
    }
    views.push_back({&l, camera});
  }
  ViewFit start;
  start.translation = translation + Eigen::Vector3d(0.2, 0.1, 0.2);
  const MomentFit fit = fitMoment(m, shape, views, start);
  EXPECT_EQ(fit.triangulated, 12);
  const PosedSkeleton found = forwardKinematics(m, rest, fit.pose, fit.translation);
  double sum = 0;
  for (const auto& [joint, landmark] : limbs) sum += (found.joints[joint] - posed.joints[joint]).norm();
  std::printf("one moment: limb joints %.1f mm from the truth on average, reprojection %.2f / %.2f px\n", 1000 * sum / 12,
              fit.reprojectionRms[0], fit.reprojectionRms[1]);
  EXPECT_LT(sum / 12, 0.02);
  for (double r : fit.reprojectionRms) EXPECT_LT(r, 3.0);
  // Another moment in the second view, the body 150 px lower there: off the epipolar lines (a
  // shift along them, sideways for cameras at one height, is only another depth).
  for (auto& p : landmarks[1].image) p.y() += 150;
  try {
    fitMoment(m, shape, views, start);
    ADD_FAILURE() << "two moments were fitted as one";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("one moment"), std::string::npos) << e.what();
  }
}

// A pose that keypoints put a little off (the left arm 11 degrees low, the right elbow less
// bent, the back straight where it bends), against the masks of the true pose in two calibrated
// cameras: refined, the outline meets them, the arm comes back to its angle, a third camera that
// was not fitted sees the body better too, and the feet stay where they stood. A pose that is
// right stays as it is.
TEST(SilhouettePose, LimbsOffTheirMasksComeBackAndTheFeetStay) {
  NEED_MODEL();
  const KnownPose known = armsDown({{19, Eigen::Vector3d(0, 0.9, 0)}, {3, Eigen::Vector3d(0.2, 0, 0.1)}});
  const auto& [m, shaped, rest, truth, translation, posedTruth, skinned] = known;
  std::vector<SilhouetteView> fitted, judged;
  for (double yaw : {20.0, 100.0}) {
    const ShapeFitView v = maskedView(m, skinned, truth, translation, yaw);
    fitted.push_back({v.camera, v.mask});
  }
  const ShapeFitView judge = maskedView(m, skinned, truth, translation, 215.0);
  BodyPose start = truth;
  start[16] = Eigen::Vector3d(0, 0, -0.8);
  start[19] = Eigen::Vector3d(0, 0.5, 0);
  start[3] = Eigen::Vector3d(0, 0, 0);
  const SilhouettePoseFit fit = refinePoseToSilhouettes(m, shaped, rest, start, translation, fitted);
  const auto judgedIou = [&](const BodyPose& p, const Eigen::Vector3d& t) { return iouInView(known, judge, p, t); };
  const double judgedBefore = judgedIou(start, translation), judgedAfter = judgedIou(fit.pose, fit.translation);
  const PosedSkeleton posedStart = forwardKinematics(m, rest, start, translation),
                      posedFit = forwardKinematics(m, rest, fit.pose, fit.translation);
  // The left elbow's place is what the arm's angle shows in the images.
  const double elbowBefore = (posedStart.joints[18] - posedTruth.joints[18]).norm(), elbowAfter = (posedFit.joints[18] - posedTruth.joints[18]).norm();
  const double wristBefore = (posedStart.joints[21] - posedTruth.joints[21]).norm(), wristAfter = (posedFit.joints[21] - posedTruth.joints[21]).norm();
  double feet = 0;
  for (int j : {7, 8, 10, 11}) feet = std::max(feet, (posedFit.joints[j] - posedTruth.joints[j]).norm());
  std::printf("silhouette pose: IoU %.3f -> %.3f in the fitted views, %.3f -> %.3f in the other; left elbow %.0f -> %.0f mm, "
              "right wrist %.0f -> %.0f mm off; feet moved %.1f mm\n",
              fit.iouBefore, fit.iouAfter, judgedBefore, judgedAfter, 1e3 * elbowBefore, 1e3 * elbowAfter, 1e3 * wristBefore,
              1e3 * wristAfter, 1e3 * feet);
  EXPECT_TRUE(fit.kept);
  ASSERT_EQ(fit.viewIouAfter.size(), 2u);
  EXPECT_GT(fit.iouAfter, fit.iouBefore + 0.03);
  EXPECT_GT(fit.iouAfter, 0.93);
  EXPECT_GT(judgedAfter, judgedBefore + 0.02);
  EXPECT_LT(elbowAfter, 0.5 * elbowBefore);
  EXPECT_LT(wristAfter, 0.9 * wristBefore);  // a forearm seen end-on moves its outline little
  EXPECT_LT(feet, 0.01);
  // The next frame, held near this correction: the same masks keep the same pose.
  const SilhouettePoseFit again = refinePoseToSilhouettes(m, shaped, rest, start, translation, fitted, &fit.correction);
  EXPECT_GT(again.iouAfter, fit.iouAfter - 0.01);
  // A frame the refinement misses (here: no rounds at all) takes the previous frame's correction
  // where it keeps the IoU, instead of jumping back to the keypoints' pose.
  SilhouettePoseOptions none;
  none.rounds = 0;
  const SilhouettePoseFit missed = refinePoseToSilhouettes(m, shaped, rest, start, translation, fitted, &fit.correction, none);
  EXPECT_FALSE(missed.kept);
  EXPECT_TRUE(missed.carried);
  EXPECT_NEAR(missed.iouAfter, fit.iouAfter, 0.005);
  EXPECT_FALSE(refinePoseToSilhouettes(m, shaped, rest, start, translation, fitted, nullptr, none).carried);
  // Right already: nothing to move.
  const SilhouettePoseFit right = refinePoseToSilhouettes(m, shaped, rest, truth, translation, fitted);
  const PosedSkeleton posedRight = forwardKinematics(m, rest, right.pose, right.translation);
  double moved = 0;
  for (int j = 0; j < kBodyJoints; ++j) moved = std::max(moved, (posedRight.joints[j] - posedTruth.joints[j]).norm());
  EXPECT_GE(right.iouAfter, right.iouBefore);
  EXPECT_LT(moved, 0.01);
  EXPECT_THROW(refinePoseToSilhouettes(m, shaped, rest, truth, translation, {}), std::invalid_argument);
}

// Two cameras that face each other share a line of sight, and an outline says nothing about depth
// along it: the hold keeps that depth where the start put it, while what they do see is fitted. A
// camera at right angles to both, not fitted, sees the depth, so it must not get worse.
TEST(SilhouettePose, WhatTwoFacingCamerasCannotSeeStaysWhereTheStartPutIt) {
  NEED_MODEL();
  const KnownPose known = armsDown();
  const auto& [m, shaped, rest, truth, translation, posedTruth, skinned] = known;
  const ShapeFitView front = maskedView(m, skinned, truth, translation, 0.0), back = maskedView(m, skinned, truth, translation, 180.0),
                     side = maskedView(m, skinned, truth, translation, 90.0);
  const Eigen::Vector3d chest = posedTruth.joints[9];
  const Eigen::Vector3d axis = (chest - front.camera.centre()).normalized();
  const Eigen::Vector3d across = axis.cross(Eigen::Vector3d::UnitY()).normalized();
  const Eigen::Matrix3d facing = unseenMotionHold({front.camera, back.camera}, chest);
  EXPECT_NEAR((facing * axis).norm(), 1.0, 0.05) << "their common line of sight is held";
  EXPECT_LT((facing * across).norm(), 0.05) << "across it they see";
  EXPECT_LT((facing * Eigen::Vector3d::UnitY()).norm(), 0.05);
  const Eigen::Matrix3d square = unseenMotionHold({front.camera, side.camera}, chest);
  EXPECT_LT(square.norm(), 0.1) << "two cameras at right angles see every direction";
  const Eigen::Matrix3d one = unseenMotionHold({front.camera}, chest);
  EXPECT_NEAR((one * axis).norm(), 1.0, 0.01) << "one camera's depth is held";

  // The left arm 0.2 rad high (seen by both) and swung 0.3 rad towards the front camera (seen by neither).
  BodyPose start = truth;
  start[16] = Eigen::Vector3d(0, 0.3, -0.8);
  const std::vector<SilhouetteView> fitted = {{front.camera, front.mask}, {back.camera, back.mask}};
  const SilhouettePoseFit fit = refinePoseToSilhouettes(m, shaped, rest, start, translation, fitted);
  SilhouettePoseOptions free;
  free.unseenWeight = 0;
  const SilhouettePoseFit unheld = refinePoseToSilhouettes(m, shaped, rest, start, translation, fitted, nullptr, free);
  const PosedSkeleton posedStart = forwardKinematics(m, rest, start, translation);
  // known.m and known.rest: a C++17 lambda cannot capture structured bindings
  const auto elbow = [&](const SilhouettePoseFit& f) { return forwardKinematics(known.m, known.rest, f.pose, f.translation).joints[18]; };
  const auto judgedIou = [&](const BodyPose& p, const Eigen::Vector3d& t) { return iouInView(known, side, p, t); };
  const Eigen::Vector3d moved = elbow(fit) - posedStart.joints[18], movedFree = elbow(unheld) - posedStart.joints[18];
  const Eigen::Matrix3d seen = Eigen::Matrix3d::Identity() - axis * axis.transpose();
  const double seenBefore = (seen * (posedStart.joints[18] - posedTruth.joints[18])).norm(),
               seenAfter = (seen * (elbow(fit) - posedTruth.joints[18])).norm();
  const double judgedBefore = judgedIou(start, translation), judgedAfter = judgedIou(fit.pose, fit.translation),
               judgedFree = judgedIou(unheld.pose, unheld.translation);
  std::printf("facing cameras: IoU %.3f -> %.3f fitted; the elbow %.0f -> %.0f mm off across the line of sight, moved %.1f mm along the common "
              "line of sight (%.1f mm without the hold); the side camera's IoU %.3f -> %.3f (%.3f without the hold)\n",
              fit.iouBefore, fit.iouAfter, 1e3 * seenBefore, 1e3 * seenAfter, 1e3 * std::abs(moved.dot(axis)),
              1e3 * std::abs(movedFree.dot(axis)), judgedBefore, judgedAfter, judgedFree);
  EXPECT_TRUE(fit.kept);
  EXPECT_GT(fit.iouAfter, fit.iouBefore + 0.01);
  EXPECT_LT(seenAfter, 0.5 * seenBefore);
  EXPECT_LT(std::abs(moved.dot(axis)), 0.01);
  EXPECT_LT(std::abs(moved.dot(axis)), 0.5 * std::abs(movedFree.dot(axis))) << "what the hold keeps";
  EXPECT_GE(judgedAfter, judgedBefore - 0.005);
}

// The two-sided smoothing of a streamed refinement's corrections: jitter around a steady correction
// is averaged out a fixed lag behind, the frames come out in order with what went in with them,
// nothing is averaged across a frame without a correction, and radius 0 changes nothing.
TEST(CorrectionSmoother, AveragesJitterAFixedLagBehindAndNotAcrossAGap) {
  const auto correction = [](double x) {
    PoseCorrection c;
    c.rotation[16] = Eigen::Vector3d(0, 0, x);
    c.translation = Eigen::Vector3d(x, 0, 0);
    return c;
  };
  CorrectionSmoother<int> smoother(3);
  std::vector<double> in, out;
  std::vector<int> order;
  for (int i = 0; i < 40; ++i) {
    const bool gap = i == 20;
    const double x = (i < 20 ? 0.1 : 0.3) + (i % 2 ? 0.02 : -0.02);  // a step at the gap, jitter of 0.02
    in.push_back(x);
    smoother.push(gap ? std::nullopt : std::optional<PoseCorrection>(correction(x)), i);
    EXPECT_EQ(smoother.ready(false), i >= 3) << "frame " << i;
    while (smoother.ready(false)) {
      auto [c, frame] = smoother.pop();
      order.push_back(frame);
      EXPECT_EQ(c.has_value(), frame != 20);
      out.push_back(c ? c->rotation[16].z() : 0);
      if (c) {
        EXPECT_NEAR(c->translation.x(), c->rotation[16].z(), 1e-12);
      }
    }
  }
  EXPECT_EQ(order.size(), 37u);  // three wait for what follows them
  while (smoother.ready(true)) {
    auto [c, frame] = smoother.pop();
    order.push_back(frame);
    out.push_back(c ? c->rotation[16].z() : 0);
  }
  ASSERT_EQ(order.size(), 40u);
  for (int i = 0; i < 40; ++i) EXPECT_EQ(order[i], i);
  for (int i = 4; i < 16; ++i) EXPECT_NEAR(out[i], 0.1, 0.004) << "frame " << i;  // the jitter, 0.02, mostly gone
  for (int i = 24; i < 36; ++i) EXPECT_NEAR(out[i], 0.3, 0.004) << "frame " << i;
  EXPECT_NEAR(out[19], 0.1, 0.02) << "the frame before the gap takes nothing from after it";
  EXPECT_NEAR(out[21], 0.3, 0.02) << "nor the frame after from before";
  CorrectionSmoother<int> none(0);
  none.push(correction(0.25), 7);
  ASSERT_TRUE(none.ready(false));
  auto [c, frame] = none.pop();
  EXPECT_EQ(frame, 7);
  EXPECT_DOUBLE_EQ(c->rotation[16].z(), 0.25);
}

// Clothing over a known body: the masks of the body in loose shorts, a thick jumper and a cap
// (offsets on those parts), seen by four cameras around it. Fitted from the bare body, the
// offsets come back where the clothes are and stay near zero where the skin is bare, and the
// outline meets the masks.
TEST(SurfaceOffsets, ClothesOverAKnownBodyComeBackFromFourMasks) {
  NEED_MODEL();
  const BodyModel& m = testModel();
  const std::vector<double> shape = m.defaultShape();
  BodyPose pose = restPose();
  pose[16] = Eigen::Vector3d(0, 0, -1.0);
  pose[17] = Eigen::Vector3d(0, 0, 1.0);
  pose[1] = Eigen::Vector3d(0, 0, 0.12);
  pose[2] = Eigen::Vector3d(0, 0, -0.12);
  std::vector<float> truth(m.skinVertices, 0.0f);
  const std::map<BodyPart, float> clothes = {{BodyPart::LThigh, 0.03f}, {BodyPart::RThigh, 0.03f},
                                             {BodyPart::Torso, 0.02f}, {BodyPart::Head, 0.025f}};
  for (int i = 0; i < m.skinVertices; ++i)
    if (auto it = clothes.find(m.parts[i]); it != clothes.end()) truth[i] = it->second;
  const Vertices plain = shapedVertices(m, shape);
  const Vertices dressed = withSurfaceOffsets(m, plain, truth);
  const JointPositions rest = regressJoints(m, plain);
  const Eigen::Vector3d translation(0.1, 0.0, -0.2);
  const PosedSkeleton posed = forwardKinematics(m, rest, pose, translation);
  const Vertices skinned = skin(m, dressed, rest, posed, pose);
  std::vector<ShapeFitView> views;
  for (double yaw : {0.0, 70.0, 160.0, 250.0}) views.push_back(maskedView(m, skinned, pose, translation, yaw));
  const SurfaceOffsetFit fit = fitSurfaceOffsets(m, shape, views);
  std::map<BodyPart, std::pair<double, int>> byPart;
  for (int i = 0; i < m.skinVertices; ++i) {
    byPart[m.parts[i]].first += fit.offsets[i];
    ++byPart[m.parts[i]].second;
  }
  std::printf("surface offsets: IoU %.3f -> %.3f, %d matches; mean offset by part (truth):", fit.iouBefore, fit.iouAfter, fit.matches);
  const auto mean = [&](BodyPart p) { return byPart[p].first / std::max(1, byPart[p].second); };
  for (auto& [p, sum] : byPart) std::printf(" %s %.1f (%.1f) mm", bodyPartName(p), 1e3 * mean(p), clothes.count(p) ? 1e3 * clothes.at(p) : 0.0);
  std::printf("\n");
  EXPECT_LT(fit.iouBefore, 0.88);
  EXPECT_GT(fit.iouAfter, 0.95);
  for (auto& [p, offset] : clothes) EXPECT_NEAR(mean(p), offset, 0.01) << bodyPartName(p);
  for (BodyPart bare : {BodyPart::LShin, BodyPart::RShin, BodyPart::LLowerArm, BodyPart::RLowerArm})
    EXPECT_NEAR(mean(bare), 0.0, 0.008) << bodyPartName(bare);
  // A view whose pose is a little wrong (his left arm 6 degrees higher there than in the fit) is one view against
  // the others: the arm does not swell to cover it.
  {
    std::vector<ShapeFitView> wrong = views;
    BodyPose raised = pose;
    raised[16] = Eigen::Vector3d(0, 0, -0.9);  // 0.1 rad (6 degrees) higher
    const PosedSkeleton other = forwardKinematics(m, rest, raised, translation);
    wrong[1].mask = bodySilhouette(m, skin(m, dressed, rest, other, raised), wrong[1].camera);
    for (double yaw : {110.0, 200.0, 290.0}) wrong.push_back(maskedView(m, skinned, pose, translation, yaw));  // agreeing
    const SurfaceOffsetFit robust = fitSurfaceOffsets(m, shape, wrong);
    double arm = 0;
    int count = 0;
    for (int i = 0; i < m.skinVertices; ++i)
      if (m.parts[i] == BodyPart::LUpperArm || m.parts[i] == BodyPart::LLowerArm) arm += robust.offsets[i], ++count;
    std::printf("surface offsets with one view's arm wrong: IoU %.3f -> %.3f, left arm mean offset %.1f mm\n", robust.iouBefore,
                robust.iouAfter, 1e3 * arm / count);
    EXPECT_LT(arm / count, 0.01);
  }
  // The bare body's masks leave it bare.
  const Vertices bareSkin = skin(m, plain, rest, posed, pose);
  for (ShapeFitView& v : views) v.mask = bodySilhouette(m, bareSkin, v.camera);
  const SurfaceOffsetFit none = fitSurfaceOffsets(m, shape, views);
  double largest = 0;
  for (float d : none.offsets) largest = std::max(largest, std::abs(static_cast<double>(d)));
  std::printf("surface offsets on the bare body: IoU %.3f -> %.3f, largest offset %.1f mm\n", none.iouBefore, none.iouAfter, 1e3 * largest);
  EXPECT_GE(none.iouAfter, none.iouBefore - 0.005);
  EXPECT_LT(largest, 0.01);
}
