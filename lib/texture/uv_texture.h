// The paper's UV-space texture step (DESIGN.md "Texture"): for each photo, the fitted mesh tells
// every texel of the atlas which 3D point it is, whether the camera sees it (depth test), and how
// squarely it faces the camera; the photo is sampled there where the person mask agrees. Views
// are fused by those weights (the best-facing views of each texel, averaged), and what no view
// saw is filled in UV space. Atlas convention as everywhere: row 0 at v = 1.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "body/body_model.h"
#include "common/camera.h"

namespace at {

// Which render triangle, and where in it, each texel of a size x size atlas lies (-1: none).
struct UvTexelMap {
  int size = 0;
  std::vector<int> triangle;              // per texel, row-major
  std::vector<Eigen::Vector3f> weights;   // barycentric weights of the triangle's corners
  std::vector<float> area;                // per texel, the rest-pose skin area it covers (m^2)
  std::vector<std::uint8_t> part;         // per texel, its BodyPart (255: none)
  std::vector<Eigen::Vector3f> point;     // per texel, where it lies on the template body (rest pose)
  int texels() const;                     // texels on the body
  cv::Mat bodyMask() const;               // CV_8U, 255 on the body's texels
};
UvTexelMap buildUvTexelMap(const BodyModel& m, int size);

// For each texel, the texel at the mirror image of its surface point (left <-> right, x -> -x in
// the rest pose), or -1; MakeHuman's mesh is symmetric, so every body texel has one.
std::vector<int> buildMirrorTexels(const BodyModel& m, const UvTexelMap& map);

struct TextureView {
  cv::Mat rgb;          // the photo, CV_8UC3 RGB
  Camera camera;        // of the photo
  Vertices skin;        // the fitted, posed skin vertices (world)
  cv::Mat personMask;   // CV_8U, non-zero on the person; empty: every pixel may be used
};

struct ViewSamples {
  cv::Mat colour;  // CV_32FC3, RGB 0..255
  cv::Mat weight;  // CV_32F, 0 where the view does not see the texel
  cv::Mat facing;  // CV_32F, the cosine between the skin's normal and the way to the camera (0: unseen)
};

// Camera-space depth of the nearest skin surface per photo pixel (+inf where there is none);
// `parts`, when given, gets that surface's BodyPart per pixel (CV_8U, 255 where there is none).
cv::Mat depthBuffer(const BodyModel& m, const Vertices& skin, const Camera& camera, cv::Mat* parts = nullptr);

// Per pixel, the distance in pixels to the body's outline or to a step of more than 4 cm between
// two parts (one in front of the other) in a depth buffer and its part map: the semantic rule
// keeps samples a margin away from those edges.
struct DepthEdges {
  cv::Mat outline, partStep;  // CV_32F distances, pixels
};
DepthEdges depthEdgeDistance(const cv::Mat& depth, const cv::Mat& parts);

ViewSamples sampleView(const BodyModel& m, const UvTexelMap& map, const TextureView& view);

struct FusedTexture {
  cv::Mat atlas;      // CV_8UC3 RGB
  cv::Mat seen;       // CV_8U, 255 where a view saw the texel
  cv::Mat mirrored;   // CV_8U, 255 where the texel took its mirror texel's colour
  double coverage = 0;          // seen texels / body texels
  double mirroredCoverage = 0;  // (seen + mirrored) / body texels
  // The same as fractions of the skin's area (texels weighed by the surface they cover: the
  // UV layout gives the face, mouth and ears far more texels per square metre than the body).
  double areaCoverage = 0, mirroredAreaCoverage = 0;
};
// Every texel not `known` (CV_8U) gets a smooth fill from the known ones only: a weighted pyramid
// averaged down and filled back up (pull-push). Known texels keep their colour.
cv::Mat pullPushFill(const cv::Mat& rgb, const cv::Mat& known);
// pullPushFill within each body part's islands of the atlas: the texels of an island nobody saw
// (and the margin around it) are filled from that island's known texels only, so an unseen hand
// takes the hand's skin and not the mean of the shorts, the hair and the feet that lie near it in
// the atlas. An island known in under kPartFillKnown of its texels (an ear, the inside of the
// mouth) takes one colour: the mean of the known texels of its part nearest to it on the body.
// A part known in under kPartFillKnown of its texels takes them from the part it hangs from (hand
// from forearm, forearm from upper arm, ..., to the torso), and with none of those, from everything
// known. `fill`: the texels to fill (CV_8U); the rest keep their colour.
constexpr double kPartFillKnown = 0.05;
cv::Mat fillByPart(const cv::Mat& rgb, const cv::Mat& known, const cv::Mat& fill, const UvTexelMap& map);

// Cameras differ in exposure and white balance (and a phone's exposure drifts over a video), so
// the same skin has another colour in each view, and where fusion passes from one view to the
// next that shows as a seam. Per view one gain per channel is found from the texels two views
// both see well: per pair, the log ratio of their colours that most of those texels share (the
// peak of its histogram; misregistered texels, skin against shorts, spread out and do not move
// it), then the gains that best agree with all pairs, their geometric mean kept at 1. They are
// applied to the views' samples. A view that shares too few texels with the others keeps gain 1;
// gains are bounded to [1/kMaxViewGain, kMaxViewGain]. Returns the gains, per view, RGB.
constexpr float kMaxViewGain = 1.5f;
std::vector<cv::Vec3f> balanceViewColours(std::vector<ViewSamples>& views);

// Per texel, the views weighing at least half the best one's; of those the weighted median by
// brightness and the views within kFuseAgreement of it are averaged by weight (of two that
// disagree, the heavier is kept). Unseen texels whose mirror was seen take its colour (`mirror`
// from buildMirrorTexels; empty: no mirror fill); the rest are filled from the known texels
// (pullPushFill), islands grown a few texels for seams.
constexpr float kFuseAgreement = 40.0f;  // levels of 255 per channel: views this close are one colour
FusedTexture fuseViews(const UvTexelMap& map, const std::vector<ViewSamples>& views,
                       const std::vector<int>& mirror = {}, bool inpaint = true);

// A view's samples (from sampleView) as its appearance image for view-dependent rendering
// (AppearanceView): RGB its colour, A its weight without the fusion's preference for skin that
// faces the camera (the render's own direction does that), a grazing view's below 30 degrees
// less. Where it disagrees with the fused atlas (CV_8UC3 RGB) by more than twice kFuseAgreement in
// a channel, something the others did not see was in front of the skin there or the fit was off:
// its weight falls to 0 at three times.
cv::Mat viewAppearance(const ViewSamples& view, const cv::Mat& fusedAtlas);

}  // namespace at
