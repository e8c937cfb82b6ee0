#include "target/patch_inpaint.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <stdexcept>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

namespace at {

namespace {

constexpr int kChannels = 5;  // L, a, b, and the grey gradients along x and y

struct Level {
  cv::Mat lab;      // CV_32FC3
  cv::Mat hole;     // CV_8U, 255 in the hole
  cv::Mat source;   // CV_8U, 255 where a patch centred there lies wholly outside the hole
};

// Colour and gradient features a pixel, interleaved, for the patch distance.
cv::Mat features(const cv::Mat& lab, double gradientWeight) {
  std::vector<cv::Mat> c;
  cv::split(lab, c);
  cv::Mat gx, gy;
  cv::Sobel(c[0], gx, CV_32F, 1, 0, 3, gradientWeight / 4);
  cv::Sobel(c[0], gy, CV_32F, 0, 1, 3, gradientWeight / 4);
  cv::Mat f;
  cv::merge(std::vector<cv::Mat>{c[0], c[1], c[2], gx, gy}, f);
  return f;
}

class Completion {
 public:
  Completion(Level& level, const PatchInpaintOptions& o, std::mt19937_64& random)
      : L_(level), o_(o), r_(o.patch / 2), random_(random) {
    const cv::Mat& h = L_.hole;
    cv::Mat grown;
    cv::dilate(h, grown, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(o.patch, o.patch)));
    for (int y = r_; y < h.rows - r_; ++y)
      for (int x = r_; x < h.cols - r_; ++x) {
        if (grown.at<uchar>(y, x)) targets_.emplace_back(x, y);
        if (L_.source.at<uchar>(y, x)) sources_.emplace_back(x, y);
      }
    nnf_.assign(targets_.size(), cv::Point(-1, -1));
    cost_.assign(targets_.size(), std::numeric_limits<float>::max());
    index_ = cv::Mat(h.size(), CV_32S, cv::Scalar(-1));
    for (size_t i = 0; i < targets_.size(); ++i) index_.at<int>(targets_[i]) = static_cast<int>(i);
  }

  bool possible() const { return !sources_.empty() && !targets_.empty(); }

  // The coarser level's matches, doubled, as a start; a random source where there is none.
  void start(const Completion* coarser) {
    std::uniform_int_distribution<size_t> any(0, sources_.size() - 1);
    for (size_t i = 0; i < targets_.size(); ++i) {
      cv::Point s(-1, -1);
      if (coarser) {
        const cv::Point t = targets_[i], c(t.x / 2, t.y / 2);
        if (c.y < coarser->index_.rows && c.x < coarser->index_.cols) {
          const int k = coarser->index_.at<int>(c);
          if (k >= 0 && coarser->nnf_[k].x >= 0) s = coarser->nnf_[k] * 2 + (t - c * 2);
        }
      }
      if (!isSource(s)) s = sources_[any(random_)];
      nnf_[i] = s;
    }
  }

  void run(int rounds) {
    for (int round = 0; round < rounds; ++round) {
      features_ = features(L_.lab, o_.gradientWeight);
      for (size_t i = 0; i < targets_.size(); ++i) cost_[i] = distance(targets_[i], nnf_[i], std::numeric_limits<float>::max());
      for (int pass = 0; pass < o_.searchIterations; ++pass) search(pass % 2 == 1);
      vote();
    }
  }

 private:
  bool isSource(cv::Point s) const {
    return s.x >= r_ && s.y >= r_ && s.x < L_.source.cols - r_ && s.y < L_.source.rows - r_ && L_.source.at<uchar>(s);
  }

  // The squared feature distance between the patches at t and s; stops once past `bound`.
  float distance(cv::Point t, cv::Point s, float bound) const {
    float sum = 0;
    for (int dy = -r_; dy <= r_; ++dy) {
      const float* a = features_.ptr<float>(t.y + dy) + (t.x - r_) * kChannels;
      const float* b = features_.ptr<float>(s.y + dy) + (s.x - r_) * kChannels;
      for (int k = 0; k < o_.patch * kChannels; ++k) {
        const float d = a[k] - b[k];
        sum += d * d;
      }
      if (sum >= bound) return sum;
    }
    return sum;
  }

