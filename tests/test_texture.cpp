// The UV texture step (lib/texture) against known truth: texture the body with a known image,
// render it from the front, the side and the back with the GL renderer, rebuild the texture from
// those three pictures, compare in UV space.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <memory>
#include <cmath>
#include <cstdlib>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "render/body_framing.h"
#include "render/gl_context.h"
#include "render/mesh_renderer.h"
#include "target/keyframes.h"
#include "test_data.h"
#include "test_model.h"
#include "texture/uv_texture.h"

using namespace at;

namespace {

const BodyModel& model() { return testModel(); }

// A smooth, colourful pattern: every texel differs from its neighbours a little, from far texels a lot.
cv::Mat knownAtlas(int size) {
  cv::Mat a(size, size, CV_8UC4);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x)
      a.at<cv::Vec4b>(y, x) = cv::Vec4b(cv::saturate_cast<std::uint8_t>(128 + 100 * std::sin(2 * M_PI * x / 40.0)),
                                        cv::saturate_cast<std::uint8_t>(128 + 100 * std::cos(2 * M_PI * y / 32.0)),
                                        cv::saturate_cast<std::uint8_t>(128 + 90 * std::sin(2 * M_PI * (x + y) / 56.0)), 255);
  return a;
}

// The body drawn with the renderer's atlas from `camera`, as a photo of it: the picture, the
// person mask from its alpha, and the skin that was drawn.
TextureView renderedView(MeshRenderer& renderer, const BodyPose& pose, const Eigen::Vector3d& translation,
                         const Vertices& skinned, const Camera& camera) {
  TextureView view;
  view.camera = camera;
  RenderSettings rs;
  rs.mode = RenderMode::Texture;
  const cv::Mat rgba = renderer.render(pose, translation, view.camera, rs);
  cv::cvtColor(rgba, view.rgb, cv::COLOR_RGBA2RGB);
  std::vector<cv::Mat> ch;
  cv::split(rgba, ch);
  view.personMask = ch[3] > 128;
  view.skin = skinned;
  return view;
}

// Arms out and legs apart, as a person poses for a scan, so that three views see most skin.
struct ScanPose {
  BodyPose pose = restPose();
  Eigen::Vector3d translation{0, 0.95, 0};
  Vertices skinned;
  explicit ScanPose(const MeshRenderer& renderer) {
    pose[1] = Eigen::Vector3d(0, 0, 0.3);
    pose[2] = Eigen::Vector3d(0, 0, -0.3);
    const PosedSkeleton posed = forwardKinematics(model(), renderer.restJoints(), pose, translation);
    skinned = skin(model(), renderer.shapedVertices(), renderer.restJoints(), posed, pose);
  }
  // The paper's three photos of the body wearing `atlas`: front, left side, back, a little above.
  std::vector<TextureView> threePhotos(MeshRenderer& renderer, const cv::Mat& atlas) const {
    renderer.setAtlas(atlas);
    std::system("mkdir -p test-output");
    std::vector<TextureView> views;
    for (const Eigen::Vector3d& facing : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0, -1)})
      views.push_back(renderedView(renderer, pose, translation, skinned, cameraFramingBody(720, 960, skinned, facing, 40.0, 15.0)));
    return views;
  }
};

// The synthetic set-up of the texture tests: the body wearing a known 256-texel atlas, posed for
// a scan, in a renderer of its own.
struct KnownTextureScan {
  const int atlasSize = 256;
  std::unique_ptr<GlContext> context = createGlContext(GlBackend::Auto);
  MeshRenderer renderer{*context, model(), model().defaultShape()};
  const cv::Mat truth = knownAtlas(atlasSize);
  const ScanPose scan{renderer};
  const UvTexelMap map = buildUvTexelMap(model(), atlasSize);
};

// PSNR of a fused atlas against the true one (RGB) over the texels some view saw.
double psnrOnSeen(const FusedTexture& f, const cv::Mat& truthRgb) {
  double squared = 0;
  int n = 0;
  for (int y = 0; y < f.atlas.rows; ++y)
    for (int x = 0; x < f.atlas.cols; ++x) {
      if (!f.seen.at<std::uint8_t>(y, x)) continue;
      const cv::Vec3b a = f.atlas.at<cv::Vec3b>(y, x), b = truthRgb.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) squared += (a[c] - b[c]) * (a[c] - b[c]);
      n += 3;
    }
  return 10 * std::log10(255.0 * 255.0 / (squared / n));
}

