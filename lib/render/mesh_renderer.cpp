#include "render/mesh_renderer.h"

#include <algorithm>
#include <stdexcept>
#include <cstring>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/error.h"
#include "common/image_file.h"
#include "render/atlas.h"

namespace at {

const char* renderModeName(RenderMode m) {
  switch (m) {
    case RenderMode::Texture: return "texture";
    case RenderMode::Parts: return "parts";
    case RenderMode::Iuv: return "iuv";
    case RenderMode::Normals: return "normals";
    case RenderMode::Depth: return "depth";
    case RenderMode::Mask: return "mask";
  }
  return "?";
}

namespace {

// The mesh's shaders, one program a mode (MODE, RenderMode's value) and, for the texture, one
// per number of views blended (BLEND_VIEWS, 1 to kBlendedViews): llvmpipe runs every branch of a
// shader, taken or not, and interpolates every output, so a shader that chose its mode by a
// uniform cost each pixel all six (a fifth of the renderer's time at 720p), and a view's fetch
// costs its time where its weight is 0 too.
const char* kMeshVertexShader = R"(
layout(location = 0) in vec3 position;   // shaped rest pose
layout(location = 1) in vec3 normal;
layout(location = 2) in vec2 uv;
layout(location = 3) in vec4 weights;
layout(location = 4) in uvec4 joints;
layout(location = 5) in uint part;
#if BLEND_VIEWS > 0
layout(location = 6) in vec3 viewDirection0;  // per blended view, where it saw this point from (rest frame)
#endif
#if BLEND_VIEWS > 1
layout(location = 7) in vec3 viewDirection1;
#endif
#if BLEND_VIEWS > 2
layout(location = 8) in vec3 viewDirection2;
#endif
uniform mat4 bones[24];                  // skinning transforms, eq. 2
uniform mat4 worldToCamera;
uniform mat4 projection;
#if MODE == 0 || MODE == 2
out vec2 vUv;
#endif
#if MODE == 1 || MODE == 2
flat out uint vPart;
#endif
#if MODE == 3
out vec3 vNormal;
#endif
#if MODE == 4
out float vDepth;
#endif
#if BLEND_VIEWS > 0
uniform vec3 cameraCentre;               // world
uniform vec3 viewGlobal;                 // per blended view, its weight from the body's direction (0: none)
uniform float viewSpread;
uniform float viewFloor;
out vec3 vViewWeight;
#endif
void main() {
  mat4 s = weights.x * bones[joints.x] + weights.y * bones[joints.y] + weights.z * bones[joints.z] +
           weights.w * bones[joints.w];
  vec4 world = s * vec4(position, 1.0);
  vec4 camera = worldToCamera * world;
#if MODE == 0 || MODE == 2
  vUv = uv;
#endif
#if MODE == 1 || MODE == 2
  vPart = part;
#endif
#if MODE == 3
  vNormal = mat3(worldToCamera) * (mat3(s) * normal);
#endif
#if MODE == 4
  vDepth = camera.z;
#endif
#if BLEND_VIEWS > 0
  // This camera's direction at the point in the rest pose's frame, as the views' are.
  vec3 d = normalize(inverse(mat3(s)) * (cameraCentre - world.xyz));
  vec3 c = vec3(dot(d, viewDirection0), 0.0, 0.0);
#if BLEND_VIEWS > 1
  c.y = dot(d, viewDirection1);
#endif
#if BLEND_VIEWS > 2
  c.z = dot(d, viewDirection2);
#endif
  // Less a small floor, so that a view too far off to matter weighs 0, and enters the blend
  // from 0 as it nears.
  vViewWeight = max(viewGlobal * exp((c - 1.0) / viewSpread) - viewFloor, 0.0);
#endif
  gl_Position = projection * camera;
}
)";

const char* kMeshFragmentShader = R"(
#if MODE == 0 || MODE == 2
in vec2 vUv;
#endif
#if MODE == 1 || MODE == 2
flat in uint vPart;
#endif
#if MODE == 3
in vec3 vNormal;
#endif
#if MODE == 4
in float vDepth;
uniform vec2 depthRange;
#endif
#if MODE == 0
uniform sampler2D atlas;
#endif
#if MODE == 1
uniform vec3 partColours[15];
#endif
#if BLEND_VIEWS > 0
in vec3 vViewWeight;
uniform sampler2DArray views;            // premultiplied by their weights
uniform vec3 viewLayer;
uniform float fusedWeight;
#endif
out vec4 colour;
void main() {
#if MODE == 0
  vec2 t = vec2(vUv.x, 1.0 - vUv.y);
  vec3 c = texture(atlas, t).rgb;
#if BLEND_VIEWS > 0
  vec3 sum = fusedWeight * c;
  float weight = fusedWeight;
  vec4 v = texture(views, vec3(t, viewLayer.x));
  sum += vViewWeight.x * v.rgb;
  weight += vViewWeight.x * v.a;
#if BLEND_VIEWS > 1
  v = texture(views, vec3(t, viewLayer.y));
  sum += vViewWeight.y * v.rgb;
  weight += vViewWeight.y * v.a;
#endif
#if BLEND_VIEWS > 2
  v = texture(views, vec3(t, viewLayer.z));
  sum += vViewWeight.z * v.rgb;
  weight += vViewWeight.z * v.a;
#endif
  c = sum / weight;
#endif
  colour = vec4(c, 1.0);
#elif MODE == 1
  colour = vec4(partColours[vPart], 1.0);
#elif MODE == 2
  colour = vec4(float(vPart + 1u) / 255.0, vUv, 1.0);
#elif MODE == 3
  vec3 n = normalize(vNormal);
  colour = vec4(vec3(n.x, -n.y, -n.z) * 0.5 + 0.5, 1.0);  // OpenGL view axes: y up, z to the viewer
#elif MODE == 4
  float d = clamp((depthRange.y - vDepth) / (depthRange.y - depthRange.x), 0.0, 1.0);
  colour = vec4(vec3((1.0 + 254.0 * d) / 255.0), 1.0);
#else
  colour = vec4(1.0);
#endif
}
)";

// A triangle covering the frame, texture coordinates (0, 0) at the image's top-left.
const char* kBackgroundVertexShader = R"(#version 330 core
out vec2 vTex;
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  vTex = p;
  gl_Position = vec4(p * 2.0 - 1.0, 1.0, 1.0);
}
)";

const char* kBackgroundFragmentShader = R"(#version 330 core
in vec2 vTex;
uniform sampler2D background;
out vec4 colour;
void main() { colour = texture(background, vTex); }
)";

struct StaticVertex {
  float uv[2];
  float weights[4];
  std::uint8_t joints[4];
  std::uint8_t part;
  std::uint8_t pad[3];
};

