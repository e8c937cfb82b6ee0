// smplrender: GstHarness and real pipelines, asserting on the video that leaves the pad.
#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gst/video/video.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <thread>
#include <tuple>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "body/model_file.h"
#include "bodyposestream.h"
#include "gst_helpers.h"
#include "plugin.h"
#include "common/camera.h"
#include "render/body_framing.h"
#include "target/target_profile.h"
#include "test_data.h"
#include "test_model.h"

using namespace at;

namespace {

const BodyModel& model() { return testModel(); }

AtBodyPoseFrame standing(double armDown = 0) {
  AtBodyPoseFrame f;
  f.shape = model().defaultShape();
  f.translation = Eigen::Vector3d(0, 0.95, 0);
  f.rotations[16] = Eigen::Vector3d(0, 0, -armDown);
  const JointPositions rest = regressJoints(model(), shapedVertices(model(), f.shape));
  f.joints = forwardKinematics(model(), rest, f.rotations, f.translation).joints;
  return f;
}

// A harness around smplrender, fed body-pose caps at `fps` and a time segment.
GstHarness* renderHarness(const std::string& properties, const std::string& sinkCaps, int fps, int shapes = -1) {
  GstHarness* h = gst_harness_new_parse(("smplrender " + properties).c_str());
  GstBus* bus = gst_bus_new();  // so that posted errors can be read (harnessError)
  gst_element_set_bus(h->element, bus);
  gst_object_unref(bus);
  if (!sinkCaps.empty()) gst_harness_set_sink_caps_str(h, sinkCaps.c_str());
  GstCaps* caps = at_body_pose_caps_new(model().name, shapes < 0 ? static_cast<int>(model().shapeParameters.size()) : shapes,
                                        fps, 1);
  gst_harness_set_src_caps(h, caps);
  return h;
}

GstFlowReturn pushPose(GstHarness* h, const AtBodyPoseFrame& f, int index, int fps) {
  GstBuffer* b = at_body_pose_buffer_new(f);
  GST_BUFFER_PTS(b) = gst_util_uint64_scale_int(index * GST_SECOND, 1, fps);
  GST_BUFFER_DURATION(b) = gst_util_uint64_scale_int(GST_SECOND, 1, fps);
  return gst_harness_push(h, b);
}

cv::Mat frameOf(GstBuffer* b, GstHarness* h) {
  GstCaps* caps = gst_pad_get_current_caps(h->sinkpad);
  GstVideoInfo info;
  gst_video_info_from_caps(&info, caps);
  gst_caps_unref(caps);
  GstVideoFrame f;
  EXPECT_TRUE(gst_video_frame_map(&f, &info, b, GST_MAP_READ));
  cv::Mat view(info.height, info.width, CV_8UC4, GST_VIDEO_FRAME_PLANE_DATA(&f, 0), GST_VIDEO_FRAME_PLANE_STRIDE(&f, 0));
  cv::Mat copy = view.clone();
  gst_video_frame_unmap(&f);
  return copy;
}

std::string currentCaps(GstHarness* h) {
  GstCaps* caps = gst_pad_get_current_caps(h->sinkpad);
  gchar* s = gst_caps_to_string(caps);
  std::string out = s;
  g_free(s);
  gst_caps_unref(caps);
  return out;
}

// The error message a harness's element posted, or "".
std::string harnessError(GstHarness* h) {
  GstBus* bus = gst_element_get_bus(h->element);
  std::string result;
  if (!bus) return result;
  if (GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR)) {
    GError* e = nullptr;
    gchar* debug = nullptr;
    gst_message_parse_error(m, &e, &debug);
    result = std::string(e->message) + " | " + (debug ? debug : "");
    g_error_free(e);
    g_free(debug);
    gst_message_unref(m);
  }
  gst_object_unref(bus);
  return result;
}

}  // namespace