// With AT_DEBUG_TEXTURE set: per body part, its skin area and how much of it is not `known`.
void printUnknownByPart(const UvTexelMap& map, const cv::Mat& known) {
  if (!std::getenv("AT_DEBUG_TEXTURE")) return;
  std::map<int, double> unknownByPart, allByPart;
  for (int i = 0; i < map.size * map.size; ++i) {
    const int t = map.triangle[i];
    if (t < 0) continue;
    const int part = static_cast<int>(model().parts[model().uvVertexSource[model().uvTriangles[t][2]]]);
    allByPart[part] += map.area[i];
    if (!known.data[i]) unknownByPart[part] += map.area[i];
  }
  for (auto& [p, c] : allByPart) std::printf("part %s: %.4f m2, %.4f unseen\n", bodyPartName(static_cast<BodyPart>(p)), c, unknownByPart[p]);
}

}  // namespace

TEST(UvTexture, RebuildsAKnownTextureFromThreeRenderedViews) {
  NEED_MODEL();
  KnownTextureScan known;
  const int atlasSize = known.atlasSize;
  MeshRenderer& renderer = known.renderer;
  const cv::Mat& truth = known.truth;
  const ScanPose& scan = known.scan;
  const UvTexelMap& map = known.map;
  ASSERT_GT(map.texels(), atlasSize * atlasSize / 4);
  std::vector<ViewSamples> samples;
  int index = 0;
  for (const TextureView& view : scan.threePhotos(renderer, truth)) {
    samples.push_back(sampleView(model(), map, view));
    cv::Mat bgr;
    cv::cvtColor(view.rgb, bgr, cv::COLOR_RGB2BGR);
    cv::imwrite("test-output/texture_view" + std::to_string(index++) + ".png", bgr);
  }
  const BodyPose& pose = scan.pose;
  const Eigen::Vector3d& translation = scan.translation;
  const Vertices& skinned = scan.skinned;
  const std::vector<int> mirror = buildMirrorTexels(model(), map);
  const int withMirror = static_cast<int>(std::count_if(mirror.begin(), mirror.end(), [](int j) { return j >= 0; }));
  EXPECT_GT(withMirror, 0.97 * map.texels()) << "the MakeHuman mesh is symmetric";
  const FusedTexture fused = fuseViews(map, samples, mirror);
  cv::Mat truthRgb, bgr;
  cv::cvtColor(truth, truthRgb, cv::COLOR_RGBA2RGB);
  cv::cvtColor(fused.atlas, bgr, cv::COLOR_RGB2BGR);
  cv::imwrite("test-output/texture_rebuilt.png", bgr);
  cv::imwrite("test-output/texture_seen.png", fused.seen | (fused.mirrored / 2));
  const double psnr = psnrOnSeen(fused, truthRgb);
  // And over the texels filled from their mirror (the test pattern is not symmetric, so this
  // only says the fill is in place; it is not truth).
  std::printf("synthetic texture: texels seen %.3f, seen or mirrored %.3f; skin area seen %.3f, seen or mirrored %.3f; "
              "PSNR on seen texels %.2f dB\n", fused.coverage, fused.mirroredCoverage, fused.areaCoverage,
              fused.mirroredAreaCoverage, psnr);
  EXPECT_GE(psnr, 25.0);
  // Three views at chest height cannot see the soles, the inner thighs, the armpits or inside the
  // mouth (texture_unseen_red_mirrored_blue.png shows where the rest is): about 79% is seen,
  // 86% with the mirrored fill (arms raised and legs wider give no more: the hands and the inner
  // arms turn away instead). The rest is inpainted.
  EXPECT_GE(fused.coverage, 0.75);
  EXPECT_GE(fused.mirroredCoverage, 0.84);
  {  // Where the unseen skin is, for people to look at: red on the body, from four sides.
    cv::Mat where(atlasSize, atlasSize, CV_8UC4, cv::Scalar(230, 230, 230, 255));
    cv::Mat body = map.bodyMask();
    cv::dilate(body, body, cv::Mat(), cv::Point(-1, -1), 2);  // off-body texels grey, so seams do not bleed red
    where.setTo(cv::Scalar(230, 40, 40, 255), body & ~(fused.seen | fused.mirrored));
    where.setTo(cv::Scalar(120, 120, 240, 255), fused.mirrored);
    renderer.setAtlas(where);
    std::vector<cv::Mat> sides;
    for (const Eigen::Vector3d& facing : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0, -1),
                                          Eigen::Vector3d(-1, 0, 0)}) {
      cv::Mat img = renderer.render(pose, translation, cameraFramingBody(450, 800, skinned, facing), RenderSettings{});
      cv::cvtColor(img, img, cv::COLOR_RGBA2BGR);
      sides.push_back(img);
    }
    cv::Mat sheet;
    cv::hconcat(sides, sheet);
    cv::imwrite("test-output/texture_unseen_red_mirrored_blue.png", sheet);
  }
  printUnknownByPart(map, fused.seen | fused.mirrored);
  // One view sees less than three.
  const FusedTexture front = fuseViews(map, {samples[0]});
  EXPECT_LT(front.coverage, fused.coverage - 0.2);
}

