// The offscreen renderer (lib/render) on both GL backends: silhouettes against the CPU projection
// of the same skinned mesh, the two backends against each other, IUV part ids and UVs against
// the atlas, depth ordering, backgrounds, strides and pixel orders, and GL objects over time.
// Pictures of every mode are left in test-output/ (build folder) for people to look at.
#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "body/model_file.h"
#include "render/atlas.h"
#include "common/camera.h"
#include "render/body_framing.h"
#include "render/gl_context.h"
#include "render/mesh_renderer.h"
#include "render/yuv420.h"
#include "test_data.h"
#include "test_model.h"

using namespace at;

namespace {

const BodyModel& model() { return testModel(); }

// A pose with the body's parts apart and turned a little: arms out and bent, a step, a turned head.
BodyPose walkingPose() {
  BodyPose p = restPose();
  p[0] = Eigen::Vector3d(0, 0.35, 0);          // root turned left
  p[1] = Eigen::Vector3d(-0.45, 0, 0.05);      // left hip flexed forward
  p[4] = Eigen::Vector3d(0.6, 0, 0);           // left knee bent
  p[2] = Eigen::Vector3d(0.25, 0, -0.05);      // right hip back
  p[16] = Eigen::Vector3d(0, 0, -0.9);         // left shoulder down from the T
  p[17] = Eigen::Vector3d(0, 0, 0.7);          // right shoulder
  p[18] = Eigen::Vector3d(0, -0.8, 0);         // left elbow bent
  p[15] = Eigen::Vector3d(0, 0.3, 0);          // head turned
  return p;
}

struct Scene {
  BodyPose pose = walkingPose();
  Eigen::Vector3d translation{0.2, 0.95, -0.1};
  Camera camera;
  Vertices skin;  // CPU-skinned skin vertices, for the reference projections
};

Scene makeScene(MeshRenderer& r, int width, int height, const BodyPose& pose = walkingPose()) {
  Scene s;
  s.pose = pose;
  const PosedSkeleton posed = forwardKinematics(model(), r.restJoints(), s.pose, s.translation);
  s.skin = skin(model(), r.shapedVertices(), r.restJoints(), posed, s.pose);
  s.camera = cameraFramingBody(width, height, s.skin, bodyFacing(restPose()));
  return s;
}

void save(const std::string& name, const cv::Mat& rgba) {
  std::system("mkdir -p test-output");
  cv::Mat bgra;
  cv::cvtColor(rgba, bgra, cv::COLOR_RGBA2BGRA);
  cv::imwrite("test-output/" + name + ".png", bgra);
}

// The silhouette of the skinned triangles projected on the CPU (no GL at all), drawn at 4x and
// area-averaged, so its edges sit where coverage crosses one half, like the MSAA mask's.
cv::Mat cpuSilhouette(const Scene& s) {
  const int scale = 4, shift = 4;
  cv::Mat fine(s.camera.height * scale, s.camera.width * scale, CV_8U, cv::Scalar(0));
  for (const auto& t : model().triangles) {
    cv::Point p[3];
    bool behind = false;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d w = s.skin.row(t[k]).transpose().cast<double>();
      behind |= s.camera.toCamera(w).z() <= 0;
      // Pixel centres at integers, in both images: fine pixel centre i maps to (i + 0.5) / 4 - 0.5.
      const Eigen::Vector2d px = (s.camera.project(w).array() + 0.5) * scale - 0.5;
      p[k] = cv::Point(cvRound(px.x() * (1 << shift)), cvRound(px.y() * (1 << shift)));
    }
    if (!behind) cv::fillConvexPoly(fine, p, 3, cv::Scalar(255), cv::LINE_8, shift);
  }
  cv::Mat mask;
  cv::resize(fine, mask, cv::Size(s.camera.width, s.camera.height), 0, 0, cv::INTER_AREA);
  return mask >= 128;
}

cv::Mat alphaAbove(const cv::Mat& rgba, int threshold) {
  std::vector<cv::Mat> ch;
  cv::split(rgba, ch);
  return ch[3] >= threshold;
}

double iou(const cv::Mat& a, const cv::Mat& b) {
  const double inter = cv::countNonZero(a & b), uni = cv::countNonZero(a | b);
  return uni > 0 ? inter / uni : 0;
}

struct Backend {
  std::unique_ptr<GlContext> context;
  std::unique_ptr<MeshRenderer> renderer;
};

Backend open(GlBackend b) {
  Backend x;
  x.context = createGlContext(b);
  x.renderer = std::make_unique<MeshRenderer>(*x.context, model(), model().defaultShape());
  return x;
}

}  // namespace

