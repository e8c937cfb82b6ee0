#include "perception/blazepose.h"
#include "perception/depthwise_convolution.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include <opencv2/imgproc.hpp>

#include "common/error.h"

namespace at {

namespace {

constexpr int kDetectorSize = 224;
constexpr int kLandmarkSize = 256;

// Output layers by the part of their name that survives cv::dnn's layer fusion.
std::vector<std::string> outputLayers(const cv::dnn::Net& net, const std::vector<std::string>& keys, const std::string& path) {
  const std::vector<std::string> names = net.getUnconnectedOutLayersNames();
  std::vector<std::string> out;
  for (const auto& key : keys) {
    auto it = std::find_if(names.begin(), names.end(), [&](const std::string& n) { return n.find(key) != std::string::npos; });
    if (it == names.end()) throw InputError(path, 0, "the model has no output " + key + " (not a converted BlazePose model?)");
    out.push_back(*it);
  }
  return out;
}

double sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }


// MediaPipe's SSD anchors for the pose detector: strides 8, 16, 32, 32, 32 on 224x224, two
// anchors per layer and cell, layers of one stride merged; fixed size, so only centres matter.
std::vector<Eigen::Vector2d> detectorAnchors() {
  const int strides[] = {8, 16, 32, 32, 32};
  std::vector<Eigen::Vector2d> anchors;
  for (int layer = 0; layer < 5;) {
    int last = layer, perCell = 0;
    while (last < 5 && strides[last] == strides[layer]) {
      perCell += 2;
      ++last;
    }
    const int cells = kDetectorSize / strides[layer];
    for (int y = 0; y < cells; ++y)
      for (int x = 0; x < cells; ++x)
        for (int a = 0; a < perCell; ++a) anchors.emplace_back((x + 0.5) / cells, (y + 0.5) / cells);
    layer = last;
  }
  return anchors;  // 28*28*2 + 14*14*2 + 7*7*6 = 2254
}

}  // namespace

cv::dnn::Net loadModelNet(const std::string& path, const std::string& what) {
  if (!std::ifstream(path).good()) throw InputError(path, 0, what + " not found (scripts/setup converts it into build/tools/models)");
  try {
    useFastConvolutionLayers();
    cv::dnn::Net net = cv::dnn::readNetFromTensorflow(path);
    if (net.empty()) throw InputError(path, 0, "not a TensorFlow graph cv::dnn can read");
    net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
    return net;
  } catch (const cv::Exception& e) {
    throw InputError(path, 0, std::string("not a TensorFlow graph cv::dnn can read: ") + e.what());
  }
}

const char* blazePoseVariantName(BlazePoseVariant v) {
  switch (v) {
    case BlazePoseVariant::Lite: return "lite";
    case BlazePoseVariant::Full: return "full";
    case BlazePoseVariant::Heavy: return "heavy";
  }
  return "?";
}

BlazePoseFiles BlazePoseFiles::in(const std::string& dir, BlazePoseVariant v) {
  return {dir + "/blazepose-detector.pb", dir + "/blazepose-" + blazePoseVariantName(v) + ".pb"};
}

cv::Mat RegionOfInterest::toCrop(int side) const {
  // crop = R(-rotation) (frame - centre) * side / size + side / 2
  const double k = side / size, c = std::cos(rotation), s = std::sin(rotation);
  cv::Mat m(2, 3, CV_64F);
  m.at<double>(0, 0) = k * c;
  m.at<double>(0, 1) = k * s;
  m.at<double>(1, 0) = -k * s;
  m.at<double>(1, 1) = k * c;
  m.at<double>(0, 2) = side / 2.0 - (m.at<double>(0, 0) * centre.x() + m.at<double>(0, 1) * centre.y());
  m.at<double>(1, 2) = side / 2.0 - (m.at<double>(1, 0) * centre.x() + m.at<double>(1, 1) * centre.y());
  return m;
}

namespace {
RegionOfInterest alignedRegion(const Eigen::Vector2d& hips, const Eigen::Vector2d& top) {
  RegionOfInterest r;
  r.centre = hips;
  const Eigen::Vector2d d = top - hips;
  r.size = 2.0 * d.norm() * 1.25;
  r.rotation = std::atan2(d.x(), -d.y());
  return r;
}
}  // namespace

RegionOfInterest PoseDetection::region() const { return alignedRegion(keypoints[0], keypoints[1]); }

RegionOfInterest regionFromLandmarks(const PoseLandmarks& l) { return alignedRegion(l.alignment[0], l.alignment[1]); }

PoseDetector::PoseDetector(const std::string& path) : net_(loadModelNet(path, "pose model")), anchors_(detectorAnchors()) {
  outputs_ = outputLayers(net_, {"/classifier_person_8_", "/classifier_person_16_", "/classifier_person_32_",
                                 "/regressor_person_8_", "/regressor_person_16_", "/regressor_person_32_"}, path);
}

std::optional<PoseDetection> PoseDetector::detect(const cv::Mat& rgb, double minScore) {
  std::vector<PoseDetection> all = detectAll(rgb, minScore);
  if (all.empty()) return std::nullopt;
  return all.front();
}