TEST(UvTexture, ViewsFromCamerasOfAnotherWhiteBalanceAreMadeToAgree) {
  NEED_MODEL();
  KnownTextureScan known;
  const cv::Mat& truth = known.truth;
  const UvTexelMap& map = known.map;
  std::vector<TextureView> views = known.scan.threePhotos(known.renderer, truth);
  // The side photo from a camera that sees everything warmer: red up 15%, blue down 15%.
  const cv::Vec3f cast(1.15f, 1.0f, 0.85f);
  views[1].rgb.forEach<cv::Vec3b>([&](cv::Vec3b& p, const int*) {
    for (int c = 0; c < 3; ++c) p[c] = cv::saturate_cast<std::uint8_t>(p[c] * cast[c]);
  });
  std::vector<ViewSamples> samples;
  for (const TextureView& view : views) samples.push_back(sampleView(model(), map, view));
  const FusedTexture unbalanced = fuseViews(map, samples);
  // The gains come from samples of which the side view's are, two texels in five, the dark of
  // something else (a fit a few pixels off samples the shorts for skin): the cast must still be
  // found, where a median of the ratios would be pulled down.
  std::vector<ViewSamples> misregistered;
  for (const ViewSamples& v : samples) misregistered.push_back({v.colour.clone(), v.weight.clone()});
  {
    cv::Mat& colour = misregistered[1].colour;
    cv::RNG rng(7);
    for (int y = 0; y < colour.rows; ++y)
      for (int x = 0; x < colour.cols; ++x)
        if (rng.uniform(0.0, 1.0) < 0.4) colour.at<cv::Vec3f>(y, x) = cv::Vec3f(rng.uniform(20.f, 60.f), rng.uniform(20.f, 60.f), rng.uniform(20.f, 60.f));
  }
  const std::vector<cv::Vec3f> gains = balanceViewColours(misregistered);
  ASSERT_EQ(gains.size(), 3u);
  EXPECT_EQ(balanceViewColours(samples).size(), 3u);  // the clean samples balanced, for the texture below
  const FusedTexture balanced = fuseViews(map, samples);
  cv::Mat truthRgb;
  cv::cvtColor(truth, truthRgb, cv::COLOR_RGBA2RGB);
  std::printf("gains: front %.3f %.3f %.3f, side %.3f %.3f %.3f, back %.3f %.3f %.3f; PSNR %.2f dB unbalanced, %.2f balanced\n",
              gains[0][0], gains[0][1], gains[0][2], gains[1][0], gains[1][1], gains[1][2], gains[2][0], gains[2][1], gains[2][2],
              psnrOnSeen(unbalanced, truthRgb), psnrOnSeen(balanced, truthRgb));
  for (int c = 0; c < 3; ++c) {
    // The side view's cast is undone relative to the others, and the two true cameras agree.
    EXPECT_NEAR(gains[1][c] / gains[0][c], 1.0f / cast[c], 0.02f) << "channel " << c;
    EXPECT_NEAR(gains[2][c] / gains[0][c], 1.0f, 0.02f) << "channel " << c;
    // The gains' geometric mean is 1: the texture takes no camera's colour in particular.
    EXPECT_NEAR(std::log(gains[0][c]) + std::log(gains[1][c]) + std::log(gains[2][c]), 0.0f, 1e-3f);
  }
  // With the cast taken out, the side's texels agree with the others' (the whole texture is then
  // off by the cast's cube root, which stays well under the seam it removes).
  EXPECT_GT(psnrOnSeen(balanced, truthRgb), psnrOnSeen(unbalanced, truthRgb) + 0.5);
  // Views that share no texel say nothing of each other: the gains stay 1.
  std::vector<ViewSamples> apart = {samples[0], samples[2]};
  apart[0].weight.setTo(0, apart[1].weight > 0);
  for (const cv::Vec3f& g : balanceViewColours(apart))
    for (int c = 0; c < 3; ++c) EXPECT_FLOAT_EQ(g[c], 1.0f);
}