// Deletes a shader or program that failed and throws with its info log.
[[noreturn]] void failWithLog(const char* what, GLuint object, PFNGLGETSHADERINFOLOGPROC getLog,
                              PFNGLDELETESHADERPROC destroy) {
  char log[2048] = {0};
  getLog(object, sizeof log, nullptr, log);
  destroy(object);
  throw RenderError(std::string(what) + ": " + log);
}

// `source` after `prefix` (the #version line and the variant's #defines, or nothing).
GLuint compile(const GlFunctions& gl, GLenum type, const char* prefix, const char* source) {
  GLuint s = gl.CreateShader(type);
  const char* parts[] = {prefix, source};
  gl.ShaderSource(s, 2, parts, nullptr);
  gl.CompileShader(s);
  GLint ok = 0;
  gl.GetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) failWithLog("shader compilation failed", s, gl.GetShaderInfoLog, gl.DeleteShader);
  return s;
}

GLuint link(const GlFunctions& gl, const char* vertex, const char* fragment, const char* prefix = "") {
  const GLuint vs = compile(gl, GL_VERTEX_SHADER, prefix, vertex);
  GLuint fs = 0;
  try {
    fs = compile(gl, GL_FRAGMENT_SHADER, prefix, fragment);
  } catch (...) {
    gl.DeleteShader(vs);
    throw;
  }
  const GLuint p = gl.CreateProgram();
  gl.AttachShader(p, vs);
  gl.AttachShader(p, fs);
  gl.LinkProgram(p);
  gl.DeleteShader(vs);  // flagged; freed with the program
  gl.DeleteShader(fs);
  GLint ok = 0;
  gl.GetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) failWithLog("shader link failed", p, gl.GetProgramInfoLog, gl.DeleteProgram);
  return p;
}

// OpenCV intrinsics -> clip space, with the image's top row at window row 0 so that glReadPixels
// hands back rows top first (no flip); pixel centres at integer pixel coordinates.
Eigen::Matrix4f projectionFromIntrinsics(const Camera& c, double n, double f) {
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  p(0, 0) = 2.0 * c.K(0, 0) / c.width;
  p(0, 1) = 2.0 * c.K(0, 1) / c.width;
  p(0, 2) = 2.0 * (c.K(0, 2) + 0.5) / c.width - 1.0;
  p(1, 1) = 2.0 * c.K(1, 1) / c.height;
  p(1, 2) = 2.0 * (c.K(1, 2) + 0.5) / c.height - 1.0;
  p(2, 2) = (f + n) / (f - n);
  p(2, 3) = -2.0 * f * n / (f - n);
  p(3, 2) = 1.0;
  return p.cast<float>();
}

void uploadTexture(const GlFunctions& gl, GLuint texture, const cv::Mat& rgba, bool mipmaps) {
  cv::Mat img = rgba.isContinuous() ? rgba : rgba.clone();
  gl.BindTexture(GL_TEXTURE_2D, texture);
  gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
  gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, img.cols, img.rows, 0, GL_RGBA, GL_UNSIGNED_BYTE, img.data);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, mipmaps ? GL_LINEAR_MIPMAP_LINEAR : GL_LINEAR);
  if (mipmaps) gl.GenerateMipmap(GL_TEXTURE_2D);
}

void unpremultiply(std::uint8_t* pixels, int width, int height, std::size_t stride) {
  for (int y = 0; y < height; ++y) {
    std::uint8_t* p = pixels + y * stride;
    for (int x = 0; x < width; ++x, p += 4) {
      const unsigned a = p[3];
      if (a == 0 || a == 255) continue;
      for (int c = 0; c < 3; ++c) p[c] = static_cast<std::uint8_t>(std::min(255u, (p[c] * 255u + a / 2) / a));
    }
  }
}

// `over` (premultiplied by its alpha) laid over the pixels at `under` (straight alpha): where it
// covers a pixel wholly it replaces it, where partly the pixel shows through by what is left.
void overPremultiplied(const cv::Mat& over, std::uint8_t* under, std::size_t stride) {
  for (int y = 0; y < over.rows; ++y) {
    const std::uint8_t* o = over.ptr<std::uint8_t>(y);
    std::uint8_t* u = under + y * stride;
    for (int x = 0; x < over.cols; ++x, o += 4, u += 4) {
      const unsigned a = o[3];
      if (a == 0) continue;
      if (a == 255) {
        std::memcpy(u, o, 4);
        continue;
      }
      const unsigned rest = 255 - a;
      for (int c = 0; c < 4; ++c) u[c] = static_cast<std::uint8_t>(std::min(255u, o[c] + (u[c] * rest + 127) / 255));
    }
  }
}

// A body drawn with one sample a pixel (premultiplied: its colour where it covers a pixel's
// centre, zero elsewhere) given the coverage along its silhouette that multisampling would
// measure. The outline is taken as the half-level line of the mask smoothed over about a pixel
// (a smooth curve through the staircase), and each pixel near it is covered by how far its
// centre lies inside that line: 0.5 + the signed distance, as a straight edge covers a pixel.
// A pixel keeps over half its coverage where its centre was covered and under half where it was
// not: thin parts (fingers) stay, and the alpha at one half is the body as drawn. A newly
// covered pixel takes its body neighbours' colour. Pixels off the outline keep what was drawn:
// the texture stays as sharp.
void smoothSilhouette(cv::Mat& premultiplied, cv::Mat& drawn, cv::Mat& alpha, cv::Mat& smooth) {
  premultiplied.copyTo(drawn);  // the neighbours' colours as drawn, while pixels change
  cv::extractChannel(premultiplied, alpha, 3);
  // In eight bits (OpenCV's fixed-point path): 1/255 of level is 1/100 of a pixel at the outline.
  cv::GaussianBlur(alpha, smooth, cv::Size(5, 5), 1.0, 1.0, cv::BORDER_REPLICATE);
  const int w = premultiplied.cols, h = premultiplied.rows;
  for (int y = 1; y + 1 < h; ++y) {
    const std::uint8_t* s0 = smooth.ptr<std::uint8_t>(y - 1);
    const std::uint8_t* s1 = smooth.ptr<std::uint8_t>(y);
    const std::uint8_t* s2 = smooth.ptr<std::uint8_t>(y + 1);
    std::uint8_t* row = premultiplied.ptr<std::uint8_t>(y);
    for (int x = 1; x + 1 < w; ++x) {
      if (s1[x] <= 2 || s1[x] >= 253) continue;  // away from the outline
      const float level = s1[x] / 255.0f;
      const bool centreCovered = alpha.at<std::uint8_t>(y, x) >= 128;
      const float gx = (s1[x + 1] - s1[x - 1]) / 510.0f, gy = (s2[x] - s0[x]) / 510.0f;
      const float slope = std::sqrt(gx * gx + gy * gy);
      float c = slope > 1e-4f ? 0.5f + (level - 0.5f) / slope : (centreCovered ? 1.0f : 0.0f);
      c = centreCovered ? std::clamp(c, 129 / 255.0f, 1.0f) : std::clamp(c, 0.0f, 127 / 255.0f);
      std::uint8_t* p = row + 4 * x;
      float colour[3] = {p[0] / 255.0f, p[1] / 255.0f, p[2] / 255.0f};
      if (!centreCovered) {  // the straight colour of the body pixels around it
        float sum[3] = {0, 0, 0}, weight = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const std::uint8_t* q = drawn.ptr<std::uint8_t>(y + dy) + 4 * (x + dx);
            if (alpha.at<std::uint8_t>(y + dy, x + dx) < 128) continue;
            for (int k = 0; k < 3; ++k) sum[k] += q[k];
            weight += 255;
          }
        if (weight == 0) continue;
        for (int k = 0; k < 3; ++k) colour[k] = sum[k] / weight;
      }
      for (int k = 0; k < 3; ++k) p[k] = static_cast<std::uint8_t>(std::lround(255 * c * colour[k]));
      p[3] = static_cast<std::uint8_t>(std::lround(255 * c));
    }
  }
}

}  // namespace