TEST(SmplRender, NegotiatesOddSizesAndResamplesTheFrameRate) {
  NEED_MODEL();
  // 120 poses/s into 30 frames/s: every fourth pose, timestamps on the output's grid.
  GstHarness* h = renderHarness("", "video/x-raw,width=321,height=241,framerate=30/1", 120);
  for (int i = 0; i < 12; ++i) ASSERT_EQ(pushPose(h, standing(0.1 * i), i, 120), GST_FLOW_OK);
  auto out = pullAll(h);
  ASSERT_EQ(out.size(), 3u);
  for (size_t k = 0; k < out.size(); ++k) {
    EXPECT_EQ(GST_BUFFER_PTS(out[k]), gst_util_uint64_scale_int(k * GST_SECOND, 1, 30));
    EXPECT_EQ(GST_BUFFER_DURATION(out[k]) / GST_MSECOND, 33u);
  }
  EXPECT_NE(currentCaps(h).find("format=(string)RGBA"), std::string::npos) << currentCaps(h);
  const cv::Mat img = frameOf(out[0], h);
  EXPECT_EQ(img.cols, 321);
  EXPECT_EQ(img.rows, 241);
  std::vector<cv::Mat> ch;
  cv::split(img, ch);
  const cv::Rect box = cv::boundingRect(ch[3] > 128);
  EXPECT_GT(box.height, 0.7 * 241);                       // the default camera shows the whole body
  EXPECT_NEAR(box.x + box.width / 2.0, 160, 321 * 0.1);   // in the middle
  EXPECT_EQ(img.at<cv::Vec4b>(0, 0), cv::Vec4b(0, 0, 0, 0));
  unrefAll(out);
  gst_harness_teardown(h);

  // 10 poses/s into 25 frames/s: each pose covers the output frames that start within it.
  h = renderHarness("", "video/x-raw,width=64,height=48,framerate=25/1", 10);
  for (int i = 0; i < 4; ++i) ASSERT_EQ(pushPose(h, standing(), i, 10), GST_FLOW_OK);
  out = pullAll(h);
  EXPECT_EQ(out.size(), 10u);  // frames 0..9 start before 0.4 s
  unrefAll(out);
  gst_harness_teardown(h);
}

TEST(SmplRender, DefaultsTo640x480AtThePoseRate) {
  NEED_MODEL();
  GstHarness* h = renderHarness("", "", 24);
  ASSERT_EQ(pushPose(h, standing(), 0, 24), GST_FLOW_OK);
  const std::string caps = currentCaps(h);
  EXPECT_NE(caps.find("width=(int)640"), std::string::npos) << caps;
  EXPECT_NE(caps.find("height=(int)480"), std::string::npos) << caps;
  EXPECT_NE(caps.find("framerate=(fraction)24/1"), std::string::npos) << caps;
  gst_harness_teardown(h);
}

TEST(SmplRender, PixelFormatsModesAndBackgrounds) {
  NEED_MODEL();
  auto renderOne = [](const std::string& props, const std::string& format) {
    GstHarness* h = renderHarness(props, "video/x-raw,width=160,height=120,framerate=30/1,format=" + format, 30);
    EXPECT_EQ(pushPose(h, standing(), 0, 30), GST_FLOW_OK);
    GstBuffer* b = gst_harness_pull(h);
    cv::Mat img = frameOf(b, h);
    gst_buffer_unref(b);
    gst_harness_teardown(h);
    return img;
  };
  const cv::Mat rgba = renderOne("mode=parts", "RGBA");
  const cv::Mat bgra = renderOne("mode=parts", "BGRA");
  cv::Mat swapped;
  cv::cvtColor(bgra, swapped, cv::COLOR_BGRA2RGBA);
  EXPECT_EQ(cv::norm(rgba, swapped, cv::NORM_INF), 0);
  const cv::Mat rgbx = renderOne("mode=parts", "RGBx");
  std::vector<cv::Mat> a, b;
  cv::split(rgba, a);
  cv::split(rgbx, b);
  for (int c = 0; c < 3; ++c) EXPECT_EQ(cv::norm(a[c], b[c], cv::NORM_INF), 0);
  // The mask covers the same pixels as the parts picture multisampled alike (a mask is always
  // multisampled); texture differs from parts inside.
  const cv::Mat mask = renderOne("mode=mask", "RGBA");
  std::vector<cv::Mat> m, ms;
  cv::split(mask, m);
  cv::split(renderOne("mode=parts antialias=multisample", "RGBA"), ms);
  EXPECT_EQ(cv::countNonZero((m[3] > 128) != (ms[3] > 128)), 0);
  EXPECT_GT(cv::norm(renderOne("mode=texture", "RGBA"), rgba, cv::NORM_L1), 1000);
  // A colour background and an image background.
  const cv::Mat green = renderOne("background=#00ff00", "RGBA");
  EXPECT_EQ(green.at<cv::Vec4b>(2, 2), cv::Vec4b(0, 255, 0, 255));
  const cv::Mat translucent = renderOne("background=#0000ff80", "RGBA");
  EXPECT_EQ(translucent.at<cv::Vec4b>(2, 2), cv::Vec4b(0, 0, 255, 128));
  cv::Mat picture(10, 10, CV_8UC3, cv::Scalar(0, 0, 255));  // BGR red
  const std::string png = writeTemp("background.png", "");
  cv::imwrite(png, picture);
  const cv::Mat red = renderOne("background=" + png, "RGBA");
  EXPECT_EQ(red.at<cv::Vec4b>(2, 2), cv::Vec4b(255, 0, 0, 255));
  // A texture file replaces the default atlas.
  cv::Mat flat(64, 64, CV_8UC3, cv::Scalar(40, 200, 120));
  const std::string tex = writeTemp("texture.png", "");
  cv::imwrite(tex, flat);
  const cv::Mat textured = renderOne("texture=" + tex, "RGBA");
  const cv::Vec4b centre = textured.at<cv::Vec4b>(60, 80);
  EXPECT_NEAR(centre[0], 120, 2);
  EXPECT_NEAR(centre[1], 200, 2);
  EXPECT_NEAR(centre[2], 40, 2);
}