// Mean absolute difference (levels) between two RGB(A) pictures over the pixels the body covers
// wholly in `rendered` (RGBA), and where `only` (CV_8U) is set when it is given.
double bodyDifference(const cv::Mat& rendered, const cv::Mat& expectedRgb, const cv::Mat& only = {}) {
  double sum = 0;
  int n = 0;
  for (int y = 0; y < rendered.rows; ++y)
    for (int x = 0; x < rendered.cols; ++x) {
      const cv::Vec4b r = rendered.at<cv::Vec4b>(y, x);
      if (r[3] < 255 || (!only.empty() && !only.at<std::uint8_t>(y, x))) continue;
      const cv::Vec3b e = expectedRgb.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) sum += std::abs(r[c] - e[c]);
      n += 3;
    }
  return n ? sum / n : 1e9;
}

// Per channel, the mean over the pixels the body covers wholly.
cv::Vec3d bodyMean(const cv::Mat& rendered) {
  cv::Vec3d sum(0, 0, 0);
  int n = 0;
  for (int y = 0; y < rendered.rows; ++y)
    for (int x = 0; x < rendered.cols; ++x) {
      const cv::Vec4b r = rendered.at<cv::Vec4b>(y, x);
      if (r[3] < 255) continue;
      for (int c = 0; c < 3; ++c) sum[c] += r[c];
      ++n;
    }
  return n ? sum / n : sum;
}