MeshRenderer::MeshRenderer(GlContext& context, const BodyModel& model, const std::vector<double>& shape)
    : context_(context), gl_(context.gl()), model_(model) {
  if (model_.uvTriangles.empty() || model_.uvVertexSource.empty())
    throw RenderError("body model " + model_.name + " has no render mesh");
  CurrentContext current(context_);
  std::array<float, 3 * static_cast<int>(BodyPart::Count)> colours;
  for (int p = 0; p < static_cast<int>(BodyPart::Count); ++p) {
    const auto c = partColour(static_cast<BodyPart>(p));
    for (int k = 0; k < 3; ++k) colours[3 * p + k] = c[k] / 255.0f;
  }
  try {
    backgroundProgram_ = link(gl_, kBackgroundVertexShader, kBackgroundFragmentShader);
    for (int k = 0; k < kMeshPrograms; ++k) {
      const int blendViews = std::max(0, k - kRenderModes + 1);
      const int mode = blendViews ? static_cast<int>(RenderMode::Texture) : k;
      const std::string prefix = "#version 330 core\n#define MODE " + std::to_string(mode) + "\n#define BLEND_VIEWS " +
                                 std::to_string(blendViews) + "\n";
      MeshProgram& p = programs_[k];
      p.id = link(gl_, kMeshVertexShader, kMeshFragmentShader, prefix.c_str());
      // A uniform the variant does not use has location -1, which glUniform ignores.
      p.bones = gl_.GetUniformLocation(p.id, "bones");
      p.worldToCamera = gl_.GetUniformLocation(p.id, "worldToCamera");
      p.projection = gl_.GetUniformLocation(p.id, "projection");
      p.depthRange = gl_.GetUniformLocation(p.id, "depthRange");
      p.cameraCentre = gl_.GetUniformLocation(p.id, "cameraCentre");
      p.viewLayer = gl_.GetUniformLocation(p.id, "viewLayer");
      p.viewGlobal = gl_.GetUniformLocation(p.id, "viewGlobal");
      gl_.UseProgram(p.id);
      gl_.Uniform1i(gl_.GetUniformLocation(p.id, "atlas"), 0);
      gl_.Uniform1i(gl_.GetUniformLocation(p.id, "views"), 2);
      gl_.Uniform1f(gl_.GetUniformLocation(p.id, "viewSpread"), kViewSpread);
      gl_.Uniform1f(gl_.GetUniformLocation(p.id, "viewFloor"), kViewFloor);
      gl_.Uniform1f(gl_.GetUniformLocation(p.id, "fusedWeight"), kFusedWeight);
      gl_.Uniform3fv(gl_.GetUniformLocation(p.id, "partColours"), static_cast<GLsizei>(BodyPart::Count), colours.data());
    }
  } catch (...) {
    if (backgroundProgram_) gl_.DeleteProgram(backgroundProgram_);
    for (MeshProgram& p : programs_)
      if (p.id) gl_.DeleteProgram(p.id);
    throw;
  }
  backgroundSampler_ = gl_.GetUniformLocation(backgroundProgram_, "background");
  gl_.UseProgram(backgroundProgram_);
  gl_.Uniform1i(backgroundSampler_, 1);
  gl_.UseProgram(0);

  // Static per-vertex data: UVs, skinning influences, part labels.
  const size_t n = model_.uvVertexSource.size();
  std::vector<StaticVertex> statics(n);
  for (size_t i = 0; i < n; ++i) {
    const int src = model_.uvVertexSource[i];
    StaticVertex& v = statics[i];
    v.uv[0] = model_.uvs[i].x();
    v.uv[1] = model_.uvs[i].y();
    for (int k = 0; k < 4; ++k) {
      v.weights[k] = model_.skinWeights[src][k].weight;
      v.joints[k] = static_cast<std::uint8_t>(model_.skinWeights[src][k].joint);
    }
    v.part = static_cast<std::uint8_t>(model_.parts[src]);
  }
  gl_.GenVertexArrays(1, &vao_);
  gl_.GenVertexArrays(1, &emptyVao_);
  gl_.GenBuffers(1, &positionBuffer_);
  gl_.GenBuffers(1, &staticBuffer_);
  gl_.GenBuffers(1, &indexBuffer_);
  gl_.BindVertexArray(vao_);
  gl_.BindBuffer(GL_ARRAY_BUFFER, staticBuffer_);
  gl_.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(n * sizeof(StaticVertex)), statics.data(), GL_STATIC_DRAW);
  const auto stride = static_cast<GLsizei>(sizeof(StaticVertex));
  gl_.EnableVertexAttribArray(2);
  gl_.VertexAttribPointer(2, 2, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(offsetof(StaticVertex, uv)));
  gl_.EnableVertexAttribArray(3);
  gl_.VertexAttribPointer(3, 4, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(offsetof(StaticVertex, weights)));
  gl_.EnableVertexAttribArray(4);
  gl_.VertexAttribIPointer(4, 4, GL_UNSIGNED_BYTE, stride, reinterpret_cast<void*>(offsetof(StaticVertex, joints)));
  gl_.EnableVertexAttribArray(5);
  gl_.VertexAttribIPointer(5, 1, GL_UNSIGNED_BYTE, stride, reinterpret_cast<void*>(offsetof(StaticVertex, part)));
  gl_.BindBuffer(GL_ARRAY_BUFFER, positionBuffer_);
  gl_.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(n * 6 * sizeof(float)), nullptr, GL_DYNAMIC_DRAW);
  gl_.EnableVertexAttribArray(0);
  gl_.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
  gl_.EnableVertexAttribArray(1);
  gl_.VertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), reinterpret_cast<void*>(3 * sizeof(float)));
  gl_.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, indexBuffer_);
  gl_.BufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(model_.uvTriangles.size() * sizeof(Eigen::Vector3i)),
                 model_.uvTriangles.data(), GL_STATIC_DRAW);
  gl_.BindVertexArray(0);

  gl_.GenTextures(1, &atlas_);
  gl_.GenTextures(1, &backgroundTexture_);
  uploadTexture(gl_, atlas_, defaultPartAtlas(model_), true);
  const cv::Mat black(1, 1, CV_8UC4, cv::Scalar(0, 0, 0, 0));
  uploadTexture(gl_, backgroundTexture_, black, false);
  shape_.clear();
  setShape(shape);
}