// Asked for I420 (what encoders take), smplrender gives what videoconvert makes of its RGBA
// frame, with the colour matrix of the size in the caps (BT.601 at 320x240, BT.709 at 1280x720),
// an odd size included; the modes that give values refuse it, naming it.
TEST(SmplRender, I420IsTheRgbaFrameAsVideoconvertWouldMakeIt) {
  NEED_MODEL();
  const std::string png = writeTemp("i420_background.png", "");
  cv::Mat picture(120, 160, CV_8UC3);
  for (int y = 0; y < picture.rows; ++y)
    for (int x = 0; x < picture.cols; ++x) picture.at<cv::Vec3b>(y, x) = cv::Vec3b(x, 2 * y, (x + y) % 256);
  cv::imwrite(png, picture);
  for (const auto& [width, height, matrix] : {std::tuple{320, 240, "bt601"}, std::tuple{1280, 720, "bt709"}, std::tuple{161, 121, "bt601"}}) {
    const std::string size = "video/x-raw,width=" + std::to_string(width) + ",height=" + std::to_string(height) + ",framerate=30/1";
    auto pull = [&](const std::string& format, GstVideoInfo& info) {
      GstHarness* h = renderHarness("background=" + png, size + ",format=" + format, 30);
      EXPECT_EQ(pushPose(h, standing(0.4), 0, 30), GST_FLOW_OK);
      GstBuffer* b = gst_harness_pull(h);
      GstCaps* caps = gst_pad_get_current_caps(h->sinkpad);
      gst_video_info_from_caps(&info, caps);
      if (format == "I420") EXPECT_NE(currentCaps(h).find(std::string("colorimetry=(string)") + matrix), std::string::npos) << currentCaps(h);
      gst_caps_unref(caps);
      gst_harness_teardown(h);
      return b;
    };
    GstVideoInfo rgbaInfo, i420Info;
    GstBuffer* rgba = pull("RGBA", rgbaInfo);
    GstBuffer* direct = pull("I420", i420Info);
    // videoconvert's converter, from the RGBA frame into the same I420 caps.
    GstVideoConverter* convert = gst_video_converter_new(&rgbaInfo, &i420Info, nullptr);
    GstBuffer* converted = gst_buffer_new_allocate(nullptr, i420Info.size, nullptr);
    GstVideoFrame in, a, b;
    ASSERT_TRUE(gst_video_frame_map(&in, &rgbaInfo, rgba, GST_MAP_READ));
    ASSERT_TRUE(gst_video_frame_map(&a, &i420Info, converted, GST_MAP_WRITE));
    gst_video_converter_frame(convert, &in, &a);
    gst_video_frame_unmap(&a);
    gst_video_frame_unmap(&in);
    gst_video_converter_free(convert);
    ASSERT_TRUE(gst_video_frame_map(&a, &i420Info, converted, GST_MAP_READ));
    ASSERT_TRUE(gst_video_frame_map(&b, &i420Info, direct, GST_MAP_READ));
    for (int k = 0; k < 3; ++k) {
      const int w = GST_VIDEO_FRAME_COMP_WIDTH(&a, k), hh = GST_VIDEO_FRAME_COMP_HEIGHT(&a, k);
      const cv::Mat pa(hh, w, CV_8U, GST_VIDEO_FRAME_PLANE_DATA(&a, k), GST_VIDEO_FRAME_PLANE_STRIDE(&a, k));
      const cv::Mat pb(hh, w, CV_8U, GST_VIDEO_FRAME_PLANE_DATA(&b, k), GST_VIDEO_FRAME_PLANE_STRIDE(&b, k));
      cv::Mat diff;
      cv::absdiff(pa, pb, diff);
      // The two round differently (within a level); no sample may be further off.
      std::printf("%dx%d plane %d: mean difference %.2f, %d of %zu samples off by more than 3\n", width, height, k, cv::mean(diff)[0],
                  cv::countNonZero(diff > 3), diff.total());
      EXPECT_LT(cv::mean(diff)[0], 1.0) << width << "x" << height << " plane " << k;
      EXPECT_LE(cv::countNonZero(diff > 3), diff.total() / 1000) << width << "x" << height << " plane " << k;
    }
    gst_video_frame_unmap(&a);
    gst_video_frame_unmap(&b);
    for (GstBuffer* x : {rgba, direct, converted}) gst_buffer_unref(x);
  }
  GstHarness* h = renderHarness("mode=depth", "video/x-raw,width=64,height=48,framerate=30/1,format=I420", 30);
  EXPECT_NE(pushPose(h, standing(), 0, 30), GST_FLOW_OK);
  EXPECT_NE(harnessError(h).find("I420"), std::string::npos) << harnessError(h);
  gst_harness_teardown(h);
}