TEST(UvTexture, EachDirectionIsDrawnFromTheViewsThatSawItFromThere) {
  NEED_MODEL();
  KnownTextureScan known;
  MeshRenderer& renderer = known.renderer;
  const ScanPose& scan = known.scan;
  std::vector<TextureView> photos = scan.threePhotos(renderer, known.truth);
  // What a view sees that the others do not, as the light on skin and cloth changes with the
  // direction: here each photo has its own tint (front red, side green, back blue). No colour
  // balance, so that the tints stay in the samples.
  const cv::Vec3f tints[3] = {{1.0f, 0.8f, 0.8f}, {0.8f, 1.0f, 0.8f}, {0.8f, 0.8f, 1.0f}};
  std::vector<ViewSamples> samples;
  for (int i = 0; i < 3; ++i) {
    photos[i].rgb.forEach<cv::Vec3b>([&](cv::Vec3b& p, const int*) {
      for (int c = 0; c < 3; ++c) p[c] = cv::saturate_cast<std::uint8_t>(p[c] * tints[i][c]);
    });
    samples.push_back(sampleView(model(), known.map, photos[i]));
  }
  const FusedTexture fused = fuseViews(known.map, samples, buildMirrorTexels(model(), known.map));
  std::vector<AppearanceView> views;
  for (int i = 0; i < 3; ++i) {
    AppearanceView v;
    v.rgba = viewAppearance(samples[i], fused.atlas);
    v.pose = scan.pose;
    v.translation = scan.translation;
    v.camera = photos[i].camera;
    views.push_back(v);
  }
  cv::Mat fusedRgba;
  cv::cvtColor(fused.atlas, fusedRgba, cv::COLOR_RGB2RGBA);
  renderer.setAtlas(fusedRgba);

  // From each photo's own camera, the views give back that photo; the fused texture, one colour
  // for all directions, cannot.
  std::vector<cv::Mat> sheet;
  double plainErrors[3] = {};
  for (int i = 0; i < 3; ++i) {
    renderer.setAppearanceViews({});
    const cv::Mat plain = renderer.render(scan.pose, scan.translation, photos[i].camera, RenderSettings{});
    renderer.setAppearanceViews(views);
    const cv::Mat dependent = renderer.render(scan.pose, scan.translation, photos[i].camera, RenderSettings{});
    ASSERT_EQ(renderer.lastBlendedViews().size(), 3u);
    EXPECT_EQ(renderer.lastBlendedViews()[0], i) << "the nearest view first";
    // Where the fused texture has another view's colour (the skin two views saw): more than 8
    // levels off this photo.
    cv::Mat plainRgb, off;
    cv::cvtColor(plain, plainRgb, cv::COLOR_RGBA2RGB);
    cv::absdiff(plainRgb, photos[i].rgb, off);
    cv::transform(off, off, cv::Matx13f(1 / 3.f, 1 / 3.f, 1 / 3.f));
    const cv::Mat disputed = off > 8;
    const double plainError = bodyDifference(plain, photos[i].rgb), dependentError = bodyDifference(dependent, photos[i].rgb);
    plainErrors[i] = plainError;
    cv::Mat whole;
    cv::extractChannel(plain, whole, 3);
    whole = whole == 255;
    const double plainDisputed = bodyDifference(plain, photos[i].rgb, disputed);
    const double dependentDisputed = bodyDifference(dependent, photos[i].rgb, disputed);
    std::printf("view %d from its own camera, levels off its photo: fused texture %.1f (%.1f on the %.0f%% of the body where "
                "it has another view's colour), views %.1f (%.1f there)\n", i, plainError, plainDisputed,
                100.0 * cv::countNonZero(disputed & whole) / std::max(1, cv::countNonZero(whole)),
                dependentError, dependentDisputed);
    // (What stays off is where this view's samples were kept out: by the outline, where one part
    // passes in front of another.)
    EXPECT_LT(dependentError, 0.7 * plainError);
    EXPECT_LT(dependentDisputed, 0.65 * plainDisputed);
    for (const cv::Mat& m : {plain, dependent}) {
      cv::Mat bgr;
      cv::cvtColor(m, bgr, cv::COLOR_RGBA2BGR);
      sheet.push_back(bgr);
    }
  }
  // The body turned a quarter to its left, seen from its new front: the front photo's red, as
  // the direction is the body's own, not the world's.
  ScanPose turned = scan;
  turned.pose[0] = Eigen::Vector3d(0, M_PI / 2, 0);
  const PosedSkeleton posed = forwardKinematics(model(), renderer.restJoints(), turned.pose, turned.translation);
  turned.skinned = skin(model(), renderer.shapedVertices(), renderer.restJoints(), posed, turned.pose);
  const Camera front = cameraFramingBody(720, 960, turned.skinned, Eigen::Vector3d(1, 0, 0), 40.0, 15.0);
  const cv::Mat turnedFront = renderer.render(turned.pose, turned.translation, front, RenderSettings{});
  EXPECT_EQ(renderer.lastBlendedViews().front(), 0);
  const cv::Vec3d mean = bodyMean(turnedFront);
  std::printf("the body turned, from its front: mean RGB %.1f %.1f %.1f\n", mean[0], mean[1], mean[2]);
  EXPECT_GT(mean[0], 1.12 * mean[1]);
  EXPECT_GT(mean[0], 1.12 * mean[2]);
  // Between the front and the side, the two blend without a jump: turning the camera by a degree
  // changes the picture by little anywhere on the way.
  double largestStep = 0;
  cv::Mat previous;
  for (int degrees = 0; degrees <= 90; degrees += 3) {
    const double a = degrees * M_PI / 180;
    const Camera c = cameraFramingBody(360, 480, scan.skinned, Eigen::Vector3d(std::sin(a), 0, std::cos(a)), 40.0, 15.0);
    const cv::Mat m = renderer.render(scan.pose, scan.translation, c, RenderSettings{});
    const cv::Vec3d now = bodyMean(m);
    if (!previous.empty()) {
      const cv::Vec3d before = bodyMean(previous);
      largestStep = std::max({largestStep, std::abs(now[0] - before[0]), std::abs(now[1] - before[1])});
    }
    previous = m;
  }
  std::printf("front to side in steps of 3 degrees: the body's mean colour moves %.1f levels at most\n", largestStep);
  EXPECT_LT(largestStep, 4.0);
  cv::Mat row, bgr;
  cv::hconcat(sheet, row);
  cv::imwrite("test-output/appearance_fused_views.png", row);
  cv::cvtColor(turnedFront, bgr, cv::COLOR_RGBA2BGR);
  cv::imwrite("test-output/appearance_turned_front.png", bgr);
  // Each number of views blended is its own shader program: every slot must count. The front
  // view and copies of it with red and blue swapped, all seen from the front camera, weigh alike;
  // so with n views the picture's red less blue is (1 - 2 (n - 1) / n) of the front view's alone.
  AppearanceView swapped = views[0];
  swapped.rgba = cv::Mat();  // not the front view's pixels, swapped in place
  cv::cvtColor(views[0].rgba, swapped.rgba, cv::COLOR_RGBA2BGRA);
  double redOverBlue[4] = {};
  for (int n = 1; n <= 3; ++n) {
    std::vector<AppearanceView> some(n, swapped);
    some[0] = views[0];
    renderer.setAppearanceViews(some);
    const cv::Vec3d mean = bodyMean(renderer.render(scan.pose, scan.translation, photos[0].camera, RenderSettings{}));
    ASSERT_EQ(renderer.lastBlendedViews().size(), static_cast<size_t>(n));
    redOverBlue[n] = mean[0] - mean[2];
    std::printf("the front view and %d swapped cop%s: red less blue %.1f (expected %.1f)\n", n - 1, n == 2 ? "y" : "ies",
                redOverBlue[n], redOverBlue[1] * (1.0 - 2.0 * (n - 1) / n));
  }
  ASSERT_GT(std::abs(redOverBlue[1]), 10.0);
  for (int n = 2; n <= 3; ++n)
    EXPECT_NEAR(redOverBlue[n], redOverBlue[1] * (1.0 - 2.0 * (n - 1) / n), 0.15 * std::abs(redOverBlue[1])) << n << " views";
  // A view of another size than the first is refused.
  std::vector<AppearanceView> odd = views;
  odd[1].rgba = cv::Mat(16, 16, CV_8UC4, cv::Scalar::all(0));
  EXPECT_THROW(renderer.setAppearanceViews(odd), RenderError);
}

