// Renders the posed body model offscreen with OpenGL 3.3 core (DESIGN.md "Rendering"): the rest
// mesh is uploaded once, each frame only the 24 skinning matrices change and the vertex shader
// skins (eq. 2). Colour comes from a UV atlas (unlit: the texture carries the photo's shading),
// part colours, IUV, camera-space normals, depth or a mask. Draws into a 4x MSAA framebuffer
// object, resolves, reads the pixels back top row first.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <tuple>
#include <vector>

#include <opencv2/core.hpp>

#include "body/body_model.h"
#include "common/camera.h"
#include "render/gl_context.h"
#include "render/yuv420.h"

namespace at {

enum class RenderMode {
  Texture,  // the atlas through the UVs
  Parts,    // part colours (atlas.h)
  Iuv,      // R = part index + 1 (0: background), G = U, B = V, each 0..255 (DensePose's IUV)
  Normals,  // camera-space normal, (n + 1) / 2 per channel
  Depth,    // grey: 255 at depthNear, 1 at depthFar (camera z, metres), 0 background
  Mask,     // white body, alpha its coverage
};
const char* renderModeName(RenderMode m);

struct Background {
  enum class Kind { Transparent, Colour, Image } kind = Kind::Transparent;
  std::array<std::uint8_t, 4> colour{0, 0, 0, 255};  // RGBA, for Colour
  cv::Mat image;                                     // RGBA (CV_8UC4), scaled to the frame, for Image
};

enum class PixelOrder { RGBA, BGRA };

// One photo's view of the body for view-dependent appearance (image-based rendering): its
// colour per texel of the atlas and how well it saw each (the target step's samples), and the
// pose and camera it saw the body with. A frame takes each texel from the views that saw it from
// nearly the direction the frame's camera sees it from (both in the body's own frame), over the
// fused atlas, which stays wherever no such view saw the texel.
struct AppearanceView {
  cv::Mat rgba;  // CV_8UC4, row 0 at v = 1: RGB the view's colour, A its weight (0: not seen)
  BodyPose pose = restPose();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Camera camera;
};
// Of the views, a frame blends the kBlendedViews whose direction (seen from the pelvis) is
// nearest its own; each texel then weighs them by how near their direction at that point of the
// skin is, exp((cos(angle) - 1) / kViewSpread): 0.37 at 20 degrees, 0.02 at 40. The fused atlas
// weighs kFusedWeight, as a view would at about 35 degrees. A view's weight less kViewFloor
// (one twentieth of the fused atlas's, about 53 degrees) is what it blends with: farther, it
// weighs 0, and it enters the blend from 0 as the direction nears.
constexpr int kBlendedViews = 3;
constexpr float kViewSpread = 0.06f;
constexpr float kFusedWeight = 0.05f;
constexpr float kViewFloor = 0.0025f;

// How the body's edge blends into what lies behind it (IUV and depth modes: never).
enum class Antialias {
  None,         // each pixel the body's or not
  Edge,         // the silhouette's pixels covered as far as a smoothed outline reaches into them:
                // on a CPU rasteriser a few percent of a frame's cost, where 4x multisampling is a
                // third (the picture modes; a mask multisamples)
  Multisample,  // MSAA with `samples`: also the edges where the body passes in front of itself
};

struct RenderSettings {
  RenderMode mode = RenderMode::Texture;
  Antialias antialias = Antialias::Edge;
  int samples = 4;                     // with Antialias::Multisample; IUV and depth never blend samples
  double depthNear = 1.0, depthFar = 6.0;
  double clipNear = 0.05, clipFar = 100.0;
};

class MeshRenderer {
 public:
  // Uploads the model's rest data (with the given shape) and the default atlas. The context must
  // outlive the renderer; it is made current here and in every call, and released afterwards.
  MeshRenderer(GlContext& context, const BodyModel& model, const std::vector<double>& shape);
  ~MeshRenderer();
  MeshRenderer(const MeshRenderer&) = delete;
  MeshRenderer& operator=(const MeshRenderer&) = delete;

  void setShape(const std::vector<double>& shape);
  // Clothing and hair over the shaped body (a target profile's surface offsets; empty: none).
  // Throws std::invalid_argument when they do not fit the model (one per skin vertex).
  void setSurfaceOffsets(const std::vector<float>& offsets);
  const std::vector<double>& shape() const { return shape_; }
  const Vertices& shapedVertices() const { return shaped_; }
  const JointPositions& restJoints() const { return restJoints_; }
  void setAtlas(const cv::Mat& rgba);  // CV_8UC4, row 0 at v = 1
  // The views the texture mode blends over the atlas (all of the atlas's size; empty: the atlas
  // alone). Throws RenderError for an image that is not CV_8UC4 or not of the first one's size.
  void setAppearanceViews(const std::vector<AppearanceView>& views);
  // The views the last texture frame blended, nearest first (empty without views).
  const std::vector<int>& lastBlendedViews() const { return lastBlended_; }
  void setBackground(const Background& b);