namespace {
// Intersection over the smaller box: the full view and a tile give one person boxes of unlike
// sizes, one inside the other, whose union-based overlap is small.
double overlap(const cv::Rect2d& a, const cv::Rect2d& b) {
  const double i = (a & b).area(), smaller = std::min(a.area(), b.area());
  return smaller > 0 ? i / smaller : 0.0;
}
// Best first; a detection overlapping a better one by more than `limit` is the same person.
void suppressNonMaxima(std::vector<PoseDetection>& d, double limit = 0.5) {
  std::sort(d.begin(), d.end(), [](const PoseDetection& a, const PoseDetection& b) { return a.score > b.score; });
  std::vector<PoseDetection> kept;
  for (const PoseDetection& c : d) {
    bool same = false;
    for (const PoseDetection& k : kept) same = same || overlap(c.box, k.box) > limit;
    if (!same) kept.push_back(c);
  }
  d = std::move(kept);
}
}  // namespace

std::vector<PoseDetection> PoseDetector::detectAll(const cv::Mat& rgb, double minScore) {
  // The detector sees a 224x224 letterbox: in a wide frame a person shrinks to a few dozen
  // pixels, so square tiles across the frame are searched too. A 4:3 frame keeps three quarters
  // of the input, as much as a square one of that height, and is searched whole: the tiles would
  // make each detection cost four (half a second on two cores, the worst frames of a live run).
  std::vector<PoseDetection> all = detectIn(rgb, minScore);
  const int side = std::min(rgb.cols, rgb.rows), longer = std::max(rgb.cols, rgb.rows);
  if (longer > 1.5 * side) {
    const int tiles = (longer + side - 1) / side + 1;
    for (int t = 0; t < tiles; ++t) {
      const int offset = (longer - side) * t / (tiles - 1);
      const cv::Rect r = rgb.cols > rgb.rows ? cv::Rect(offset, 0, side, side) : cv::Rect(0, offset, side, side);
      for (PoseDetection d : detectIn(rgb(r), minScore)) {
        const Eigen::Vector2d shift(r.x, r.y);
        d.box.x += r.x;
        d.box.y += r.y;
        for (auto& k : d.keypoints) k += shift;
        all.push_back(d);
      }
    }
  }
  suppressNonMaxima(all);
  return all;
}