  void tryMatch(size_t i, cv::Point s) {
    if (!isSource(s) || s == nnf_[i]) return;
    const float d = distance(targets_[i], s, cost_[i]);
    if (d < cost_[i]) cost_[i] = d, nnf_[i] = s;
  }

  // One PatchMatch pass: a neighbour's match moved by one pixel, then a random search around the
  // current match at halving radii.
  void search(bool backwards) {
    const int step = backwards ? 1 : -1;
    const int n = static_cast<int>(targets_.size());
    const int maxRadius = std::max(L_.lab.cols, L_.lab.rows);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    for (int j = 0; j < n; ++j) {
      const size_t i = backwards ? n - 1 - j : j;
      const cv::Point t = targets_[i];
      for (const cv::Point d : {cv::Point(step, 0), cv::Point(0, step)}) {
        const cv::Point u = t + d;
        if (u.x < 0 || u.y < 0 || u.x >= index_.cols || u.y >= index_.rows) continue;
        const int k = index_.at<int>(u);
        if (k >= 0) tryMatch(i, nnf_[k] - d);
      }
      for (int radius = maxRadius; radius >= 1; radius /= 2) {
        const cv::Point s = nnf_[i] + cv::Point(static_cast<int>(std::lround(unit(random_) * radius)),
                                                static_cast<int>(std::lround(unit(random_) * radius)));
        tryMatch(i, s);
      }
    }
  }

  // Each hole pixel: the mean of what the patches covering it bring from their matches, a patch
  // weighing the more the better it matched.
  void vote() {
    std::vector<float> sorted(cost_);
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() * 3 / 4, sorted.end());
    const double sigma2 = std::max(1e-3, static_cast<double>(sorted[sorted.size() * 3 / 4]));
    cv::Mat sum(L_.lab.size(), CV_32FC3, cv::Scalar::all(0)), weight(L_.lab.size(), CV_32F, cv::Scalar(0));
    for (size_t i = 0; i < targets_.size(); ++i) {
      const float w = static_cast<float>(std::exp(-cost_[i] / (2 * sigma2)) + 1e-6);
      const cv::Point t = targets_[i], s = nnf_[i];
      for (int dy = -r_; dy <= r_; ++dy)
        for (int dx = -r_; dx <= r_; ++dx) {
          if (!L_.hole.at<uchar>(t.y + dy, t.x + dx)) continue;
          sum.at<cv::Vec3f>(t.y + dy, t.x + dx) += w * L_.lab.at<cv::Vec3f>(s.y + dy, s.x + dx);
          weight.at<float>(t.y + dy, t.x + dx) += w;
        }
    }
    for (int y = 0; y < L_.hole.rows; ++y)
      for (int x = 0; x < L_.hole.cols; ++x)
        if (L_.hole.at<uchar>(y, x) && weight.at<float>(y, x) > 0)
          L_.lab.at<cv::Vec3f>(y, x) = sum.at<cv::Vec3f>(y, x) / weight.at<float>(y, x);
  }

  Level& L_;
  const PatchInpaintOptions& o_;
  const int r_;
  std::mt19937_64& random_;
  std::vector<cv::Point> targets_, sources_, nnf_;
  std::vector<float> cost_;
  cv::Mat index_, features_;
};

// CIE Lab with L stretched to 0..255, so that lightness weighs as much as a and b's spread.
cv::Mat toLab(const cv::Mat& rgb) {
  cv::Mat lab;
  rgb.convertTo(lab, CV_32FC3, 1.0 / 255);
  cv::cvtColor(lab, lab, cv::COLOR_RGB2Lab);
  cv::multiply(lab, cv::Scalar(2.55, 1, 1), lab);
  return lab;
}

