#include "eval/image_metrics.h"

#include <cmath>
#include <map>
#include <stdexcept>

#include <opencv2/imgproc.hpp>
#include <opencv2/quality.hpp>

#include "texture/uv_texture.h"

namespace at {

namespace {
cv::Rect clippedBox(const cv::Mat& a, const cv::Rect& box) {
  const cv::Rect r = box.empty() ? cv::Rect(0, 0, a.cols, a.rows) : (box & cv::Rect(0, 0, a.cols, a.rows));
  if (r.width < 11 || r.height < 11) throw std::invalid_argument("compareFrames: the box is smaller than SSIM's window");
  return r;
}

FrameScores scores(const cv::Scalar& ssim, const cv::Scalar& mse, int channels) {
  FrameScores s;
  double meanMse = 0;
  for (int c = 0; c < channels; ++c) {
    s.ssim += ssim[c] / channels;
    meanMse += mse[c] / channels;
  }
  // PSNR of the mean squared error over all channels, as the paper's tables (and skimage) do.
  s.psnr = meanMse <= 1e-10 ? 100.0 : std::min(100.0, 10.0 * std::log10(255.0 * 255.0 / meanMse));
  return s;
}
}  // namespace

FrameScores compareFrames(const cv::Mat& a, const cv::Mat& b, const cv::Rect& box) {
  if (a.size() != b.size() || a.type() != b.type()) throw std::invalid_argument("compareFrames: images differ in size or type");
  const cv::Rect r = clippedBox(a, box);
  const cv::Mat ra = a(r), rb = b(r);
  return scores(cv::quality::QualitySSIM::compute(ra, rb, cv::noArray()), cv::quality::QualityMSE::compute(ra, rb, cv::noArray()),
                a.channels());
}

cv::Mat blackOutside(const cv::Mat& image, const cv::Mat& mask) {
  if (mask.size() != image.size() || mask.type() != CV_8U)
    throw std::invalid_argument("blackOutside: the mask is not an 8-bit image of the image's size");
  cv::Mat out = cv::Mat::zeros(image.size(), image.type());
  image.copyTo(out, mask);
  return out;
}

FrameScores compareMasked(const cv::Mat& real, const cv::Mat& realMask, const cv::Mat& candidate,
                          const cv::Mat& candidateMask, const cv::Rect& box) {
  return compareFrames(blackOutside(real, realMask), blackOutside(candidate, candidateMask), box);
}

FrameComparer::FrameComparer(const cv::Mat& real, const cv::Rect& box) : real_(real), box_(clippedBox(real, box)) {
  ssim_ = cv::quality::QualitySSIM::create(real_(box_));
}

FrameScores FrameComparer::compare(const cv::Mat& candidate) const {
  if (candidate.size() != real_.size() || candidate.type() != real_.type())
    throw std::invalid_argument("compareFrames: images differ in size or type");
  const cv::Mat c = candidate(box_);
  return scores(ssim_->compute(c), cv::quality::QualityMSE::compute(real_(box_), c, cv::noArray()), real_.channels());
}

double brennerGradient(const cv::Mat& image, const cv::Mat& mask) {
  cv::Mat grey;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_RGB2GRAY);
  else grey = image;
  cv::Mat g;
  grey.convertTo(g, CV_32F);
  double sum = 0;
  long count = 0;
  for (int y = 0; y < g.rows; ++y) {
    const float* row = g.ptr<float>(y);
    const uchar* m = mask.empty() ? nullptr : mask.ptr<uchar>(y);
    for (int x = 0; x + 2 < g.cols; ++x) {
      if (m && (!m[x] || !m[x + 2])) continue;
      const double d = row[x + 2] - row[x];
      sum += d * d;
      ++count;
    }
  }
  return count ? sum / count : 0.0;
}

double textureBrenner(const cv::Mat& texture, const UvTexelMap& map) {
  if (texture.rows != map.size || texture.cols != map.size) throw std::invalid_argument("textureBrenner: the texel map's size differs");
  cv::Mat body;
  cv::erode(map.bodyMask(), body, cv::Mat());
  return brennerGradient(texture, body);
}

