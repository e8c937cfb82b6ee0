// A photo -> pose and camera (lib/fit/view_fit) on the COCO skier: the fitted body, drawn
// through the fitted camera, lies on the person (joints and silhouette); with a known camera the
// same body lands in that camera's world.
#include <gtest/gtest.h>

#include <cstdlib>

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "fit/pose_prior.h"
#include "fit/shape_fit.h"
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
    const Eigen::Vector3d facing(std::sin(yaw * M_PI / 180), 0, std::cos(yaw * M_PI / 180));
    ShapeFitView v;
    v.camera = cameraFramingBody(480, 640, skinned, facing, 45);
    v.pose = pose;
    v.translation = translation;
    v.mask = bodySilhouette(m, skinned, v.camera);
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