MeshRenderer::~MeshRenderer() {
  try {
    CurrentContext current(context_);
    releaseTargets();
    GLuint buffers[] = {positionBuffer_, staticBuffer_, indexBuffer_, viewDirectionBuffer_};
    gl_.DeleteBuffers(4, buffers);
    GLuint arrays[] = {vao_, emptyVao_};
    gl_.DeleteVertexArrays(2, arrays);
    GLuint textures[] = {atlas_, backgroundTexture_, viewAtlases_};
    gl_.DeleteTextures(3, textures);
    for (MeshProgram& p : programs_) {
      gl_.DeleteProgram(p.id);
      p.id = 0;
    }
    gl_.DeleteProgram(backgroundProgram_);
    backgroundProgram_ = vao_ = emptyVao_ = positionBuffer_ = staticBuffer_ = indexBuffer_ = 0;
    atlas_ = backgroundTexture_ = viewAtlases_ = viewDirectionBuffer_ = 0;
  } catch (...) {
    // The context is gone with its objects; nothing to release.
  }
}

int MeshRenderer::liveObjects() const {
  int n = 0;
  for (const MeshProgram& p : programs_) n += p.id != 0;
  for (GLuint o : {backgroundProgram_, vao_, emptyVao_, positionBuffer_, staticBuffer_, indexBuffer_, atlas_,
                   backgroundTexture_, viewAtlases_, viewDirectionBuffer_, msaaFbo_, msaaColour_, msaaDepth_, fbo_, colour_, depth_})
    n += o != 0;
  return n;
}

void MeshRenderer::setShape(const std::vector<double>& shape) {
  if (!shape_.empty() && shape == shape_) return;
  shape_ = shape;
  const Vertices plain = at::shapedVertices(model_, shape_);
  restJoints_ = regressJoints(model_, plain);
  shaped_ = withSurfaceOffsets(model_, plain, offsets_);
  // The bones' boxes, once per shape (pose blend shapes move vertices a little more: a margin then).
  for (auto& box : boneBoxes_) box.setEmpty();
  for (int v = 0; v < model_.skinVertices; ++v)
    for (const SkinWeight& w : model_.skinWeights[v])
      if (w.weight > 0) boneBoxes_[w.joint].extend(Eigen::Vector3f(shaped_.row(v).transpose()));
  const float margin = model_.poseDirections.size() > 0 ? 0.05f : 0.0f;
  for (auto& box : boneBoxes_)
    if (!box.isEmpty()) box.min().array() -= margin, box.max().array() += margin;
  CurrentContext current(context_);
  uploadVertices(shaped_);
  computeViewDirections();
}

void MeshRenderer::setSurfaceOffsets(const std::vector<float>& offsets) {
  if (offsets == offsets_) return;
  if (!offsets.empty() && static_cast<int>(offsets.size()) != model_.skinVertices)
    throw std::invalid_argument("surface offsets: " + std::to_string(offsets.size()) + " values for " + model_.name +
                                " with " + std::to_string(model_.skinVertices) + " skin vertices");
  offsets_ = offsets;
  const std::vector<double> shape = shape_;
  shape_.clear();
  setShape(shape);
}

void MeshRenderer::uploadVertices(const Vertices& shaped) {
  // Smooth normals over the closed skin surface (area weighted), shared across UV seams.
  std::vector<Eigen::Vector3f> normals(model_.skinVertices, Eigen::Vector3f::Zero());
  for (const auto& t : model_.triangles) {
    const Eigen::Vector3f a = shaped.row(t[0]), b = shaped.row(t[1]), c = shaped.row(t[2]);
    const Eigen::Vector3f n = (b - a).cross(c - a);
    for (int k = 0; k < 3; ++k) normals[t[k]] += n;
  }
  const size_t n = model_.uvVertexSource.size();
  std::vector<float> data(n * 6);
  for (size_t i = 0; i < n; ++i) {
    const int src = model_.uvVertexSource[i];
    const Eigen::Vector3f nn = normals[src].normalized();
    for (int k = 0; k < 3; ++k) {
      data[6 * i + k] = shaped(src, k);
      data[6 * i + 3 + k] = nn[k];
    }
  }
  gl_.BindBuffer(GL_ARRAY_BUFFER, positionBuffer_);
  gl_.BufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(data.size() * sizeof(float)), data.data());
  gl_.BindBuffer(GL_ARRAY_BUFFER, 0);
}

cv::Rect MeshRenderer::coverage(const SkinningTransforms& bones, const Camera& camera, double clipNear) const {
  const cv::Rect frame(0, 0, camera.width, camera.height);
  double x0 = 1e30, y0 = 1e30, x1 = -1e30, y1 = -1e30;
  for (int k = 0; k < kBodyJoints; ++k) {
    const Eigen::AlignedBox3f& box = boneBoxes_[k];
    if (box.isEmpty()) continue;
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3f rest = box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(corner));
      const Eigen::Vector3d c = camera.R * (bones[k] * rest.homogeneous()).cast<double>() + camera.t;
      if (c.z() <= clipNear) return frame;  // reaches behind the near plane: no bound here
      const double u = camera.K(0, 0) * c.x() / c.z() + camera.K(0, 1) * c.y() / c.z() + camera.K(0, 2);
      const double v = camera.K(1, 1) * c.y() / c.z() + camera.K(1, 2);
      x0 = std::min(x0, u), x1 = std::max(x1, u), y0 = std::min(y0, v), y1 = std::max(y1, v);
    }
  }
  if (x1 < x0) return {};
  // Two pixels more each way (rasterisation reaches the pixels a triangle's edge touches), within
  // the frame (clamped before the conversion: a bone near the camera projects far out).
  const auto clampTo = [](double v, int high) { return static_cast<int>(std::min<double>(high, std::max(0.0, v))); };
  const cv::Point from(clampTo(std::floor(x0) - 2, camera.width), clampTo(std::floor(y0) - 2, camera.height));
  const cv::Point to(clampTo(std::ceil(x1) + 3, camera.width), clampTo(std::ceil(y1) + 3, camera.height));
  return to.x > from.x && to.y > from.y ? cv::Rect(from, to) : cv::Rect();
}