TEST(GlContext, BothBackendsGiveOpenGl33Core) {
  for (GlBackend b : {GlBackend::Egl, GlBackend::OSMesa, GlBackend::Auto}) {
    auto c = createGlContext(b);
    ASSERT_TRUE(c) << glBackendName(b);
    if (b != GlBackend::Auto) EXPECT_EQ(c->backend(), b);
    EXPECT_NE(c->description().find("OpenGL"), std::string::npos) << c->description();
    CurrentContext current(*c);
    GLint major = 0, minor = 0;
    c->gl().GetIntegerv(GL_MAJOR_VERSION, &major);
    c->gl().GetIntegerv(GL_MINOR_VERSION, &minor);
    EXPECT_GE(major * 10 + minor, 33) << c->description();
  }
}

TEST(MeshRenderer, EveryModeLooksLikeABodyAndIsSavedForPeople) {
  NEED_MODEL();
  auto x = open(GlBackend::Auto);
  const Scene s = makeScene(*x.renderer, 480, 640);
  const cv::Mat reference = cpuSilhouette(s);
  for (RenderMode m : {RenderMode::Texture, RenderMode::Parts, RenderMode::Iuv, RenderMode::Normals, RenderMode::Depth,
                       RenderMode::Mask}) {
    RenderSettings rs;
    rs.mode = m;
    const Eigen::Vector3d c = s.camera.toCamera(s.translation);
    rs.depthNear = c.z() - 0.5;
    rs.depthFar = c.z() + 0.5;
    const cv::Mat img = x.renderer->render(s.pose, s.translation, s.camera, rs);
    save(std::string("render_") + renderModeName(m), img);
    // Every mode covers the body and nothing else.
    EXPECT_GT(iou(alphaAbove(img, 128), reference), 0.97) << renderModeName(m);
  }
}

TEST(MeshRenderer, SilhouetteMatchesTheCpuProjection) {
  NEED_MODEL();
  auto x = open(GlBackend::Auto);
  for (auto size : {cv::Size(640, 480), cv::Size(1280, 720), cv::Size(321, 241)}) {
    const Scene s = makeScene(*x.renderer, size.width, size.height);
    RenderSettings rs;
    rs.mode = RenderMode::Mask;
    const cv::Mat img = x.renderer->render(s.pose, s.translation, s.camera, rs);
    const cv::Mat gpu = alphaAbove(img, 128), cpu = cpuSilhouette(s);
    const double score = iou(gpu, cpu);
    EXPECT_GE(score, 0.98) << size;
    std::printf("silhouette IoU %dx%d: %.4f\n", size.width, size.height, score);
    // The body fills the frame's height the default camera promises (a margin of a fifth).
    cv::Rect box = cv::boundingRect(gpu);
    EXPECT_GT(box.height, 0.7 * size.height) << size;
    EXPECT_GT(box.y, 0) << size;
    EXPECT_LT(box.y + box.height, size.height) << size;
    if (size.width == 640) {
      cv::Mat both;
      cv::merge(std::vector<cv::Mat>{cpu, gpu, cv::Mat::zeros(cpu.size(), CV_8U), cv::Mat(cpu.size(), CV_8U, 255)}, both);
      save("render_silhouette_cpu_red_gpu_green", both);
    }
  }
}

TEST(MeshRenderer, EglAndOSMesaAgreeAwayFromEdges) {
  NEED_MODEL();
  auto egl = open(GlBackend::Egl);
  auto osm = open(GlBackend::OSMesa);
  const Scene s = makeScene(*egl.renderer, 640, 480);
  for (RenderMode m : {RenderMode::Texture, RenderMode::Parts, RenderMode::Normals}) {
    RenderSettings rs;
    rs.mode = m;
    const cv::Mat a = egl.renderer->render(s.pose, s.translation, s.camera, rs);
    const cv::Mat b = osm.renderer->render(s.pose, s.translation, s.camera, rs);
    // Edges: silhouette and part borders, grown by 2 pixels.
    cv::Mat grey, edges;
    cv::cvtColor(a, grey, cv::COLOR_RGBA2GRAY);
    cv::Canny(grey, edges, 10, 30);
    cv::Mat alpha = alphaAbove(a, 1), alphaEdges;
    cv::morphologyEx(alpha, alphaEdges, cv::MORPH_GRADIENT, cv::Mat());
    edges |= alphaEdges;
    cv::dilate(edges, edges, cv::Mat(), cv::Point(-1, -1), 2);
    cv::Mat diff;
    cv::absdiff(a, b, diff);
    const cv::Scalar mean = cv::mean(diff, ~edges);
    for (int ch = 0; ch < 4; ++ch) EXPECT_LT(mean[ch], 1.0) << renderModeName(m) << " channel " << ch;
  }
}