TEST(SmplRender, BothBackendsAndAnExplicitCamera) {
  NEED_MODEL();
  cv::Mat images[2];
  int i = 0;
  for (const char* backend : {"egl", "osmesa"}) {
    // A camera at (0, 1, 5), in front of the body (it faces +Z), looking back at it: rotation pi
    // about X (camera y down = world -Y, camera z = world -Z), t = -R * centre.
    GstHarness* h = renderHarness(std::string("backend=") + backend +
                                      " intrinsics=200,200,79.5,59.5 extrinsics=3.14159265,0,0,0,1,5",
                                  "video/x-raw,width=160,height=120,framerate=30/1", 30);
    ASSERT_EQ(pushPose(h, standing(), 0, 30), GST_FLOW_OK);
    GstBuffer* b = gst_harness_pull(h);
    images[i++] = frameOf(b, h);
    gst_buffer_unref(b);
    gst_harness_teardown(h);
  }
  cv::Mat diff;
  cv::absdiff(images[0], images[1], diff);
  EXPECT_LT(cv::mean(diff)[0], 1.0);
  // Where the CPU projects the skinned body with that camera: x = 79.5 + 200 X / Z, y = 59.5 - 200 (Y - 1) / Z.
  const AtBodyPoseFrame f = standing();
  const Vertices shaped = shapedVertices(model(), f.shape);
  const JointPositions rest = regressJoints(model(), shaped);
  const Vertices v = skin(model(), shaped, rest, forwardKinematics(model(), rest, f.rotations, f.translation), f.rotations);
  double top = 1e9, bottom = -1e9, left = 1e9, right = -1e9;
  for (Eigen::Index i = 0; i < v.rows(); ++i) {
    const double z = 5 - v(i, 2), x = 79.5 + 200 * v(i, 0) / z, y = 59.5 - 200 * (v(i, 1) - 1) / z;
    top = std::min(top, y), bottom = std::max(bottom, y), left = std::min(left, x), right = std::max(right, x);
  }
  std::vector<cv::Mat> ch;
  cv::split(images[0], ch);
  const cv::Rect box = cv::boundingRect(ch[3] > 128);
  EXPECT_NEAR(box.y, top, 1.5);
  EXPECT_NEAR(box.y + box.height - 1, bottom, 1.5);
  EXPECT_NEAR(box.x, left, 1.5);
  EXPECT_NEAR(box.x + box.width - 1, right, 1.5);
}