void MeshRenderer::setAtlas(const cv::Mat& rgba) {
  if (rgba.empty() || rgba.type() != CV_8UC4) throw RenderError("the texture atlas must be an RGBA image");
  CurrentContext current(context_);
  uploadTexture(gl_, atlas_, rgba, true);
}

void MeshRenderer::setAppearanceViews(const std::vector<AppearanceView>& views) {
  for (const AppearanceView& v : views)
    if (v.rgba.type() != CV_8UC4 || v.rgba.size() != views.front().rgba.size() || v.rgba.empty())
      throw RenderError("the appearance views must be RGBA images of one size");
  CurrentContext current(context_);
  views_ = views;
  if (views_.empty()) {
    gl_.DeleteTextures(1, &viewAtlases_);
    gl_.DeleteBuffers(1, &viewDirectionBuffer_);
    viewAtlases_ = viewDirectionBuffer_ = 0;
    viewRootDirections_.clear();
    lastBlended_.clear();
    return;
  }
  // One texture array, each layer's colour premultiplied by its weight: the filtering (and the
  // mipmaps) then average colour only where the view saw the skin, and the blend divides it out.
  const int w = views_.front().rgba.cols, h = views_.front().rgba.rows;
  const size_t layer = static_cast<size_t>(w) * h * 4;
  std::vector<std::uint8_t> data(layer * views_.size());
  for (size_t i = 0; i < views_.size(); ++i) {
    cv::Mat premultiplied(h, w, CV_8UC4, data.data() + i * layer);
    cv::cvtColor(views_[i].rgba, premultiplied, cv::COLOR_RGBA2mRGBA);
    views_[i].rgba.release();  // the GL copy is the one used
  }
  if (!viewAtlases_) gl_.GenTextures(1, &viewAtlases_);
  gl_.BindTexture(GL_TEXTURE_2D_ARRAY, viewAtlases_);
  gl_.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
  gl_.TexImage3D(GL_TEXTURE_2D_ARRAY, 0, GL_RGBA8, w, h, static_cast<GLsizei>(views_.size()), 0, GL_RGBA,
                 GL_UNSIGNED_BYTE, data.data());
  gl_.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  gl_.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  gl_.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  gl_.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_NEAREST);
  gl_.GenerateMipmap(GL_TEXTURE_2D_ARRAY);
  gl_.BindTexture(GL_TEXTURE_2D_ARRAY, 0);
  if (!viewDirectionBuffer_) gl_.GenBuffers(1, &viewDirectionBuffer_);
  computeViewDirections();
}

void MeshRenderer::computeViewDirections() {
  if (views_.empty()) return;
  // The inverse of what the vertex shader does: the view's camera seen from each skinned vertex,
  // taken back into the rest pose's frame by the vertex's own blend of its bones.
  const size_t n = model_.uvVertexSource.size();
  std::vector<float> data(views_.size() * n * 3);
  viewRootDirections_.assign(views_.size(), Eigen::Vector3f::UnitZ());
  std::vector<Eigen::Vector3f> perSkin(model_.skinVertices);
  for (size_t i = 0; i < views_.size(); ++i) {
    const AppearanceView& view = views_[i];
    const PosedSkeleton posed = forwardKinematics(model_, restJoints_, view.pose, view.translation);
    const SkinningTransforms a = skinningTransforms(restJoints_, posed);
    const Eigen::Vector3f centre = view.camera.centre().cast<float>();
    for (int v = 0; v < model_.skinVertices; ++v) {
      Eigen::Matrix<float, 3, 4> s = Eigen::Matrix<float, 3, 4>::Zero();
      for (const SkinWeight& w : model_.skinWeights[v]) s += w.weight * a[w.joint];
      const Eigen::Vector3f world = s * Eigen::Vector3f(shaped_.row(v).transpose()).homogeneous();
      perSkin[v] = (Eigen::Matrix3f(s.leftCols<3>()).inverse() * (centre - world)).normalized();
    }
    float* out = data.data() + i * n * 3;
    for (size_t r = 0; r < n; ++r) {
      const Eigen::Vector3f& d = perSkin[model_.uvVertexSource[r]];
      out[3 * r] = d.x(), out[3 * r + 1] = d.y(), out[3 * r + 2] = d.z();
    }
    viewRootDirections_[i] =
        (a[0].leftCols<3>().transpose() * (centre - posed.joints[0].cast<float>())).normalized();
  }
  gl_.BindBuffer(GL_ARRAY_BUFFER, viewDirectionBuffer_);
  gl_.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(data.size() * sizeof(float)), data.data(), GL_STATIC_DRAW);
  gl_.BindBuffer(GL_ARRAY_BUFFER, 0);
}

MeshRenderer::ViewChoice MeshRenderer::chooseViews(const SkinningTransforms& bones, const PosedSkeleton& posed,
                                                  const Camera& camera) {
  ViewChoice choice;
  lastBlended_.clear();
  if (views_.empty()) return choice;
  const Eigen::Vector3f root =
      (bones[0].leftCols<3>().transpose() * (camera.centre() - posed.joints[0]).cast<float>()).normalized();
  std::vector<std::pair<float, int>> byAngle;
  for (size_t i = 0; i < views_.size(); ++i)
    byAngle.emplace_back(std::acos(std::clamp(root.dot(viewRootDirections_[i]), -1.0f, 1.0f)), static_cast<int>(i));
  std::sort(byAngle.begin(), byAngle.end());
  choice.count = std::min<int>(kBlendedViews, static_cast<int>(byAngle.size()));
  // As the unstructured lumigraph does: the nearest views weigh by how much nearer they are than
  // the first one left out, so that a view enters and leaves the blend at weight 0, no pop.
  const bool more = static_cast<int>(byAngle.size()) > choice.count;
  const float cut = more ? byAngle[choice.count].first : 0.0f;
  for (int k = 0; k < choice.count; ++k) {
    choice.layer[k] = static_cast<float>(byAngle[k].second);
    choice.weight[k] = more ? std::max(0.0f, 1.0f - byAngle[k].first / std::max(cut, 1e-6f)) : 1.0f;
    lastBlended_.push_back(byAngle[k].second);
  }
  return choice;
}