cv::Rect boxAround(const std::vector<cv::Point2f>& points, cv::Size size, double margin) {
  float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
  for (const auto& p : points) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) continue;
    x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
  }
  if (x0 > x1) return {};
  const float grow = static_cast<float>(margin * (y1 - y0));
  const cv::Rect r(cv::Point(cvFloor(x0 - grow), cvFloor(y0 - grow)), cv::Point(cvCeil(x1 + grow), cvCeil(y1 + grow)));
  return r & cv::Rect(0, 0, size.width, size.height);
}

cv::Mat piecewiseAffineWarp(const cv::Mat& image, const std::vector<cv::Point2f>& from, const std::vector<cv::Point2f>& to) {
  if (from.size() != to.size()) throw std::invalid_argument("piecewiseAffineWarp: point lists differ in length");
  const float w = static_cast<float>(image.cols), h = static_cast<float>(image.rows);
  std::vector<cv::Point2f> src, dst;
  auto finite = [](const cv::Point2f& p) { return std::isfinite(p.x) && std::isfinite(p.y); };
  // The frame's border stays where it is, so the background away from the person does not move.
  for (const cv::Point2f p : {cv::Point2f(0, 0), cv::Point2f(w / 2, 0), cv::Point2f(w - 1, 0), cv::Point2f(w - 1, h / 2),
                              cv::Point2f(w - 1, h - 1), cv::Point2f(w / 2, h - 1), cv::Point2f(0, h - 1), cv::Point2f(0, h / 2)}) {
    src.push_back(p);
    dst.push_back(p);
  }
  // And so does a grid of points away from the person (outside both poses' box, grown), which
  // keeps the warp to the person instead of shearing the room with triangles reaching the border.
  std::vector<cv::Point2f> both(from);
  both.insert(both.end(), to.begin(), to.end());
  const cv::Rect person = boxAround(both, image.size(), 0.3);
  const float step = std::max(w, h) / 12.0f;
  for (float y = step / 2; y < h; y += step)
    for (float x = step / 2; x < w; x += step)
      if (!person.contains(cv::Point(cvRound(x), cvRound(y)))) {
        src.emplace_back(x, y);
        dst.emplace_back(x, y);
      }
  const cv::Rect2f inside(1, 1, w - 3, h - 3);
  for (size_t i = 0; i < from.size(); ++i)
    if (finite(from[i]) && finite(to[i]) && inside.contains(from[i])) {
      src.push_back(from[i]);
      dst.push_back(to[i]);
    }
  cv::Subdiv2D subdiv(cv::Rect(-1, -1, image.cols + 2, image.rows + 2));
  std::map<std::pair<float, float>, int> index;  // a vertex's coordinates -> our point
  for (size_t i = 0; i < src.size(); ++i) {
    const auto key = std::make_pair(src[i].x, src[i].y);
    if (index.count(key)) continue;
    subdiv.insert(src[i]);
    index[key] = static_cast<int>(i);
  }
  std::vector<cv::Vec6f> triangles;
  subdiv.getTriangleList(triangles);
  cv::Mat out = image.clone();
  const cv::Rect frame(0, 0, image.cols, image.rows);
  for (const cv::Vec6f& t : triangles) {
    int id[3];
    bool ours = true;
    for (int k = 0; k < 3 && ours; ++k) {
      auto it = index.find({t[2 * k], t[2 * k + 1]});
      ours = it != index.end();
      if (ours) id[k] = it->second;
    }
    if (!ours) continue;  // a triangle on Subdiv2D's outer virtual vertices
    const cv::Point2f s[3] = {src[id[0]], src[id[1]], src[id[2]]};
    const cv::Point2f d[3] = {dst[id[0]], dst[id[1]], dst[id[2]]};
    const cv::Rect r = cv::boundingRect(std::vector<cv::Point2f>(d, d + 3)) & frame;
    if (r.empty()) continue;
    const double area = (d[1] - d[0]).cross(d[2] - d[0]);
    if (std::abs(area) < 1e-3) continue;
    cv::Mat m = cv::getAffineTransform(s, d);
    m.at<double>(0, 2) -= r.x;
    m.at<double>(1, 2) -= r.y;
    cv::Mat patch;
    cv::warpAffine(image, patch, m, r.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
    cv::Mat mask = cv::Mat::zeros(r.size(), CV_8U);
    std::vector<cv::Point> poly;
    for (const auto& p : d) poly.emplace_back(cvRound(p.x - r.x), cvRound(p.y - r.y));
    cv::fillConvexPoly(mask, poly, 255, cv::LINE_8);
    patch.copyTo(out(r), mask);
  }
  return out;
}

namespace {
// IoU of mask `a` moved by `d` against mask `b` (the same size; non-zero: inside).
double shiftedIou(const cv::Mat& a, const cv::Mat& b, cv::Point d) {
  const cv::Rect all(0, 0, a.cols, a.rows);
  const cv::Rect from = (all + d) & all;  // where the moved a lands inside the frame
  long both = 0;
  if (!from.empty()) both = cv::countNonZero(a(from - d) & b(from));
  const long union_ = cv::countNonZero(a(from - d)) + cv::countNonZero(b) - both;
  return union_ > 0 ? static_cast<double>(both) / union_ : 0.0;
}
}  // namespace

MaskShift bestMaskShift(const cv::Mat& moving, const cv::Mat& fixed, int maxShift) {
  if (moving.size() != fixed.size() || moving.type() != CV_8UC1 || fixed.type() != CV_8UC1)
    throw std::invalid_argument("bestMaskShift: two 8-bit masks of one size");
  MaskShift out;
  const cv::Mat a = moving > 0, b = fixed > 0;
  if (!cv::countNonZero(a) || !cv::countNonZero(b)) return out;
  // Work in the box holding both, grown by the search range, so the time follows the person.
  const cv::Rect box = (cv::boundingRect(a) | cv::boundingRect(b));
  const cv::Rect grown = cv::Rect(box.x - maxShift, box.y - maxShift, box.width + 2 * maxShift, box.height + 2 * maxShift) &
                         cv::Rect(0, 0, a.cols, a.rows);
  const cv::Mat ca = a(grown), cb = b(grown);
  out.iouBefore = shiftedIou(ca, cb, {0, 0});
  cv::Mat qa, qb;
  cv::resize(ca, qa, cv::Size(), 0.25, 0.25, cv::INTER_AREA);
  cv::resize(cb, qb, cv::Size(), 0.25, 0.25, cv::INTER_AREA);
  qa = qa > 127, qb = qb > 127;
  cv::Point coarse(0, 0);
  double best = -1;
  const int q = (maxShift + 3) / 4;
  for (int dy = -q; dy <= q; ++dy)
    for (int dx = -q; dx <= q; ++dx) {
      const double v = shiftedIou(qa, qb, {dx, dy});
      // Ties go to the smaller shift; the fine search below takes the middle of its own ties.
      if (v > best + 1e-9 || (std::abs(v - best) <= 1e-9 && std::abs(dx) + std::abs(dy) < std::abs(coarse.x) + std::abs(coarse.y)))
        best = v, coarse = {dx, dy};
    }
  // To the pixel; where several shifts tie (one mask holds the other with room), their middle.
  best = -1;
  cv::Point2d tied(0, 0);
  int ties = 0;
  for (int dy = 4 * coarse.y - 4; dy <= 4 * coarse.y + 4; ++dy)
    for (int dx = 4 * coarse.x - 4; dx <= 4 * coarse.x + 4; ++dx) {
      if (std::abs(dx) > maxShift || std::abs(dy) > maxShift) continue;
      const double v = shiftedIou(ca, cb, {dx, dy});
      if (v > best + 1e-9) best = v, tied = {0, 0}, ties = 0;
      if (v >= best - 1e-9) tied += cv::Point2d(dx, dy), ++ties;
    }
  out.shift = {static_cast<int>(std::lround(tied.x / ties)), static_cast<int>(std::lround(tied.y / ties))};
  out.iouAfter = shiftedIou(ca, cb, out.shift);
  return out;
}

cv::Mat scaledBox(const cv::Mat& image, const cv::Rect& box, int height) {
  const cv::Rect b = box & cv::Rect(0, 0, image.cols, image.rows);
  if (b.empty() || height < 8) throw std::invalid_argument("scaledBox: an empty box or a height under 8");
  const int width = std::max(8, static_cast<int>(std::lround(static_cast<double>(b.width) * height / b.height)));
  cv::Mat out;
  cv::resize(image(b), out, cv::Size(width, height), 0, 0, height < b.height ? cv::INTER_AREA : cv::INTER_LINEAR);
  return out;
}

}  // namespace at