cv::Mat fromLab(const cv::Mat& lab) {
  cv::Mat rgb;
  cv::multiply(lab, cv::Scalar(1 / 2.55, 1, 1), rgb);
  cv::cvtColor(rgb, rgb, cv::COLOR_Lab2RGB);
  rgb.convertTo(rgb, CV_8UC3, 255);
  return rgb;
}

Level makeLevel(const cv::Mat& lab, const cv::Mat& hole, int patch) {
  Level l;
  l.lab = lab;
  l.hole = hole;
  cv::dilate(hole, l.source, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(patch, patch)));
  l.source = l.source == 0;
  return l;
}

}  // namespace

cv::Mat patchInpaint(const cv::Mat& rgb, const cv::Mat& holeIn, const PatchInpaintOptions& o) {
  if (rgb.type() != CV_8UC3 || holeIn.type() != CV_8U || rgb.size() != holeIn.size())
    throw std::invalid_argument("patchInpaint: an 8-bit RGB image and an 8-bit hole of its size");
  if (o.patch < 3 || o.patch % 2 == 0 || o.coarsest < 8) throw std::invalid_argument("patchInpaint: an odd patch of 3 or more");
  const cv::Mat hole = holeIn > 0;
  const cv::Rect box = cv::boundingRect(hole);
  if (box.empty()) return rgb.clone();
  // The pyramid: halved until the hole's larger side is about `coarsest` pixels; a coarse pixel
  // is in the hole when any of its fine ones is.
  std::vector<cv::Mat> labs{toLab(rgb)}, holes{hole};
  for (int side = std::max(box.width, box.height); side > o.coarsest && labs.back().cols > 4 * o.patch &&
                                                  labs.back().rows > 4 * o.patch;
       side /= 2) {
    cv::Mat l, h;
    cv::resize(labs.back(), l, cv::Size((labs.back().cols + 1) / 2, (labs.back().rows + 1) / 2), 0, 0, cv::INTER_AREA);
    cv::resize(holes.back(), h, l.size(), 0, 0, cv::INTER_AREA);
    labs.push_back(l), holes.push_back(h > 0);
  }
  // The coarsest hole filled by diffusion to start from.
  {
    cv::Mat coarse, filled;
    cv::resize(rgb, coarse, labs.back().size(), 0, 0, cv::INTER_AREA);
    cv::inpaint(coarse, holes.back(), filled, 3, cv::INPAINT_TELEA);
    toLab(filled).copyTo(labs.back(), holes.back());
  }
  std::mt19937_64 random(o.seed);
  std::vector<Level> levels;
  for (size_t k = 0; k < labs.size(); ++k) levels.push_back(makeLevel(labs[k], holes[k], o.patch));
  std::unique_ptr<Completion> coarser;
  bool any = false;
  for (int k = static_cast<int>(levels.size()) - 1; k >= 0; --k) {
    auto here = std::make_unique<Completion>(levels[k], o, random);
    if (!here->possible()) break;
    if (coarser) {
      // The finer level starts from the coarser one's picture, upsampled into the hole.
      cv::Mat up;
      cv::resize(levels[k + 1].lab, up, levels[k].lab.size(), 0, 0, cv::INTER_LINEAR);
      up.copyTo(levels[k].lab, levels[k].hole);
    }
    here->start(coarser.get());
    const int depth = static_cast<int>(levels.size()) - 1 - k;
    here->run(std::max(2, o.emIterations - depth));
    coarser = std::move(here);
    any = true;
  }
  if (!any || !coarser) {
    cv::Mat out;
    cv::inpaint(rgb, hole, out, 3, cv::INPAINT_TELEA);
    return out;
  }
  cv::Mat out = rgb.clone();
  fromLab(levels[0].lab).copyTo(out, hole);
  return out;
}

}  // namespace at