void MeshRenderer::setBackground(const Background& b) {
  if (b.kind == Background::Kind::Image && (b.image.empty() || b.image.type() != CV_8UC4))
    throw RenderError("the background image must be an RGBA image");
  background_ = b;
  backgroundFrame_.release();  // scaled and uploaded at the first frame
  ++backgroundSerial_;
}

void MeshRenderer::fitBackgroundToFrame(int width, int height, PixelOrder order) {
  if (background_.kind != Background::Kind::Image) return;
  if (backgroundFrame_.cols == width && backgroundFrame_.rows == height && backgroundOrder_ == order) return;
  cv::Mat rgba = background_.image;
  if (rgba.cols != width || rgba.rows != height) {
    // Area averaging when shrinking (a plate from a phone photo into a smaller video), bilinear
    // when enlarging.
    const bool shrink = width < rgba.cols && height < rgba.rows;
    cv::resize(background_.image, rgba, cv::Size(width, height), 0, 0, shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
  }
  uploadTexture(gl_, backgroundTexture_, rgba, false);
  if (order == PixelOrder::BGRA) cv::cvtColor(rgba, backgroundFrame_, cv::COLOR_RGBA2BGRA);
  else backgroundFrame_ = rgba.isContinuous() ? rgba : rgba.clone();
  backgroundOrder_ = order;
}

void MeshRenderer::releaseTargets() {
  GLuint fbos[] = {msaaFbo_, fbo_};
  GLuint rbs[] = {msaaColour_, msaaDepth_, colour_, depth_};
  gl_.DeleteFramebuffers(2, fbos);  // zero names are ignored
  gl_.DeleteRenderbuffers(4, rbs);
  msaaFbo_ = fbo_ = msaaColour_ = msaaDepth_ = colour_ = depth_ = 0;
  targetWidth_ = targetHeight_ = 0;
  targetSamples_ = -1;
}

void MeshRenderer::ensureTargets(int width, int height, int samples) {
  // A frame without samples uses the single-sample target alone: the multisampled one stays for
  // the next frame that wants it (modes can alternate frame by frame).
  if (width == targetWidth_ && height == targetHeight_ && (samples == targetSamples_ || samples == 0)) return;
  releaseTargets();
  GLint maxSize = 0, maxSamples = 0;
  gl_.GetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &maxSize);
  gl_.GetIntegerv(GL_MAX_SAMPLES, &maxSamples);
  if (width < 1 || height < 1 || width > maxSize || height > maxSize)
    throw RenderError("frame size " + std::to_string(width) + "x" + std::to_string(height) + " outside 1.." +
                      std::to_string(maxSize));
  targetSamples_ = samples;  // as asked: a driver's lower maximum must not remake them every frame
  if (samples > maxSamples) samples = maxSamples;
  auto makeTarget = [&](GLuint& fbo, GLuint& colour, GLuint& depth, int s) {
    gl_.GenFramebuffers(1, &fbo);
    gl_.GenRenderbuffers(1, &colour);
    gl_.GenRenderbuffers(1, &depth);
    gl_.BindFramebuffer(GL_FRAMEBUFFER, fbo);
    gl_.BindRenderbuffer(GL_RENDERBUFFER, colour);
    gl_.RenderbufferStorageMultisample(GL_RENDERBUFFER, s, GL_RGBA8, width, height);
    gl_.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colour);
    gl_.BindRenderbuffer(GL_RENDERBUFFER, depth);
    gl_.RenderbufferStorageMultisample(GL_RENDERBUFFER, s, GL_DEPTH_COMPONENT24, width, height);
    gl_.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth);
    if (gl_.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw RenderError("framebuffer " + std::to_string(width) + "x" + std::to_string(height) + " with " +
                        std::to_string(s) + " samples is incomplete");
  };
  makeTarget(fbo_, colour_, depth_, 0);
  if (samples > 0) makeTarget(msaaFbo_, msaaColour_, msaaDepth_, samples);
  gl_.BindFramebuffer(GL_FRAMEBUFFER, 0);
  gl_.BindRenderbuffer(GL_RENDERBUFFER, 0);
  targetWidth_ = width;
  targetHeight_ = height;
}

void MeshRenderer::render(const BodyPose& pose, const Eigen::Vector3d& translation, const Camera& camera,
                          const RenderSettings& s, PixelOrder order, std::uint8_t* pixels, std::size_t stride) {
  draw(pose, translation, camera, s, order, pixels, stride, false);
}