TEST(MeshRenderer, IuvGivesThePartAtBoneMiddlesAndUvsThatMatchTheTexture) {
  NEED_MODEL();
  auto x = open(GlBackend::Auto);
  const Scene s = makeScene(*x.renderer, 640, 480, restPose());  // arms out: every limb in view
  RenderSettings iuvSettings, textureSettings;
  iuvSettings.mode = RenderMode::Iuv;
  const cv::Mat iuv = x.renderer->render(s.pose, s.translation, s.camera, iuvSettings);
  const cv::Mat texture = x.renderer->render(s.pose, s.translation, s.camera, textureSettings);
  const PosedSkeleton posed = forwardKinematics(model(), x.renderer->restJoints(), s.pose, s.translation);
  struct Probe {
    int from, to;
    BodyPart part;
  };
  const Probe probes[] = {{1, 4, BodyPart::LThigh},     {2, 5, BodyPart::RThigh},     {4, 7, BodyPart::LShin},
                          {5, 8, BodyPart::RShin},      {16, 18, BodyPart::LUpperArm}, {17, 19, BodyPart::RUpperArm},
                          {18, 20, BodyPart::LLowerArm}, {19, 21, BodyPart::RLowerArm}, {3, 6, BodyPart::Torso},
                          {15, 15, BodyPart::Head}};
  for (const Probe& p : probes) {
    const Eigen::Vector3d mid = 0.5 * (posed.joints[p.from] + posed.joints[p.to]);
    const Eigen::Vector2d px = s.camera.project(mid);
    const cv::Vec4b v = iuv.at<cv::Vec4b>(cvRound(px.y()), cvRound(px.x()));
    EXPECT_EQ(v[0], static_cast<int>(p.part) + 1) << bodyPartName(p.part) << " at " << px.transpose();
  }
  // UV: the texture render at a pixel is the atlas at that pixel's IUV coordinates.
  const cv::Mat atlas = defaultPartAtlas(model());
  int checked = 0, agree = 0;
  cv::Mat interior = alphaAbove(iuv, 255);
  cv::erode(interior, interior, cv::Mat(), cv::Point(-1, -1), 2);
  for (int y = 0; y < iuv.rows; y += 3)
    for (int x2 = 0; x2 < iuv.cols; x2 += 3) {
      if (!interior.at<std::uint8_t>(y, x2)) continue;
      const cv::Vec4b v = iuv.at<cv::Vec4b>(y, x2);
      const int ax = std::min(atlas.cols - 1, v[1] * atlas.cols / 255);
      const int ay = std::min(atlas.rows - 1, (255 - v[2]) * atlas.rows / 255);
      const cv::Vec4b a = atlas.at<cv::Vec4b>(ay, ax), t = texture.at<cv::Vec4b>(y, x2);
      ++checked;
      agree += std::abs(a[0] - t[0]) + std::abs(a[1] - t[1]) + std::abs(a[2] - t[2]) < 60;
    }
  ASSERT_GT(checked, 500);
  EXPECT_GT(static_cast<double>(agree) / checked, 0.85) << agree << " of " << checked;
}

TEST(MeshRenderer, DepthShowsTheNearSurface) {
  NEED_MODEL();
  auto x = open(GlBackend::Auto);
  const Scene s = makeScene(*x.renderer, 640, 480, restPose());
  const PosedSkeleton posed = forwardKinematics(model(), x.renderer->restJoints(), s.pose, s.translation);
  RenderSettings rs;
  rs.mode = RenderMode::Depth;
  const double pelvisZ = s.camera.toCamera(posed.joints[0]).z();
  rs.depthNear = pelvisZ - 0.5;
  rs.depthFar = pelvisZ + 0.5;
  const cv::Mat img = x.renderer->render(s.pose, s.translation, s.camera, rs);
  for (int j : {0, 3, 6, 12}) {  // trunk joints: the body's front is between them and the camera
    const Eigen::Vector2d px = s.camera.project(posed.joints[j]);
    const int grey = img.at<cv::Vec4b>(cvRound(px.y()), cvRound(px.x()))[0];
    const double jointZ = s.camera.toCamera(posed.joints[j]).z();
    const double surfaceZ = rs.depthFar - (grey - 1) / 254.0 * (rs.depthFar - rs.depthNear);
    EXPECT_LT(surfaceZ, jointZ - 0.03) << "joint " << j;
    EXPECT_GT(surfaceZ, jointZ - 0.25) << "joint " << j;
  }
  EXPECT_EQ(img.at<cv::Vec4b>(0, 0), cv::Vec4b(0, 0, 0, 0));
}