TEST(SmplRender, PropertiesAreCheckedWhenSet) {
  GstElement* e = gst_element_factory_make("smplrender", nullptr);
  ASSERT_TRUE(e);
  auto get = [&](const char* name) {
    gchar* v = nullptr;
    g_object_get(e, name, &v, nullptr);
    std::string s = v ? v : "";
    g_free(v);
    return s;
  };
  g_object_set(e, "intrinsics", "500,500,320,240", nullptr);
  g_object_set(e, "intrinsics", "500,500", nullptr);
  EXPECT_EQ(get("intrinsics"), "500,500,320,240");
  g_object_set(e, "extrinsics", "0,0,0,1,2,x", nullptr);
  EXPECT_EQ(get("extrinsics"), "");
  g_object_set(e, "background", "#12345", nullptr);
  EXPECT_EQ(get("background"), "transparent");
  g_object_set(e, "background", "/no/such/picture.png", nullptr);
  EXPECT_EQ(get("background"), "transparent");
  g_object_set(e, "background", "#102030", nullptr);
  EXPECT_EQ(get("background"), "#102030");
  g_object_set(e, "texture", "/no/such/atlas.png", nullptr);
  EXPECT_EQ(get("texture"), "");
  gst_object_unref(e);
}

TEST(SmplRender, BadInputIsAnErrorNamingIt) {
  NEED_MODEL();
  // Poses with another model's shape parameters.
  GstHarness* h = renderHarness("", "video/x-raw,width=64,height=48,framerate=30/1", 30, 3);
  AtBodyPoseFrame f = standing();
  f.shape = {0.5, 0.5, 0.5};
  GstBuffer* b = at_body_pose_buffer_new(f);
  EXPECT_EQ(gst_harness_push(h, b), GST_FLOW_ERROR);
  EXPECT_NE(harnessError(h).find("shape parameters"), std::string::npos);
  gst_harness_teardown(h);
  // A truncated buffer names the frame.
  h = renderHarness("", "video/x-raw,width=64,height=48,framerate=30/1", 30);
  ASSERT_EQ(pushPose(h, standing(), 0, 30), GST_FLOW_OK);
  EXPECT_EQ(gst_harness_push(h, gst_buffer_new_allocate(nullptr, 12, nullptr)), GST_FLOW_ERROR);
  EXPECT_NE(harnessError(h).find("frame 1"), std::string::npos);
  gst_harness_teardown(h);
  // A missing model file fails the start with its path.
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  EXPECT_NE(runLaunch("filesrc location=" + walk + " ! motionparse ! skelretarget target-model=default ! smplposegen ! "
                      "smplrender model=/no/model.atbm ! fakesink")
                .find("/no/model.atbm"),
            std::string::npos);
}

// A target's clothing offsets dress the body it renders; offsets made for another model are an
// error that names the profile's field.
TEST(SmplRender, TheTargetsClothingOffsetsDressTheBody) {
  NEED_MODEL();
  const std::string dir = writeTemp("dressed.target", "") + ".d";
  TargetProfile p;
  p.bodyModel = model().name;
  p.shape = model().defaultShape();
  TargetView view;
  view.name = view.photo = "front";
  const AtBodyPoseFrame f = standing();
  const JointPositions rest = regressJoints(model(), shapedVertices(model(), f.shape));
  const Vertices body = skin(model(), shapedVertices(model(), f.shape), rest,
                             forwardKinematics(model(), rest, f.rotations, f.translation), f.rotations);
  view.camera = cameraFramingBody(160, 120, body, Eigen::Vector3d::UnitZ());
  p.views.push_back(view);
  saveTargetProfile(p, dir);
  cv::imwrite(dir + "/texture.png", cv::Mat(64, 64, CV_8UC3, cv::Scalar(90, 120, 150)));
  cv::imwrite(dir + "/background.png", cv::Mat(120, 160, CV_8UC3, cv::Scalar(0, 0, 0)));
  auto bodyPixels = [&](const std::vector<float>& offsets) {
    p.surfaceOffsets = offsets;
    saveTargetProfile(p, dir);
    GstHarness* h = renderHarness("target=" + dir + " background=transparent", "video/x-raw,width=160,height=120,framerate=30/1", 30);
    EXPECT_EQ(pushPose(h, f, 0, 30), GST_FLOW_OK);
    GstBuffer* b = gst_harness_pull(h);
    cv::Mat alpha;
    cv::extractChannel(frameOf(b, h), alpha, 3);
    gst_buffer_unref(b);
    gst_harness_teardown(h);
    return cv::countNonZero(alpha > 127);
  };
  const int bare = bodyPixels({}), dressed = bodyPixels(std::vector<float>(model().skinVertices, 0.03f));
  std::printf("smplrender: the bare body covers %d pixels, with 3 cm of clothing %d\n", bare, dressed);
  EXPECT_GT(dressed, bare * 1.1);
  p.surfaceOffsets = std::vector<float>(7, 0.01f);
  saveTargetProfile(p, dir);
  AT_DATA_FILE(walk, "mocap/cmu/131_01.bvh");
  const std::string log = runLaunch("filesrc location=" + walk + " ! motionparse ! skelretarget target-model=default ! smplposegen ! "
                                    "smplrender target=" + dir + " ! fakesink");
  EXPECT_NE(log.find("surface_offsets_mm has 7 values"), std::string::npos) << log;
  std::filesystem::remove_all(dir);
}