  // One frame into `pixels` (camera.height rows of `stride` bytes, top row first).
  void render(const BodyPose& pose, const Eigen::Vector3d& translation, const Camera& camera,
              const RenderSettings& settings, PixelOrder order, std::uint8_t* pixels, std::size_t stride);
  cv::Mat render(const BodyPose& pose, const Eigen::Vector3d& translation, const Camera& camera,
                 const RenderSettings& settings);  // RGBA
  // One frame as I420 (what the encoders take), alpha dropped: a transparent background is
  // black. Only the body's box is converted; the background's planes are converted once and
  // copied. Throws RenderError for the modes that give values (iuv, depth).
  void renderI420(const BodyPose& pose, const Eigen::Vector3d& translation, const Camera& camera,
                  const RenderSettings& settings, const YuvMatrix& matrix, const I420Planes& planes);

  // GL objects this renderer holds (constant from frame to frame; 0 after destruction).
  int liveObjects() const;

 private:
  // render()'s work: the region whose pixels may differ from the background (the body's box, or
  // the whole frame where it is drawn whole). With `forI420` the box is on even pixels, the
  // background is put into `pixels` only inside it (the caller has the rest), and over a
  // transparent background the colour stays premultiplied (over black).
  cv::Rect draw(const BodyPose& pose, const Eigen::Vector3d& translation, const Camera& camera, const RenderSettings& settings,
                PixelOrder order, std::uint8_t* pixels, std::size_t stride, bool forI420);
  void uploadVertices(const Vertices& shaped);
  // The frame's pixels the posed body can cover: the bone boxes (boneBoxes_) moved by their
  // skinning transforms and projected; empty when none is in view, the whole frame when one
  // reaches behind the camera.
  cv::Rect coverage(const SkinningTransforms& bones, const Camera& camera, double clipNear) const;
  void ensureTargets(int width, int height, int samples);
  // Per appearance view, per render vertex, the direction it saw the vertex from in the rest
  // pose's frame (unit), and the direction it saw the pelvis from in the pelvis's frame.
  void computeViewDirections();
  struct ViewChoice {
    int count = 0;
    std::array<float, kBlendedViews> layer{}, weight{};  // the shader's vec3s
  };
  ViewChoice chooseViews(const SkinningTransforms& bones, const PosedSkeleton& posed, const Camera& camera);
  void releaseTargets();

  GlContext& context_;
  const GlFunctions& gl_;
  const BodyModel& model_;
  std::vector<double> shape_;
  std::vector<float> offsets_;
  Vertices shaped_;
  JointPositions restJoints_{};
  // Per bone, the box (in the rest pose's axes) of every shaped vertex it moves. A skinned vertex
  // is a weighted mean of its bones' rigid moves, so it lies in the hull of their moved boxes.
  std::array<Eigen::AlignedBox3f, kBodyJoints> boneBoxes_{};
  // The mesh's programs: one per RenderMode, then the texture blending 1 to kBlendedViews views.
  static constexpr int kRenderModes = static_cast<int>(RenderMode::Mask) + 1;
  static constexpr int kMeshPrograms = kRenderModes + kBlendedViews;
  struct MeshProgram {
    GLuint id = 0;
    GLint bones = -1, worldToCamera = -1, projection = -1, depthRange = -1;
    GLint cameraCentre = -1, viewLayer = -1, viewGlobal = -1;
  };
  std::array<MeshProgram, kMeshPrograms> programs_{};
  GLuint backgroundProgram_ = 0;
  GLuint vao_ = 0, emptyVao_ = 0, positionBuffer_ = 0, staticBuffer_ = 0, indexBuffer_ = 0;
  GLuint atlas_ = 0, backgroundTexture_ = 0;
  std::vector<AppearanceView> views_;              // their images dropped once uploaded
  std::vector<Eigen::Vector3f> viewRootDirections_;  // per view
  std::vector<int> lastBlended_;
  GLuint viewAtlases_ = 0, viewDirectionBuffer_ = 0;
  GLuint msaaFbo_ = 0, msaaColour_ = 0, msaaDepth_ = 0, fbo_ = 0, colour_ = 0, depth_ = 0;
  int targetWidth_ = 0, targetHeight_ = 0, targetSamples_ = -1;
  Background background_;
  // The background image at the frame's size (scaled once per size: the texture then holds one
  // texel a pixel, and the frame outside the body is a copy of it), in the order last asked for.
  cv::Mat backgroundFrame_;
  cv::Mat bodyPixels_;  // the body's box as read back, before it goes over the background
  cv::Mat edgeDrawn_, edgeAlpha_, edgeLevel_;  // the edge anti-aliasing's scratch (Antialias::Edge)
  PixelOrder backgroundOrder_ = PixelOrder::RGBA;
  unsigned backgroundSerial_ = 0;  // one more at each setBackground
  cv::Mat rgbaScratch_;            // renderI420's frame before the conversion
  struct YuvBackground {  // the background's planes (renderI420)
    std::tuple<int, int, double, double, bool, unsigned> key{};  // size, matrix, backgroundSerial_
    cv::Mat y, u, v;
  } yuvBackground_;
  void fitBackgroundToFrame(int width, int height, PixelOrder order);
  GLint backgroundSampler_ = -1;
};

}  // namespace at

namespace at {

// A background from its text: "transparent", "#RRGGBB", "#RRGGBBAA", or an image file (any format
// OpenCV reads). Throws std::invalid_argument for a malformed colour, InputError naming the file
// for an image that does not load.
Background parseBackground(const std::string& text);
// An image file as RGBA (CV_8UC4); throws InputError naming the file.
cv::Mat loadRgbaImage(const std::string& path);

}  // namespace at