TEST(MeshRenderer, BackgroundsTransparentColourAndImage) {
  NEED_MODEL();
  auto x = open(GlBackend::Auto);
  const Scene s = makeScene(*x.renderer, 320, 240);
  RenderSettings rs;
  cv::Mat img = x.renderer->render(s.pose, s.translation, s.camera, rs);
  EXPECT_EQ(img.at<cv::Vec4b>(0, 0), cv::Vec4b(0, 0, 0, 0));
  // Over transparency the edges carry straight alpha (what compositor expects): a white mask is
  // white wherever any of it covers the pixel, not grey at its anti-aliased edge.
  rs.mode = RenderMode::Mask;
  img = x.renderer->render(s.pose, s.translation, s.camera, rs);
  int edges = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int xx = 0; xx < img.cols; ++xx) {
      const cv::Vec4b p = img.at<cv::Vec4b>(y, xx);
      if (p[3] == 0) continue;
      edges += p[3] < 255;
      ASSERT_GE(std::min({p[0], p[1], p[2]}), 250) << xx << "," << y << " alpha " << int(p[3]);
    }
  EXPECT_GT(edges, 100);  // anti-aliased edges exist
  rs.mode = RenderMode::Texture;
  Background colour;
  colour.kind = Background::Kind::Colour;
  colour.colour = {10, 200, 30, 255};
  x.renderer->setBackground(colour);
  img = x.renderer->render(s.pose, s.translation, s.camera, rs);
  EXPECT_EQ(img.at<cv::Vec4b>(5, 5), cv::Vec4b(10, 200, 30, 255));
  // An image of another size is scaled to the frame: left half red, right half blue.
  Background picture;
  picture.kind = Background::Kind::Image;
  picture.image = cv::Mat(50, 80, CV_8UC4, cv::Scalar(255, 0, 0, 255));
  picture.image(cv::Rect(40, 0, 40, 50)).setTo(cv::Scalar(0, 0, 255, 255));
  x.renderer->setBackground(picture);
  img = x.renderer->render(s.pose, s.translation, s.camera, rs);
  save("render_background_image", img);
  EXPECT_EQ(img.at<cv::Vec4b>(3, 3), cv::Vec4b(255, 0, 0, 255));
  EXPECT_EQ(img.at<cv::Vec4b>(236, 316), cv::Vec4b(0, 0, 255, 255));
  // The body is drawn over it, and data modes ignore the background.
  const Eigen::Vector2d pelvis = s.camera.project(s.translation);
  const cv::Vec4b body = img.at<cv::Vec4b>(cvRound(pelvis.y()), cvRound(pelvis.x()));
  EXPECT_FALSE(body == cv::Vec4b(255, 0, 0, 255) || body == cv::Vec4b(0, 0, 255, 255));
  rs.mode = RenderMode::Mask;
  img = x.renderer->render(s.pose, s.translation, s.camera, rs);
  EXPECT_EQ(img.at<cv::Vec4b>(3, 3), cv::Vec4b(0, 0, 0, 0));
}

// Multisampled frames do their GL work only in the box the body's bones can reach: a box too
// small would cut off a hand or a foot. Each pixel the exact (single-sample) IUV render gives
// the body must be the body's in the multisampled mask too: framed, leaving the frame at the
// side, and so near the camera that part of the body is behind it.
TEST(MeshRenderer, TheMultisampledBodyIsNeverCutOff) {
  NEED_MODEL();
  auto x = open(GlBackend::Auto);
  Scene framed = makeScene(*x.renderer, 320, 240);
  Scene leaving = framed;
  leaving.camera.K(0, 2) += 0.5 * leaving.camera.width;  // the body half out at the frame's right
  Scene near = framed;
  near.camera.t = -near.camera.R * (near.translation + Eigen::Vector3d(0, 0.3, 0.35));  // inside the chest's reach
  Background colour;
  colour.kind = Background::Kind::Colour;
  colour.colour = {10, 200, 30, 255};
  int scene = 0;
  for (const Scene* sc : {&framed, &leaving, &near}) {
    RenderSettings rs;
    rs.antialias = Antialias::Multisample;
    rs.mode = RenderMode::Iuv;
    const cv::Mat iuv = x.renderer->render(sc->pose, sc->translation, sc->camera, rs);
    rs.mode = RenderMode::Mask;
    x.renderer->setBackground(Background{});
    const cv::Mat mask = x.renderer->render(sc->pose, sc->translation, sc->camera, rs);
    rs.mode = RenderMode::Parts;
    x.renderer->setBackground(colour);
    const cv::Mat parts = x.renderer->render(sc->pose, sc->translation, sc->camera, rs);
    save("render_never_cut_off_" + std::to_string(scene), parts);
    std::vector<cv::Mat> ch;
    cv::split(iuv, ch);
    cv::Mat body = ch[0] > 0, interior;
    cv::erode(body, interior, cv::Mat());  // a pixel with the body all round: no sample can miss it
    const int bodyPixels = cv::countNonZero(body);
    EXPECT_GT(bodyPixels, 500) << "scene " << scene;
    const cv::Mat covered = alphaAbove(mask, 1);
    EXPECT_EQ(cv::countNonZero(interior & ~covered), 0) << "scene " << scene << ": body pixels left out of the box";
    // ... and where the body is not, the frame is its background.
    int wrong = 0;
    for (int y = 0; y < parts.rows; ++y)
      for (int xx = 0; xx < parts.cols; ++xx)
        if (!covered.at<std::uint8_t>(y, xx)) wrong += parts.at<cv::Vec4b>(y, xx) != cv::Vec4b(10, 200, 30, 255);
    EXPECT_EQ(wrong, 0) << "scene " << scene;
    ++scene;
  }
}