TEST(UvTexture, APersonTurningOnceIsSeenAllRoundAndEightKeyframesSeeAsMuch) {
  NEED_MODEL();
  const int atlasSize = 256;
  auto context = createGlContext(GlBackend::Auto);
  MeshRenderer renderer(*context, model(), model().defaultShape());
  const cv::Mat truth = knownAtlas(atlasSize);
  renderer.setAtlas(truth);
  // Arms a little out and legs a little apart, as people stand to turn for a scan; a camera a
  // little above chest height, as a phone is held. A frame every 10 degrees of the turn.
  BodyPose pose = restPose();
  pose[1] = Eigen::Vector3d(0, 0, 0.15);
  pose[2] = Eigen::Vector3d(0, 0, -0.15);
  pose[16] = Eigen::Vector3d(0, 0, 0.5);
  pose[17] = Eigen::Vector3d(0, 0, -0.5);
  const Eigen::Vector3d translation(0, 0.95, 0);
  const PosedSkeleton posed = forwardKinematics(model(), renderer.restJoints(), pose, translation);
  const Vertices skinned = skin(model(), renderer.shapedVertices(), renderer.restJoints(), posed, pose);
  const UvTexelMap map = buildUvTexelMap(model(), atlasSize);
  std::vector<ViewSamples> samples;
  KeyframeSelector keyframes(8);
  std::system("mkdir -p test-output");
  std::vector<int> slotFrame(8, -1);
  for (int frame = 0; frame < 36; ++frame) {
    const double yaw = frame * 10.0;
    const Eigen::Vector3d facing(std::sin(yaw * M_PI / 180), 0, std::cos(yaw * M_PI / 180));
    const TextureView view = renderedView(renderer, pose, translation, skinned, cameraFramingBody(480, 640, skinned, facing, 40.0, 20.0));
    samples.push_back(sampleView(model(), map, view));
    if (frame % 9 == 0) {
      cv::Mat bgr;
      cv::cvtColor(view.rgb, bgr, cv::COLOR_RGB2BGR);
      cv::imwrite("test-output/turn_" + std::to_string(frame) + ".png", bgr);
    }
    ViewDescriptor d;
    d.yawDegrees = yaw > 180 ? yaw - 360 : yaw;
    d.limbDegrees = {17, 17, 5, 5};
    const int slot = keyframes.offer(d);
    if (slot >= 0) slotFrame[slot] = frame;
  }
  const std::vector<int> mirror = buildMirrorTexels(model(), map);
  const FusedTexture all = fuseViews(map, samples, mirror);
  std::vector<ViewSamples> chosen;
  for (int f : slotFrame) chosen.push_back(samples[f]);
  const FusedTexture eight = fuseViews(map, chosen, mirror);
  std::printf("a turn: keyframes at frames");
  for (int f : slotFrame) std::printf(" %d", f);
  std::printf("\n");
  std::printf("a turn: skin area seen %.3f from 36 frames, %.3f from 8 keyframes (%.3f with the mirrored fill); texels %.3f\n",
              all.areaCoverage, eight.areaCoverage, eight.mirroredAreaCoverage, eight.coverage);
  printUnknownByPart(map, all.seen);
  // 92% of the skin's area: what no camera at chest height sees of a standing person is left, the
  // soles (2.5% of the area), inside the mouth and under the chin (1.6%), the palms and the inner
  // arms (3%); AT_DEBUG_TEXTURE=1 prints it by part. Eight keyframes see nearly all the turn does.
  EXPECT_GE(all.areaCoverage, 0.92);
  EXPECT_GE(eight.areaCoverage, all.areaCoverage - 0.02);
  // And what they saw is right.
  cv::Mat truthRgb;
  cv::cvtColor(truth, truthRgb, cv::COLOR_RGBA2RGB);
  const double psnr = psnrOnSeen(eight, truthRgb);
  std::printf("a turn: PSNR on the seen texels %.2f dB\n", psnr);
  EXPECT_GE(psnr, 25.0);
  // The same turn filmed a second time with the phone held low (at knee height, looking up 5
  // degrees; `target chest.mp4 low.mp4`, eight keyframes from each video): the second height sees
  // under the chin, the palms and the inner arms, which no number of frames from one height does
  // (the 36 above: 92%); what is left is the soles and inside the mouth.
  std::vector<ViewSamples> twice = chosen;
  KeyframeSelector lowKeyframes(8);
  std::vector<ViewSamples> low;
  std::vector<int> lowSlot(8, -1);
  double lowest = 1e9;
  for (int frame = 0; frame < 36; ++frame) {
    const double yaw = frame * 10.0 + 5;
    const Eigen::Vector3d facing(std::sin(yaw * M_PI / 180), 0, std::cos(yaw * M_PI / 180));
    const Camera camera = cameraFramingBody(480, 640, skinned, facing, 40.0, -5.0);
    lowest = std::min(lowest, camera.centre().y() - skinned.col(1).minCoeff());
    low.push_back(sampleView(model(), map, renderedView(renderer, pose, translation, skinned, camera)));
    ViewDescriptor d;
    d.yawDegrees = yaw > 180 ? yaw - 360 : yaw;
    d.limbDegrees = {17, 17, 5, 5};
    const int slot = lowKeyframes.offer(d);
    if (slot >= 0) lowSlot[slot] = frame;
  }
  for (int f : lowSlot) twice.push_back(low[f]);
  const FusedTexture both = fuseViews(map, twice, mirror);
  const double bothPsnr = psnrOnSeen(both, truthRgb);
  std::printf("a turn filmed at two heights (the low camera %.2f m above the soles): skin area seen %.3f from 16 keyframes, "
              "PSNR on the seen texels %.2f dB\n", lowest, both.areaCoverage, bothPsnr);
  printUnknownByPart(map, both.seen);
  EXPECT_GT(lowest, 0.4) << "a phone at knee height";
  EXPECT_GE(both.areaCoverage, 0.95);
  EXPECT_GE(bothPsnr, 25.0);
  // A view whose colours are all wrong (a fit off by far, a flash) among views that agree is
  // outvoted, not averaged in: the frame 10 degrees either side see the same skin.
  std::vector<ViewSamples> withWrong = samples;
  ViewSamples wrong{samples[0].colour.clone(), samples[0].weight.clone()};
  wrong.colour.setTo(cv::Scalar(255, 0, 255));
  withWrong.push_back(wrong);
  const double clean = psnrOnSeen(all, truthRgb), spoiled = psnrOnSeen(fuseViews(map, withWrong, mirror), truthRgb);
  std::printf("a turn: PSNR on the seen texels with all 36 frames %.2f dB, with a wrong view added %.2f dB\n", clean, spoiled);
  EXPECT_GT(spoiled, clean - 1.0);
}