std::vector<PoseDetection> PoseDetector::detectIn(const cv::Mat& rgb, double minScore) {
  // Letterbox into 224x224, values in [-1, 1].
  const double scale = static_cast<double>(kDetectorSize) / std::max(rgb.cols, rgb.rows);
  const int w = std::max(1, cvRound(rgb.cols * scale)), h = std::max(1, cvRound(rgb.rows * scale));
  const int left = (kDetectorSize - w) / 2, top = (kDetectorSize - h) / 2;
  cv::Mat square(kDetectorSize, kDetectorSize, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::resize(rgb, square(cv::Rect(left, top, w, h)), cv::Size(w, h), 0, 0, cv::INTER_AREA);
  net_.setInput(cv::dnn::blobFromImage(square, 2.0 / 255, cv::Size(), cv::Scalar(127.5, 127.5, 127.5), false, false));
  std::vector<cv::Mat> out;
  net_.forward(out, outputs_);
  std::vector<PoseDetection> found;
  int total = 0;
  for (int s = 0; s < 3; ++s) total += out[s].size[1] * out[s].size[2] * out[s].size[3];
  if (total != static_cast<int>(anchors_.size())) return found;
  auto toFrame = [&](double nx, double ny) {
    return Eigen::Vector2d((nx * kDetectorSize - left) / scale, (ny * kDetectorSize - top) / scale);
  };
  // Outputs are NCHW: channel a*K + k of cell (y, x) is value k of anchor (y*W + x)*A + a.
  const double minRaw = std::log(minScore / (1.0 - std::min(minScore, 1.0 - 1e-9)));
  int base = 0;
  for (int s = 0; s < 3; ++s) {
    const cv::Mat& cls = out[s];
    const cv::Mat& reg = out[3 + s];
    const int A = cls.size[1], H = cls.size[2], W = cls.size[3];
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        for (int a = 0; a < A; ++a) {
          const float raw = cls.ptr<float>(0, a, y)[x];
          if (!(raw >= minRaw)) continue;
          auto value = [&](int k) { return reg.ptr<float>(0, a * 12 + k, y)[x] / kDetectorSize; };
          const Eigen::Vector2d anchor = anchors_[base + (y * W + x) * A + a];
          PoseDetection d;
          d.score = sigmoid(std::min(100.0, std::max(-100.0, static_cast<double>(raw))));
          const Eigen::Vector2d c = toFrame(anchor.x() + value(0), anchor.y() + value(1));
          const double bw = value(2) * kDetectorSize / scale, bh = value(3) * kDetectorSize / scale;
          d.box = cv::Rect2d(c.x() - bw / 2, c.y() - bh / 2, bw, bh);
          for (int k = 0; k < 4; ++k) d.keypoints[k] = toFrame(anchor.x() + value(4 + 2 * k), anchor.y() + value(5 + 2 * k));
          found.push_back(d);
        }
    base += H * W * A;
  }
  return found;
}

PoseLandmarker::PoseLandmarker(const std::string& path) : net_(loadModelNet(path, "pose model")) {
  outputs_ = outputLayers(net_, {"/ld_3d/", "/output_poseflag/", "/world_3d/", "/activation_segmentation/"}, path);
  outputsWithoutMask_.assign(outputs_.begin(), outputs_.begin() + 3);
}

PoseLandmarks PoseLandmarker::run(const cv::Mat& rgb, const RegionOfInterest& region, bool withMask) {
  PoseLandmarks r;
  r.region = region;
  if (region.size < 4) return r;
  const cv::Mat toCrop = region.toCrop(kLandmarkSize);
  cv::Mat crop;
  cv::warpAffine(rgb, crop, toCrop, cv::Size(kLandmarkSize, kLandmarkSize), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  net_.setInput(cv::dnn::blobFromImage(crop, 1.0 / 255, cv::Size(), cv::Scalar(), false, false));
  std::vector<cv::Mat> out;
  net_.forward(out, withMask ? outputs_ : outputsWithoutMask_);
  const float* ld = out[0].ptr<float>();
  const float* world = out[2].ptr<float>();
  r.poseFlag = out[1].ptr<float>()[0];
  cv::Mat fromCrop;
  cv::invertAffineTransform(toCrop, fromCrop);
  const double zScale = region.size / kLandmarkSize;
  const double rollC = std::cos(region.rotation), rollS = std::sin(region.rotation);
  auto toFrame = [&](double x, double y) {
    return Eigen::Vector2d(fromCrop.at<double>(0, 0) * x + fromCrop.at<double>(0, 1) * y + fromCrop.at<double>(0, 2),
                           fromCrop.at<double>(1, 0) * x + fromCrop.at<double>(1, 1) * y + fromCrop.at<double>(1, 2));
  };
  for (int i = 0; i < kBlazePoseLandmarks; ++i) {
    const float* p = ld + 5 * i;
    const Eigen::Vector2d xy = toFrame(p[0], p[1]);
    r.image[i] = Eigen::Vector3d(xy.x(), xy.y(), p[2] * zScale);
    r.visibility[i] = sigmoid(p[3]);
    r.presence[i] = sigmoid(p[4]);
    // The world landmarks are in the crop's axes: turned back by the crop's roll (MediaPipe's
    // world landmark projection), so a tilted person's world is the frame's.
    const double wx = world[3 * i], wy = world[3 * i + 1];
    r.world[i] = Eigen::Vector3d(rollC * wx - rollS * wy, rollS * wx + rollC * wy, world[3 * i + 2]);
  }
  for (int k = 0; k < 2; ++k) r.alignment[k] = toFrame(ld[5 * (33 + k)], ld[5 * (33 + k) + 1]);
  r.found = true;
  if (withMask) {
    const cv::Mat crop32(kLandmarkSize, kLandmarkSize, CV_32F, out[3].ptr<float>());
    cv::warpAffine(crop32, r.mask, toCrop, rgb.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, 0);
  }
  return r;
}

PoseTracker::PoseTracker(const BlazePoseFiles& files, const PoseTrackerOptions& options)
    : detector_(files.detector), landmarker_(files.landmarks), options_(options) {
  reset();
}

void PoseTracker::reset() {
  next_.reset();
  filters_.clear();
  for (int i = 0; i < kBlazePoseLandmarks; ++i) {
    for (int k = 0; k < 3; ++k) filters_.emplace_back(options_.imageFilter);
    for (int k = 0; k < 3; ++k) filters_.emplace_back(options_.worldFilter);
  }
}

PoseLandmarks PoseTracker::process(const cv::Mat& rgb, double seconds) {
  PoseLandmarks l;
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (!next_) {
      const auto d = detector_.detect(rgb, options_.minDetectionScore);
      ++detections_;
      if (!d) break;
      next_ = d->region();
      for (auto& f : filters_) f.reset();  // a new person, or the same one found anew
    }
    l = landmarker_.run(rgb, *next_, options_.mask);
    if (l.poseFlag >= options_.minPoseFlag) break;
    // Lost where we looked: detect again in this same frame, once.
    l.found = false;
    next_.reset();
  }
  if (!l.found || l.poseFlag < options_.minPoseFlag) {
    next_.reset();
    PoseLandmarks none;
    none.poseFlag = l.poseFlag;
    return none;
  }
  next_ = regionFromLandmarks(l);  // from the raw landmarks: the filters must not steer the crop
  if (options_.smoothing) {
    const double scale = l.region.size;
    for (int i = 0; i < kBlazePoseLandmarks; ++i)
      for (int k = 0; k < 3; ++k) {
        l.image[i][k] = filters_[6 * i + k].filter(l.image[i][k], seconds, scale);
        l.world[i][k] = filters_[6 * i + 3 + k].filter(l.world[i][k], seconds);
      }
  }
  return l;
}

}  // namespace at