TEST(MeshRenderer, StridesAndPixelOrders) {
  NEED_MODEL();
  auto x = open(GlBackend::Auto);
  const Scene s = makeScene(*x.renderer, 161, 97);
  RenderSettings rs;
  rs.mode = RenderMode::Parts;
  const cv::Mat rgba = x.renderer->render(s.pose, s.translation, s.camera, rs);
  const size_t stride = 161 * 4 + 60;
  std::vector<std::uint8_t> buf(stride * 97, 0xAB);
  x.renderer->render(s.pose, s.translation, s.camera, rs, PixelOrder::BGRA, buf.data(), stride);
  for (int y = 0; y < 97; ++y) {
    for (int xx = 0; xx < 161; ++xx) {
      const std::uint8_t* p = &buf[y * stride + 4 * xx];
      const cv::Vec4b q = rgba.at<cv::Vec4b>(y, xx);
      ASSERT_TRUE(p[0] == q[2] && p[1] == q[1] && p[2] == q[0] && p[3] == q[3]) << xx << "," << y;
    }
    for (size_t pad = 161 * 4; pad < stride; ++pad) ASSERT_EQ(buf[y * stride + pad], 0xAB) << "row " << y;
  }
  EXPECT_THROW(x.renderer->render(s.pose, s.translation, s.camera, rs, PixelOrder::RGBA, buf.data(), 161 * 4 - 4),
               RenderError);
  Camera empty = s.camera;
  empty.width = 0;
  EXPECT_THROW(x.renderer->render(s.pose, s.translation, empty, rs), RenderError);
}

TEST(MeshRenderer, NoGlObjectsLeakOverAThousandFramesOrRenderers) {
  NEED_MODEL();
  auto x = open(GlBackend::Auto);
  // Mesa hands out names in increasing order and does not reuse them soon, so: nothing created
  // per frame means the next name moves by one per probe; nothing leaked means every name given
  // out since the first probe is no longer an object.
  const GlFunctions& gl = x.context->gl();
  auto nextNames = [&] {
    CurrentContext current(*x.context);
    GLuint b = 0, t = 0;
    gl.GenBuffers(1, &b);
    gl.GenTextures(1, &t);
    gl.DeleteBuffers(1, &b);
    gl.DeleteTextures(1, &t);
    return std::make_pair(b, t);
  };
  Scene s = makeScene(*x.renderer, 96, 128);
  RenderSettings rs;
  rs.antialias = Antialias::Multisample;  // both targets made
  x.renderer->render(s.pose, s.translation, s.camera, rs);
  const int live = x.renderer->liveObjects();
  const auto before = nextNames();
  BodyPose pose = s.pose;
  for (int i = 0; i < 1000; ++i) {
    pose[18] = Eigen::Vector3d(0, -0.001 * i, 0);
    rs.mode = static_cast<RenderMode>(i % 6);
    rs.antialias = static_cast<Antialias>(i % 3);
    x.renderer->render(pose, s.translation, s.camera, rs);
  }
  rs.antialias = Antialias::Multisample;  // the first frame's targets again
  x.renderer->render(pose, s.translation, s.camera, rs);
  EXPECT_EQ(x.renderer->liveObjects(), live);
  const auto after = nextNames();
  EXPECT_EQ(after.first, before.first + 1);
  EXPECT_EQ(after.second, before.second + 1);
  // Renderers made and dropped on one context give every object back.
  for (int i = 0; i < 5; ++i) {
    MeshRenderer r(*x.context, model(), model().defaultShape());
    r.render(pose, s.translation, s.camera, rs);
  }
  const auto last = nextNames();
  EXPECT_GT(last.first, after.first + 1);  // the renderers did make objects
  CurrentContext current(*x.context);
  for (GLuint n = after.first + 1; n < last.first; ++n) EXPECT_FALSE(gl.IsBuffer(n)) << "buffer " << n;
  for (GLuint n = after.second + 1; n < last.second; ++n) EXPECT_FALSE(gl.IsTexture(n)) << "texture " << n;
}

TEST(MeshRenderer, ShapeChangesTheBody) {
  NEED_MODEL();
  auto x = open(GlBackend::Auto);
  const Scene s = makeScene(*x.renderer, 320, 240, restPose());
  RenderSettings rs;
  rs.mode = RenderMode::Mask;
  const int before = cv::countNonZero(alphaAbove(x.renderer->render(s.pose, s.translation, s.camera, rs), 128));
  x.renderer->setShape(parseShapeParameters(model(), "weight=1,muscle=1"));
  const int after = cv::countNonZero(alphaAbove(x.renderer->render(s.pose, s.translation, s.camera, rs), 128));
  EXPECT_GT(after, before * 1.1);
}