cv::Rect MeshRenderer::draw(const BodyPose& pose, const Eigen::Vector3d& translation, const Camera& camera,
                            const RenderSettings& s, PixelOrder order, std::uint8_t* pixels, std::size_t stride,
                            bool forI420) {
  if (stride % 4 != 0 || stride < static_cast<std::size_t>(camera.width) * 4)
    throw RenderError("row stride " + std::to_string(stride) + " does not hold " + std::to_string(camera.width) +
                      " RGBA pixels");
  CurrentContext current(context_);
  const bool exact = s.mode == RenderMode::Iuv || s.mode == RenderMode::Depth;  // values, never blended
  const bool pictureMode = s.mode == RenderMode::Texture || s.mode == RenderMode::Parts || s.mode == RenderMode::Normals;
  // The edge blend is for what a viewer sees. A mask is for measuring, and its alpha is the
  // coverage: multisampled, its half level lies where the body's outline is (one sample a pixel
  // puts it a little off along thin parts at small sizes).
  const bool feathered = pictureMode && s.antialias == Antialias::Edge;
  const int samples = exact || feathered || s.antialias == Antialias::None ? 0 : std::max(0, s.samples);
  ensureTargets(camera.width, camera.height, samples);
  const bool multisample = samples > 0 && msaaFbo_ != 0;

  // Per frame: the pose's skinning transforms (and SMPL's pose blend shapes, when the model has them).
  const PosedSkeleton posed = forwardKinematics(model_, restJoints_, pose, translation);
  const SkinningTransforms a = skinningTransforms(restJoints_, posed);
  if (model_.poseDirections.size() > 0) uploadVertices(poseBlendedVertices(model_, shaped_, pose));
  std::array<float, 16 * kBodyJoints> bones;
  for (int k = 0; k < kBodyJoints; ++k) {
    Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
    m.topRows<3>() = a[k];
    std::memcpy(&bones[16 * k], m.data(), 16 * sizeof(float));
  }
  Eigen::Matrix4f worldToCamera = Eigen::Matrix4f::Identity();
  worldToCamera.topLeftCorner<3, 3>() = camera.R.cast<float>();
  worldToCamera.topRightCorner<3, 1>() = camera.t.cast<float>();
  const Eigen::Matrix4f projection = projectionFromIntrinsics(camera, s.clipNear, s.clipFar);

  const ViewChoice views = s.mode == RenderMode::Texture ? chooseViews(a, posed, camera) : ViewChoice{};
  const Background::Kind bg = pictureMode ? background_.kind : Background::Kind::Transparent;
  auto drawBackground = [&] {
    if (bg == Background::Kind::Colour)
      gl_.ClearColor(background_.colour[0] / 255.0f, background_.colour[1] / 255.0f, background_.colour[2] / 255.0f,
                     background_.colour[3] / 255.0f);
    else
      gl_.ClearColor(0, 0, 0, 0);
    gl_.Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    if (bg != Background::Kind::Image) return;
    gl_.Disable(GL_DEPTH_TEST);
    gl_.Disable(GL_CULL_FACE);
    gl_.UseProgram(backgroundProgram_);
    gl_.ActiveTexture(GL_TEXTURE1);
    gl_.BindTexture(GL_TEXTURE_2D, backgroundTexture_);
    gl_.BindVertexArray(emptyVao_);
    gl_.DrawArrays(GL_TRIANGLES, 0, 3);
  };
  auto drawBody = [&] {
    gl_.Enable(GL_DEPTH_TEST);
    gl_.DepthFunc(GL_LESS);
    // The image rows run top first (see projectionFromIntrinsics), which mirrors the winding.
    gl_.Enable(GL_CULL_FACE);
    gl_.FrontFace(GL_CW);
    gl_.CullFace(GL_BACK);
    const MeshProgram& p = programs_[views.count > 0 ? kRenderModes - 1 + views.count : static_cast<int>(s.mode)];
    gl_.UseProgram(p.id);
    gl_.UniformMatrix4fv(p.bones, kBodyJoints, GL_FALSE, bones.data());
    gl_.UniformMatrix4fv(p.worldToCamera, 1, GL_FALSE, worldToCamera.data());
    gl_.UniformMatrix4fv(p.projection, 1, GL_FALSE, projection.data());
    gl_.Uniform2f(p.depthRange, static_cast<float>(s.depthNear), static_cast<float>(s.depthFar));
    gl_.ActiveTexture(GL_TEXTURE0);
    gl_.BindTexture(GL_TEXTURE_2D, atlas_);
    gl_.BindVertexArray(vao_);
    if (views.count > 0) {
      const Eigen::Vector3f centre = camera.centre().cast<float>();
      gl_.Uniform3fv(p.cameraCentre, 1, centre.data());
      gl_.Uniform3fv(p.viewLayer, 1, views.layer.data());
      gl_.Uniform3fv(p.viewGlobal, 1, views.weight.data());
      gl_.ActiveTexture(GL_TEXTURE2);
      gl_.BindTexture(GL_TEXTURE_2D_ARRAY, viewAtlases_);
      gl_.BindBuffer(GL_ARRAY_BUFFER, viewDirectionBuffer_);
      const size_t section = model_.uvVertexSource.size() * 3 * sizeof(float);
      for (int k = 0; k < kBlendedViews; ++k) {
        if (k < views.count) {
          gl_.EnableVertexAttribArray(6 + k);
          gl_.VertexAttribPointer(6 + k, 3, GL_FLOAT, GL_FALSE, 0,
                                  reinterpret_cast<void*>(static_cast<size_t>(views.layer[k]) * section));
        } else {
          gl_.DisableVertexAttribArray(6 + k);
        }
      }
      gl_.BindBuffer(GL_ARRAY_BUFFER, 0);
    }
    gl_.DrawElements(GL_TRIANGLES, static_cast<GLsizei>(3 * model_.uvTriangles.size()), GL_UNSIGNED_INT, nullptr);
    gl_.BindVertexArray(0);
    gl_.UseProgram(0);
  };

  fitBackgroundToFrame(camera.width, camera.height, order);
  // The resolved pixels of `r` into `into`, rows `intoStride` bytes apart.
  auto readBack = [&](const cv::Rect& r, std::uint8_t* into, std::size_t intoStride) {
    gl_.BindFramebuffer(GL_READ_FRAMEBUFFER, fbo_);
    gl_.ReadBuffer(GL_COLOR_ATTACHMENT0);
    gl_.PixelStorei(GL_PACK_ALIGNMENT, 4);
    gl_.PixelStorei(GL_PACK_ROW_LENGTH, static_cast<GLint>(intoStride / 4));
    gl_.ReadPixels(r.x, r.y, r.width, r.height, order == PixelOrder::RGBA ? GL_RGBA : GL_BGRA, GL_UNSIGNED_BYTE, into);
    gl_.PixelStorei(GL_PACK_ROW_LENGTH, 0);
  };
  const cv::Rect frame(0, 0, camera.width, camera.height);
  cv::Rect drawn = frame;
  if (!multisample && !feathered) {
    gl_.BindFramebuffer(GL_FRAMEBUFFER, fbo_);
    gl_.Viewport(0, 0, camera.width, camera.height);
    drawBackground();
    drawBody();
    readBack(frame, pixels, stride);
  } else {
    // Anti-aliased, the GL work is only where the body can be (its bones' boxes projected): on a
    // CPU rasteriser clearing, filling, resolving and reading the whole frame cost more than the
    // body. The rest of the frame is the background, copied here; inside the box the body goes
    // over it with its coverage (multisampled, or its outline's), so the edges blend with it.
    cv::Rect body = coverage(a, camera, s.clipNear);
    if (forI420 && !body.empty()) {
      // On even pixels, as I420's chroma samples cover two by two.
      const int x0 = body.x & ~1, y0 = body.y & ~1;
      body = cv::Rect(x0, y0, ((body.br().x + 1) & ~1) - x0, ((body.br().y + 1) & ~1) - y0) & frame;
    }
    drawn = body;
    // For I420, only the body's box: the caller has the rest of the background already.
    cv::Mat out = cv::Mat(camera.height, camera.width, CV_8UC4, pixels, stride)(forI420 ? body : frame);
    if (bg == Background::Kind::Image) {
      backgroundFrame_(forI420 ? body : frame).copyTo(out);
    } else if (bg == Background::Kind::Colour) {
      const auto& c = background_.colour;
      out.setTo(order == PixelOrder::RGBA ? cv::Scalar(c[0], c[1], c[2], c[3]) : cv::Scalar(c[2], c[1], c[0], c[3]));
    } else {
      out.setTo(cv::Scalar::all(0));
    }
    if (!body.empty()) {
      // The body alone over a transparent clear: its resolved pixels are its colour times its
      // coverage, and the background goes under it here as the samples would have mixed it.
      gl_.BindFramebuffer(GL_FRAMEBUFFER, multisample ? msaaFbo_ : fbo_);
      gl_.Viewport(0, 0, camera.width, camera.height);
      gl_.Enable(GL_SCISSOR_TEST);  // window rows are image rows (see projectionFromIntrinsics)
      gl_.Scissor(body.x, body.y, body.width, body.height);
      gl_.ClearColor(0, 0, 0, 0);
      gl_.Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
      drawBody();
      if (multisample) {
        gl_.BindFramebuffer(GL_READ_FRAMEBUFFER, msaaFbo_);
        gl_.BindFramebuffer(GL_DRAW_FRAMEBUFFER, fbo_);
        gl_.BlitFramebuffer(body.x, body.y, body.br().x, body.br().y, body.x, body.y, body.br().x, body.br().y,
                            GL_COLOR_BUFFER_BIT, GL_NEAREST);
      }
      gl_.Disable(GL_SCISSOR_TEST);
      std::uint8_t* corner = pixels + body.y * stride + 4 * static_cast<std::size_t>(body.x);
      bodyPixels_.create(body.height, body.width, CV_8UC4);
      readBack(body, bodyPixels_.data, bodyPixels_.step);
      if (feathered) smoothSilhouette(bodyPixels_, edgeDrawn_, edgeAlpha_, edgeLevel_);
      if (bg == Background::Kind::Transparent && !forI420) {
        cv::Mat into(body.height, body.width, CV_8UC4, corner, stride);
        bodyPixels_.copyTo(into);
        // Compositors take straight alpha: the coverage is divided out (edge pixels only).
        unpremultiply(corner, body.width, body.height, stride);
      } else {
        overPremultiplied(bodyPixels_, corner, stride);
      }
    }
  }
  gl_.BindFramebuffer(GL_FRAMEBUFFER, 0);
  const GLenum error = gl_.GetError();
  if (error != GL_NO_ERROR) throw RenderError("OpenGL error " + std::to_string(error) + " while rendering");
  return drawn;
}