// A target made from several views draws the body from the view that saw it from the camera's
// direction (appearance=views, the default); appearance=fused draws its one texture. A view's
// image that is missing or of another size than the texture is an error that names it.
TEST(SmplRender, ATargetsViewsColourTheBodyFromTheirOwnDirection) {
  NEED_MODEL();
  const std::string dir = writeTemp("views.target", "") + ".d";
  const AtBodyPoseFrame f = standing();
  const JointPositions rest = regressJoints(model(), shapedVertices(model(), f.shape));
  const Vertices body = skin(model(), shapedVertices(model(), f.shape), rest,
                             forwardKinematics(model(), rest, f.rotations, f.translation), f.rotations);
  TargetProfile p;
  p.bodyModel = model().name;
  p.shape = model().defaultShape();
  for (const auto& [name, facing] : {std::pair<std::string, Eigen::Vector3d>{"front", Eigen::Vector3d::UnitZ()},
                                     {"back", -Eigen::Vector3d::UnitZ()}}) {
    TargetView view;
    view.name = view.photo = name;
    view.camera = cameraFramingBody(160, 120, body, facing);
    view.pose = f.rotations;
    view.translation = f.translation;
    view.appearance = "appearance_" + name + ".png";
    p.views.push_back(view);
  }
  saveTargetProfile(p, dir);
  // The fused texture grey; the front view saw the body red, the back view blue (BGRA files).
  cv::imwrite(dir + "/texture.png", cv::Mat(64, 64, CV_8UC3, cv::Scalar(128, 128, 128)));
  cv::imwrite(dir + "/appearance_front.png", cv::Mat(64, 64, CV_8UC4, cv::Scalar(0, 0, 255, 255)));
  cv::imwrite(dir + "/appearance_back.png", cv::Mat(64, 64, CV_8UC4, cv::Scalar(255, 0, 0, 255)));
  cv::imwrite(dir + "/background.png", cv::Mat(120, 160, CV_8UC3, cv::Scalar(0, 0, 0)));
  auto bodyColour = [&](const std::string& properties) {
    GstHarness* h = renderHarness("target=" + dir + " background=transparent " + properties,
                                  "video/x-raw,width=160,height=120,framerate=30/1", 30);
    cv::Scalar mean(-1, -1, -1, -1);
    if (pushPose(h, f, 0, 30) == GST_FLOW_OK) {
      GstBuffer* b = gst_harness_pull(h);
      const cv::Mat img = frameOf(b, h);
      cv::Mat alpha;
      cv::extractChannel(img, alpha, 3);
      mean = cv::mean(img, alpha == 255);
      gst_buffer_unref(b);
    }
    gst_harness_teardown(h);
    return mean;  // RGBA
  };
  const cv::Scalar views = bodyColour(""), fused = bodyColour("appearance=fused");
  std::printf("smplrender: the body from the front view's camera, RGB %.0f %.0f %.0f with the views, %.0f %.0f %.0f fused\n",
              views[0], views[1], views[2], fused[0], fused[1], fused[2]);
  EXPECT_GT(views[0], 200);  // the front view's red, and nearly none of the back's blue
  EXPECT_LT(views[2], 60);
  EXPECT_NEAR(fused[0], 128, 3);
  EXPECT_NEAR(fused[2], 128, 3);
  // From behind (the back view's camera), the back view's blue.
  const Camera back = p.views[1].camera;
  char extrinsics[160];
  const Eigen::AngleAxisd r(back.R);
  const Eigen::Vector3d rv = r.angle() * r.axis();
  std::snprintf(extrinsics, sizeof extrinsics, "extrinsics=%.6f,%.6f,%.6f,%.6f,%.6f,%.6f", rv.x(), rv.y(), rv.z(), back.t.x(),
                back.t.y(), back.t.z());
  const cv::Scalar behind = bodyColour(extrinsics);
  EXPECT_GT(behind[2], 200) << behind;
  EXPECT_LT(behind[0], 60) << behind;
  // A view's image gone, or of another size than the texture: the start fails naming it.
  auto startError = [&](const char* appearance) {
    GstElement* e = gst_element_factory_make("smplrender", nullptr);
    GstBus* bus = gst_bus_new();
    gst_element_set_bus(e, bus);
    gst_util_set_object_arg(G_OBJECT(e), "appearance", appearance);
    g_object_set(e, "target", dir.c_str(), nullptr);
    const GstStateChangeReturn r = gst_element_set_state(e, GST_STATE_PAUSED);
    std::string error;
    if (GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR)) {
      GError* err = nullptr;
      gst_message_parse_error(m, &err, nullptr);
      error = err->message;
      g_error_free(err);
      gst_message_unref(m);
    }
    EXPECT_EQ(r == GST_STATE_CHANGE_FAILURE, !error.empty()) << error;
    gst_element_set_state(e, GST_STATE_NULL);
    gst_object_unref(bus);
    gst_object_unref(e);
    return error;
  };
  EXPECT_EQ(startError("views"), "");
  cv::imwrite(dir + "/appearance_back.png", cv::Mat(32, 32, CV_8UC4, cv::Scalar(255, 0, 0, 255)));
  std::string error = startError("views");
  EXPECT_NE(error.find("appearance_back.png: 32x32, the texture 64x64"), std::string::npos) << error;
  std::filesystem::remove(dir + "/appearance_back.png");
  error = startError("views");
  EXPECT_NE(error.find("appearance_back.png"), std::string::npos) << error;
  // appearance=fused does not read them.
  EXPECT_EQ(startError("fused"), "");
  std::filesystem::remove_all(dir);
}