// The body meets the plate without a halo: over an image background its edge pixels are blends
// of the body's colour and the plate's (its coverage), never darker or lighter than both (a
// dark or bright ring, as premultiplied alpha composited twice or a mask grown past the body
// would give). A red body over a green plate: every pixel is red + green = 255, nothing blue.
// Clothing offsets move the outline out, and the edge stays clean.
TEST(MeshRenderer, TheBodysEdgeBlendsWithThePlateWithoutAHalo) {
  NEED_MODEL();
  auto x = open(GlBackend::Auto);
  x.renderer->setAtlas(cv::Mat(64, 64, CV_8UC4, cv::Scalar(255, 0, 0, 255)));
  Background plate;
  plate.kind = Background::Kind::Image;
  plate.image = cv::Mat(240, 320, CV_8UC4, cv::Scalar(0, 255, 0, 255));
  x.renderer->setBackground(plate);
  const Scene s = makeScene(*x.renderer, 320, 240);
  for (Antialias aa : {Antialias::Edge, Antialias::Multisample}) {
    RenderSettings rs;
    rs.antialias = aa;
    const std::string name = aa == Antialias::Edge ? "edge" : "multisample";
    x.renderer->setSurfaceOffsets({});
    int bodyPixels = 0;
    for (int dressed = 0; dressed < 2; ++dressed) {
      if (dressed) x.renderer->setSurfaceOffsets(std::vector<float>(model().skinVertices, 0.02f));
      const cv::Mat img = x.renderer->render(s.pose, s.translation, s.camera, rs);
      save("render_edge_" + name + (dressed ? "_dressed" : ""), img);
      int worst = 0, here = 0, edge = 0;
      for (int y = 0; y < img.rows; ++y)
        for (int xx = 0; xx < img.cols; ++xx) {
          const cv::Vec4b p = img.at<cv::Vec4b>(y, xx);
          worst = std::max({worst, std::abs(p[0] + p[1] - 255), static_cast<int>(p[2])});
          edge += p[0] > 20 && p[1] > 20;
          here += p[0] > 128;
        }
      std::printf("%s edge against the plate%s: %d body pixels, %d blended, largest departure from a red-green blend %d\n",
                  name.c_str(), dressed ? " (offsets 2 cm)" : "", here, edge, worst);
      EXPECT_LE(worst, 3) << name;    // rounding only
      EXPECT_GT(edge, 100) << name;   // anti-aliased: the edge is blended, not cut
      if (dressed) EXPECT_GT(here, bodyPixels * 1.05) << name;
      bodyPixels = here;
    }
  }
  EXPECT_THROW(x.renderer->setSurfaceOffsets(std::vector<float>(7, 0.0f)), std::invalid_argument);
}

// The edge anti-aliasing looks like multisampling where a viewer sees it, the silhouette against
// the plate, and leaves the body's inside exactly as drawn: the textured body over a photo-like
// plate (a gradient with stripes), drawn without anti-aliasing, with the edge one and with 4x MSAA.
TEST(MeshRenderer, TheEdgeAntialiasLooksLikeMultisamplingAndKeepsTheInsideSharp) {
  NEED_MODEL();
  auto x = open(GlBackend::Auto);
  Background plate;
  plate.kind = Background::Kind::Image;
  plate.image = cv::Mat(240, 320, CV_8UC4);
  for (int y = 0; y < 240; ++y)
    for (int xx = 0; xx < 320; ++xx)
      plate.image.at<cv::Vec4b>(y, xx) = cv::Vec4b(static_cast<std::uint8_t>(xx * 255 / 319), (y / 8) % 2 ? 200 : 60, 120, 255);
  x.renderer->setBackground(plate);
  const Scene s = makeScene(*x.renderer, 320, 240);
  auto draw = [&](Antialias aa) {
    RenderSettings rs;
    rs.antialias = aa;
    const cv::Mat img = x.renderer->render(s.pose, s.translation, s.camera, rs);
    save(std::string("render_antialias_") + (aa == Antialias::None ? "none" : aa == Antialias::Edge ? "edge" : "multisample"), img);
    cv::Mat rgb;
    cv::cvtColor(img, rgb, cv::COLOR_RGBA2RGB);
    return rgb;
  };
  const cv::Mat none = draw(Antialias::None), edge = draw(Antialias::Edge), msaa = draw(Antialias::Multisample);
  RenderSettings maskSettings;
  maskSettings.mode = RenderMode::Mask;
  maskSettings.antialias = Antialias::None;
  x.renderer->setBackground(Background{});
  const cv::Mat body = alphaAbove(x.renderer->render(s.pose, s.translation, s.camera, maskSettings), 128);
  cv::Mat inside, around;
  cv::erode(body, inside, cv::Mat());
  cv::dilate(body, around, cv::Mat());
  const cv::Mat silhouette = around & ~inside;  // the pixels on either side of the outline
  ASSERT_GT(cv::countNonZero(silhouette), 300);
  // Inside, the edge mode is the plain drawing, pixel for pixel.
  cv::Mat differs;
  cv::reduce(cv::Mat(none != edge).reshape(1, none.rows * none.cols), differs, 1, cv::REDUCE_MAX);
  EXPECT_EQ(cv::countNonZero(differs.reshape(1, none.rows) & inside), 0);
  // Along the outline, it is nearer the multisampled image than the plain drawing is.
  auto meanDifference = [&](const cv::Mat& a, const cv::Mat& b) {
    cv::Mat d;
    cv::absdiff(a, b, d);
    const cv::Scalar m = cv::mean(d, silhouette);
    return (m[0] + m[1] + m[2]) / 3;
  };
  const double plain = meanDifference(none, msaa), smoothed = meanDifference(edge, msaa);
  std::printf("along the outline, mean difference from 4x MSAA: no anti-aliasing %.1f, edge %.1f (of 255)\n", plain, smoothed);
  EXPECT_LT(smoothed, 0.8 * plain);
  // And nowhere else does it change the frame: outside the outline it is the plate.
  cv::reduce(cv::Mat(edge != none).reshape(1, none.rows * none.cols), differs, 1, cv::REDUCE_MAX);
  EXPECT_EQ(cv::countNonZero(differs.reshape(1, none.rows) & ~around), 0);
}