// What nobody saw is filled from the same part of the body: a hand no view saw takes the colour of
// the forearm it hangs from, not that of the legs and feet which lie next to it in the atlas; an
// unseen island of a part (the hand's back) takes its own part's seen colour.
TEST(UvTexture, WhatNobodySawTakesTheColourOfItsOwnPartOfTheBody) {
  NEED_MODEL();
  const UvTexelMap map = buildUvTexelMap(model(), 256);
  const int n = map.size;
  const cv::Vec3f red(200, 30, 30), green(30, 200, 30), blue(30, 30, 200);
  ViewSamples view{cv::Mat(n, n, CV_32FC3, cv::Scalar(0, 0, 0)), cv::Mat(n, n, CV_32F, cv::Scalar(0)),
                   cv::Mat(n, n, CV_32F, cv::Scalar(0))};
  // Everything seen red but the left arm: its forearm seen green, its hand not at all; the right
  // hand's palm-side island seen blue in one texel row of three.
  for (int i = 0; i < n * n; ++i) {
    const int part = map.part[i];
    if (part == 255) continue;
    const auto p = static_cast<BodyPart>(part);
    cv::Vec3f c = red;
    if (p == BodyPart::LHand || (p == BodyPart::RHand && (i / n) % 3)) continue;
    if (p == BodyPart::LLowerArm) c = green;
    if (p == BodyPart::RHand) c = blue;
    view.colour.at<cv::Vec3f>(i / n, i % n) = c;
    view.weight.at<float>(i / n, i % n) = 1;
    view.facing.at<float>(i / n, i % n) = 1;
  }
  const FusedTexture f = fuseViews(map, {view});
  cv::Vec3d leftHand(0, 0, 0), rightHand(0, 0, 0);
  int left = 0, right = 0;
  for (int i = 0; i < n * n; ++i) {
    if (f.seen.data[i]) continue;
    const cv::Vec3b c = f.atlas.at<cv::Vec3b>(i / n, i % n);
    if (map.part[i] == static_cast<int>(BodyPart::LHand)) leftHand += cv::Vec3d(c[0], c[1], c[2]), ++left;
    if (map.part[i] == static_cast<int>(BodyPart::RHand)) rightHand += cv::Vec3d(c[0], c[1], c[2]), ++right;
  }
  ASSERT_GT(left, 100);
  ASSERT_GT(right, 100);
  leftHand /= left, rightHand /= right;
  std::printf("unseen left hand: mean RGB %.0f %.0f %.0f (forearm green); unseen right hand texels: %.0f %.0f %.0f (its seen blue)\n",
              leftHand[0], leftHand[1], leftHand[2], rightHand[0], rightHand[1], rightHand[2]);
  EXPECT_GT(leftHand[1], 170);
  EXPECT_LT(leftHand[0], 60);
  EXPECT_GT(rightHand[2], 170);
  EXPECT_LT(rightHand[0], 60);
}