TEST(SmplRender, AThousandFramesAndRestartsInOneProcess) {
  NEED_MODEL();
  GstHarness* h = renderHarness("", "video/x-raw,width=64,height=48,framerate=30/1", 30);
  for (int i = 0; i < 1000; ++i) {
    ASSERT_EQ(pushPose(h, standing(0.001 * i), i, 30), GST_FLOW_OK);
    if (GstBuffer* b = gst_harness_try_pull(h)) gst_buffer_unref(b);
  }
  gst_harness_teardown(h);
  // Two pipelines at once, each with its own context, each started twice.
  AT_DATA_FILE(walk, "mocap/cmu/02_01.bvh");
  auto run = [&](const char* backend, std::string* result) {
    for (int k = 0; k < 2 && result->empty(); ++k)
      *result = runLaunch("filesrc location=" + walk + " ! motionparse ! skelretarget target-model=default ! smplposegen ! "
                          "smplrender backend=" + backend + " ! video/x-raw,width=96,height=72,framerate=30/1 ! fakesink");
  };
  std::string a, b;
  std::thread ta(run, "egl", &a), tb(run, "osmesa", &b);
  ta.join();
  tb.join();
  EXPECT_EQ(a, "");
  EXPECT_EQ(b, "");
}

// The buffers through the element named "count" (an identity) of `description`, run to its end.
int buffersThrough(const std::string& description) {
  GstElement* p = gst_parse_launch(description.c_str(), nullptr);
  if (!p) return -1;
  int n = 0;
  GstElement* count = gst_bin_get_by_name(GST_BIN(p), "count");
  g_object_set(count, "signal-handoffs", TRUE, nullptr);
  g_signal_connect(count, "handoff", G_CALLBACK(+[](GstElement*, GstBuffer*, gpointer n) { ++*static_cast<int*>(n); }), &n);
  gst_object_unref(count);
  gst_element_set_state(p, GST_STATE_PLAYING);
  GstBus* bus = gst_element_get_bus(p);
  GstMessage* m = gst_bus_timed_pop_filtered(bus, 120 * GST_SECOND, static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  if (!m || GST_MESSAGE_TYPE(m) != GST_MESSAGE_EOS) n = -1;
  if (m) gst_message_unref(m);
  gst_object_unref(bus);
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
  return n;
}

// The rate asked of the renderer reaches the motion file's reader: a 120/s BVH drawn at 30
// frames/s is read at 30/s, so no pose is retargeted and fitted only to be dropped; asked
// nothing, the renderer draws the file's rate; asked more, the reader interpolates the poses
// between (rather than the renderer repeating each).
TEST(SmplRender, AMotionFileIsReadAtTheRateDrawn) {
  NEED_MODEL();
  AT_DATA_FILE(walk, "mocap/cmu/02_01.bvh");  // 343 frames at 120/s
  const std::string poses = "filesrc location=" + walk + " ! motionparse ! skelretarget target-model=default ! smplposegen "
                            "! identity name=count ! smplrender ! ";
  EXPECT_EQ(buffersThrough(poses + "video/x-raw,width=64,height=48,framerate=30/1 ! fakesink"), 86);
  // ... through the elements an encoder comes after (they pass the rate on).
  EXPECT_EQ(buffersThrough(poses + "queue ! videoconvert ! video/x-raw,format=I420,width=64,height=48,framerate=30/1 ! fakesink"), 86);
  EXPECT_EQ(buffersThrough(poses + "video/x-raw,width=64,height=48 ! fakesink"), 343);
  EXPECT_EQ(buffersThrough(poses + "video/x-raw,width=64,height=48,framerate=240/1 ! fakesink"), 685);  // 342 intervals of 1/120 s at 1/240
  // A property asking for a rate gives way to the rate drawn.
  EXPECT_EQ(buffersThrough("filesrc location=" + walk + " ! motionparse framerate=60/1 ! skelretarget target-model=default "
                           "! smplposegen ! identity name=count ! smplrender ! video/x-raw,width=64,height=48,framerate=30/1 "
                           "! fakesink"),
            86);
}

TEST(SmplRender, CmuWalkToWebmDecodesToEveryFrame) {
  NEED_MODEL();
  AT_DATA_FILE(walk, "mocap/cmu/02_01.bvh");  // 343 frames at 120/s -> 86 at 30/s
  const std::string webm = writeTemp("walk.webm", "");
  ASSERT_EQ(runLaunch("filesrc location=" + walk + " ! motionparse ! skelretarget target-model=default ! smplposegen ! "
                      "smplrender ! video/x-raw,width=160,height=120,framerate=30/1 ! videoconvert ! vp8enc deadline=1 ! "
                      "webmmux ! filesink location=" + webm),
            "");
  // Decode it and count the frames.
  GstElement* p = gst_parse_launch(("filesrc location=" + webm + " ! decodebin ! fakesink name=sink signal-handoffs=true").c_str(), nullptr);
  ASSERT_TRUE(p);
  int frames = 0;
  GstElement* sink = gst_bin_get_by_name(GST_BIN(p), "sink");
  g_signal_connect(sink, "handoff", G_CALLBACK(+[](GstElement*, GstBuffer*, GstPad*, gpointer n) { ++*static_cast<int*>(n); }),
                   &frames);
  gst_object_unref(sink);
  gst_element_set_state(p, GST_STATE_PLAYING);
  GstBus* bus = gst_element_get_bus(p);
  GstMessage* m = gst_bus_timed_pop_filtered(bus, 60 * GST_SECOND, static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  ASSERT_TRUE(m);
  EXPECT_EQ(GST_MESSAGE_TYPE(m), GST_MESSAGE_EOS);
  gst_message_unref(m);
  gst_object_unref(bus);
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
  EXPECT_EQ(frames, 86);
}

int main(int argc, char** argv) {
  gst_init(&argc, &argv);
  actiontransfer_register_static();
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