// An I420 frame as one image: Y, then U and V side by side below it (for comparing planes).
struct I420Frame {
  cv::Mat y, u, v;
  I420Frame(int width, int height)
      : y(height, width, CV_8U, cv::Scalar(7)), u((height + 1) / 2, (width + 1) / 2, CV_8U, cv::Scalar(7)),
        v((height + 1) / 2, (width + 1) / 2, CV_8U, cv::Scalar(7)) {}
  I420Planes planes() { return {y.data, u.data, v.data, y.step, u.step, v.step}; }
  double worst(const I420Frame& o) const {
    return std::max({cv::norm(y, o.y, cv::NORM_INF), cv::norm(u, o.u, cv::NORM_INF), cv::norm(v, o.v, cv::NORM_INF)});
  }
};

// The converter gives OpenCV's BT.601 limited-range I420 to within rounding, BT.709 and full
// range by their definitions, odd sizes with the last row and column counted twice, and a
// part converted into its place in a frame the same as the whole frame converted.
TEST(Yuv420, MatchesOpenCvAndTheDefinitions) {
  // Random colours, each on 2x2 pixels: OpenCV takes a block's chroma from one of its pixels,
  // the converter from their mean.
  cv::Mat blocks(45, 60, CV_8UC4), rgba;
  cv::randu(blocks, cv::Scalar::all(0), cv::Scalar::all(256));
  cv::resize(blocks, rgba, cv::Size(120, 90), 0, 0, cv::INTER_NEAREST);
  I420Frame ours(120, 90);
  rgbaToI420(rgba, false, YuvMatrix{}, ours.planes());
  cv::Mat theirs;
  cv::cvtColor(rgba, theirs, cv::COLOR_RGBA2YUV_I420);  // one block: Y, then U, then V
  const cv::Mat theirU(45, 60, CV_8U, theirs.data + 120 * 90), theirV(45, 60, CV_8U, theirs.data + 120 * 90 + 45 * 60);
  EXPECT_LE(cv::norm(ours.y, theirs.rowRange(0, 90), cv::NORM_INF), 1);
  EXPECT_LE(cv::norm(ours.u, theirU, cv::NORM_INF), 1);
  EXPECT_LE(cv::norm(ours.v, theirV, cv::NORM_INF), 1);
  rgba.col(7).setTo(cv::Scalar(255, 0, 0, 255));
  rgba.row(8).setTo(cv::Scalar(0, 0, 255, 255));
  rgbaToI420(rgba, false, YuvMatrix{}, ours.planes());
  // Pure colours by the definitions: BT.709 limited, and BT.601 full range.
  auto one = [](cv::Scalar colour, const YuvMatrix& m) {
    I420Frame f(2, 2);
    rgbaToI420(cv::Mat(2, 2, CV_8UC4, colour), false, m, f.planes());
    return cv::Vec3i(f.y.at<uchar>(0, 0), f.u.at<uchar>(0, 0), f.v.at<uchar>(0, 0));
  };
  const YuvMatrix bt709{0.2126, 0.0722, false};
  EXPECT_EQ(one(cv::Scalar(255, 255, 255, 255), bt709), cv::Vec3i(235, 128, 128));
  EXPECT_EQ(one(cv::Scalar(0, 0, 0, 255), bt709), cv::Vec3i(16, 128, 128));
  EXPECT_EQ(one(cv::Scalar(255, 0, 0, 255), bt709), cv::Vec3i(63, 102, 240));
  EXPECT_EQ(one(cv::Scalar(0, 0, 255, 255), YuvMatrix{0.299, 0.114, true}), cv::Vec3i(29, 255, 107));
  // BGRA order, an odd size, a part into its place.
  cv::Mat bgra;
  cv::cvtColor(rgba, bgra, cv::COLOR_RGBA2BGRA);
  I420Frame swapped(120, 90);
  rgbaToI420(bgra, true, YuvMatrix{}, swapped.planes());
  EXPECT_EQ(ours.worst(swapped), 0);
  I420Frame odd(119, 89), oddTwice(120, 90);
  rgbaToI420(rgba(cv::Rect(0, 0, 119, 89)), false, YuvMatrix{}, odd.planes());
  cv::Mat padded;
  cv::copyMakeBorder(rgba(cv::Rect(0, 0, 119, 89)), padded, 0, 1, 0, 1, cv::BORDER_REPLICATE | cv::BORDER_ISOLATED);
  rgbaToI420(padded, false, YuvMatrix{}, oddTwice.planes());
  EXPECT_EQ(cv::norm(odd.y, oddTwice.y(cv::Rect(0, 0, 119, 89)), cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(odd.u, oddTwice.u, cv::NORM_INF), 0);
  I420Frame part = ours;
  part.y = ours.y.clone(), part.u = ours.u.clone(), part.v = ours.v.clone();
  part.y(cv::Rect(20, 10, 40, 30)).setTo(0);
  part.u(cv::Rect(10, 5, 20, 15)).setTo(0);
  rgbaToI420(rgba(cv::Rect(20, 10, 40, 30)), false, YuvMatrix{}, part.planes(), 20, 10);
  EXPECT_EQ(ours.worst(part), 0);
  EXPECT_THROW(rgbaToI420(rgba, false, YuvMatrix{}, part.planes(), 1, 0), std::invalid_argument);
}

// renderI420 is the RGBA frame converted: over an image, a colour and transparency (black), on
// the edge-anti-aliased and the plain paths, frame after frame as the body moves (the background
// comes back where the body was), and after the background changes.
TEST(MeshRenderer, I420FramesAreTheRgbaFramesConverted) {
  NEED_MODEL();
  auto x = open(GlBackend::Auto);
  const int w = 322, h = 240;
  Scene s = makeScene(*x.renderer, w, h);
  Background plate;
  plate.kind = Background::Kind::Image;
  plate.image = cv::Mat(h, w, CV_8UC4);
  for (int y = 0; y < h; ++y)
    for (int xx = 0; xx < w; ++xx) plate.image.at<cv::Vec4b>(y, xx) = cv::Vec4b(xx % 256, y, (xx * 7 + y * 3) % 256, 255);
  Background blue;
  blue.kind = Background::Kind::Colour;
  blue.colour = {20, 40, 220, 255};
  Background black = blue;
  black.colour = {0, 0, 0, 255};
  const YuvMatrix bt709{0.2126, 0.0722, false};
  for (Antialias aa : {Antialias::Edge, Antialias::None}) {
    RenderSettings rs;
    rs.antialias = aa;
    for (const Background* bg : std::initializer_list<const Background*>{&plate, &blue, nullptr}) {
      x.renderer->setBackground(bg ? *bg : Background{});
      for (int step = 0; step < 3; ++step) {
        const Eigen::Vector3d at = s.translation + Eigen::Vector3d(0.25 * (step - 1), 0, 0);
        I420Frame direct(w, h), converted(w, h);
        x.renderer->renderI420(s.pose, at, s.camera, rs, bt709, direct.planes());
        // Transparency drops to black: the same as a black background.
        if (!bg) x.renderer->setBackground(black);
        rgbaToI420(x.renderer->render(s.pose, at, s.camera, rs), false, bt709, converted.planes());
        if (!bg) x.renderer->setBackground(Background{});
        EXPECT_EQ(direct.worst(converted), 0) << "step " << step << (aa == Antialias::Edge ? ", edge" : ", none")
                                              << (bg == &plate ? ", image" : bg ? ", colour" : ", transparent");
      }
    }
  }
  RenderSettings depth;
  depth.mode = RenderMode::Depth;
  I420Frame f(w, h);
  EXPECT_THROW(x.renderer->renderI420(s.pose, s.translation, s.camera, depth, bt709, f.planes()), RenderError);
}

TEST(Camera, ParsesAndRejects) {
  const Eigen::Matrix3d K = parseIntrinsics("500, 510, 320.5, 240");
  EXPECT_DOUBLE_EQ(K(0, 0), 500);
  EXPECT_DOUBLE_EQ(K(1, 1), 510);
  EXPECT_DOUBLE_EQ(K(0, 2), 320.5);
  EXPECT_THROW(parseIntrinsics("500,510,320"), std::invalid_argument);
  EXPECT_THROW(parseIntrinsics("-1,510,320,240"), std::invalid_argument);
  EXPECT_THROW(parseIntrinsics("500,510,320,x"), std::invalid_argument);
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  parseExtrinsics("0,3.14159265358979,0, 0,-1,4", R, t);
  EXPECT_NEAR(R(0, 0), -1, 1e-9);
  EXPECT_NEAR(t.z(), 4, 1e-12);
  EXPECT_THROW(parseExtrinsics("0,0,0,1,2", R, t), std::invalid_argument);
}