void MeshRenderer::renderI420(const BodyPose& pose, const Eigen::Vector3d& translation, const Camera& camera,
                              const RenderSettings& s, const YuvMatrix& matrix, const I420Planes& out) {
  if (s.mode == RenderMode::Iuv || s.mode == RenderMode::Depth)
    throw RenderError(std::string("mode ") + renderModeName(s.mode) + " gives values, not a picture: it needs RGBA, not I420");
  const cv::Rect frame(0, 0, camera.width, camera.height);
  const cv::Size chroma((camera.width + 1) / 2, (camera.height + 1) / 2);
  // The background outside the body is the same in every frame: converted once, copied after.
  const auto key = std::make_tuple(camera.width, camera.height, matrix.kr, matrix.kb, matrix.fullRange, backgroundSerial_);
  if (yuvBackground_.y.empty() || yuvBackground_.key != key) {
    cv::Mat plain;
    if (background_.kind == Background::Kind::Image) {
      CurrentContext current(context_);  // the scaled image is uploaded too
      fitBackgroundToFrame(camera.width, camera.height, PixelOrder::RGBA);
      plain = backgroundFrame_;
    } else {
      const auto& c = background_.colour;
      plain = cv::Mat(camera.height, camera.width, CV_8UC4,
                      background_.kind == Background::Kind::Colour ? cv::Scalar(c[0], c[1], c[2], c[3]) : cv::Scalar::all(0));
    }
    yuvBackground_.y.create(camera.height, camera.width, CV_8U);
    yuvBackground_.u.create(chroma, CV_8U);
    yuvBackground_.v.create(chroma, CV_8U);
    rgbaToI420(plain, false, matrix,
               I420Planes{yuvBackground_.y.data, yuvBackground_.u.data, yuvBackground_.v.data, yuvBackground_.y.step,
                          yuvBackground_.u.step, yuvBackground_.v.step});
    yuvBackground_.key = key;
  }
  if (rgbaScratch_.cols != camera.width || rgbaScratch_.rows != camera.height) rgbaScratch_.create(camera.height, camera.width, CV_8UC4);
  const cv::Rect box = draw(pose, translation, camera, s, PixelOrder::RGBA, rgbaScratch_.data, rgbaScratch_.step, true) & frame;
  if (box == frame) {  // drawn whole
    rgbaToI420(rgbaScratch_, false, matrix, out);
    return;
  }
  yuvBackground_.y.copyTo(cv::Mat(camera.height, camera.width, CV_8U, out.y, out.yStride));
  yuvBackground_.u.copyTo(cv::Mat(chroma, CV_8U, out.u, out.uStride));
  yuvBackground_.v.copyTo(cv::Mat(chroma, CV_8U, out.v, out.vStride));
  if (!box.empty()) rgbaToI420(rgbaScratch_(box), false, matrix, out, box.x, box.y);
}

cv::Mat MeshRenderer::render(const BodyPose& pose, const Eigen::Vector3d& translation, const Camera& camera,
                             const RenderSettings& settings) {
  cv::Mat out(camera.height, camera.width, CV_8UC4);
  render(pose, translation, camera, settings, PixelOrder::RGBA, out.data, out.step);
  return out;
}

}  // namespace at

namespace at {

cv::Mat loadRgbaImage(const std::string& path) {
  const cv::Mat img = readImageFile(path, cv::IMREAD_UNCHANGED);
  cv::Mat rgba;
  if (img.depth() != CV_8U) throw InputError(path, 0, "only 8-bit images are supported");
  switch (img.channels()) {
    case 1: cv::cvtColor(img, rgba, cv::COLOR_GRAY2RGBA); break;
    case 3: cv::cvtColor(img, rgba, cv::COLOR_BGR2RGBA); break;
    case 4: cv::cvtColor(img, rgba, cv::COLOR_BGRA2RGBA); break;
    default: throw InputError(path, 0, "unsupported channel count " + std::to_string(img.channels()));
  }
  return rgba;
}

Background parseBackground(const std::string& text) {
  Background b;
  if (text.empty() || text == "transparent") return b;
  if (text[0] == '#') {
    const std::string hex = text.substr(1);
    if ((hex.size() != 6 && hex.size() != 8) || hex.find_first_not_of("0123456789abcdefABCDEF") != std::string::npos)
      throw std::invalid_argument("background colour '" + text + "' is not #RRGGBB or #RRGGBBAA");
    b.kind = Background::Kind::Colour;
    for (size_t i = 0; i < hex.size() / 2; ++i)
      b.colour[i] = static_cast<std::uint8_t>(std::stoi(hex.substr(2 * i, 2), nullptr, 16));
    if (hex.size() == 6) b.colour[3] = 255;
    return b;
  }
  b.kind = Background::Kind::Image;
  b.image = loadRgbaImage(text);
  return b;
}

}  // namespace at
