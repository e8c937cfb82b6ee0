// The evaluation measures: SSIM/PSNR agree with what they measure, the box restricts them, the
// Brenner gradient ranks sharp above blurred, and the keypoint warp moves what it should.
#include <gtest/gtest.h>

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "eval/image_metrics.h"

namespace {

cv::Mat noiseImage(int w, int h, int seed) {
  cv::Mat m(h, w, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(m, m, cv::Size(5, 5), 1.5);
  return m;
}

TEST(Eval, IdenticalFramesScorePerfectly) {
  const cv::Mat a = noiseImage(120, 90, 1);
  const at::FrameScores s = at::compareFrames(a, a);
  EXPECT_NEAR(s.ssim, 1.0, 1e-9);
  EXPECT_EQ(s.psnr, 100.0);
}

TEST(Eval, PsnrFollowsTheMeanSquaredError) {
  const cv::Mat a(64, 64, CV_8UC3, cv::Scalar(100, 100, 100));
  const cv::Mat b(64, 64, CV_8UC3, cv::Scalar(110, 110, 110));  // MSE 100 on every channel
  EXPECT_NEAR(at::compareFrames(a, b).psnr, 10 * std::log10(255.0 * 255.0 / 100.0), 1e-6);
}

TEST(Eval, MoreNoiseScoresLower) {
  const cv::Mat a = noiseImage(160, 120, 2);
  cv::Mat little = a.clone(), much = a.clone(), n(a.size(), CV_16SC3);
  cv::RNG rng(3);
  rng.fill(n, cv::RNG::NORMAL, 0, 5);
  cv::add(a, n, little, cv::noArray(), CV_8UC3);
  rng.fill(n, cv::RNG::NORMAL, 0, 30);
  cv::add(a, n, much, cv::noArray(), CV_8UC3);
  const at::FrameScores sl = at::compareFrames(a, little), sm = at::compareFrames(a, much);
  EXPECT_GT(sl.ssim, sm.ssim);
  EXPECT_GT(sl.psnr, sm.psnr + 10);
  EXPECT_LT(sm.ssim, 0.9);
}

TEST(Eval, TheBoxLimitsTheComparison) {
  const cv::Mat a = noiseImage(200, 200, 4);
  cv::Mat b = a.clone();
  b(cv::Rect(0, 0, 80, 80)).setTo(cv::Scalar(0, 0, 0));  // damage outside the box only
  const cv::Rect box(100, 100, 90, 90);
  EXPECT_EQ(at::compareFrames(a, b, box).psnr, 100.0);
  EXPECT_LT(at::compareFrames(a, b).psnr, 30.0);
  EXPECT_THROW(at::compareFrames(a, b, cv::Rect(0, 0, 5, 5)), std::invalid_argument);
  EXPECT_THROW(at::compareFrames(a, b(cv::Rect(0, 0, 100, 100)).clone()), std::invalid_argument);
}

TEST(Eval, TheMaskedProtocolJudgesThePersonNotTheRoom) {
  const cv::Mat real = noiseImage(160, 200, 6);
  cv::Mat mask = cv::Mat::zeros(real.size(), CV_8U);
  cv::ellipse(mask, cv::Point(80, 100), cv::Size(30, 70), 0, 0, 360, cv::Scalar(255), cv::FILLED);
  const cv::Rect box(40, 20, 80, 160);
  // The same person over another room: perfect masked, far off in the box.
  cv::Mat elsewhere = noiseImage(160, 200, 7);
  real.copyTo(elsewhere, mask);
  const at::FrameScores same = at::compareMasked(real, mask, elsewhere, mask, box);
  EXPECT_EQ(same.psnr, 100.0);
  EXPECT_NEAR(same.ssim, 1.0, 1e-9);
  EXPECT_LT(at::compareFrames(real, elsewhere, box).psnr, 30.0);
  // The body drawn 15 pixels off: the miss counts against black.
  cv::Mat shifted = cv::Mat::zeros(real.size(), CV_8U), moved = real.clone();
  cv::ellipse(shifted, cv::Point(95, 100), cv::Size(30, 70), 0, 0, 360, cv::Scalar(255), cv::FILLED);
  const at::FrameScores off = at::compareMasked(real, mask, moved, shifted, box);
  EXPECT_LT(off.psnr, 20.0);
  EXPECT_LT(off.ssim, same.ssim - 0.1);
  // Outside the masks nothing is seen: black in both.
  const cv::Mat masked = at::blackOutside(real, mask);
  EXPECT_EQ(cv::countNonZero(masked.reshape(1) != 0) > 0, true);
  EXPECT_EQ(masked.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
  EXPECT_THROW(at::blackOutside(real, mask(cv::Rect(0, 0, 10, 10))), std::invalid_argument);
}

TEST(Eval, BrennerRanksSharpAboveBlurred) {
  const cv::Mat sharp = noiseImage(128, 128, 5);
  cv::Mat blurred;
  cv::GaussianBlur(sharp, blurred, cv::Size(9, 9), 3);
  EXPECT_GT(at::brennerGradient(sharp), 3 * at::brennerGradient(blurred));
  // Only pairs inside the mask count: a flat masked region scores 0 whatever lies outside.
  cv::Mat half = sharp.clone();
  half(cv::Rect(0, 0, 64, 128)).setTo(cv::Scalar(50, 50, 50));
  cv::Mat mask = cv::Mat::zeros(128, 128, CV_8U);
  mask(cv::Rect(0, 0, 64, 128)).setTo(255);
  EXPECT_EQ(at::brennerGradient(half, mask), 0.0);
  EXPECT_GT(at::brennerGradient(half), 0.0);
}

TEST(Eval, BoxAroundPoints) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const cv::Rect r = at::boxAround({{100, 100}, {nan, 5}, {200, 300}}, cv::Size(1000, 1000), 0.1);
  EXPECT_EQ(r, cv::Rect(cv::Point(80, 80), cv::Point(220, 320)));
  EXPECT_EQ(at::boxAround({{50, 50}, {900, 990}}, cv::Size(400, 400), 0.5), cv::Rect(0, 0, 400, 400));
  EXPECT_TRUE(at::boxAround({{nan, nan}}, cv::Size(10, 10)).empty());
}

// A person-like mask: head, trunk, two legs.
cv::Mat figure(cv::Size size, cv::Point at) {
  cv::Mat m = cv::Mat::zeros(size, CV_8UC1);
  cv::circle(m, at + cv::Point(0, -170), 30, 255, -1);
  cv::rectangle(m, cv::Rect(at.x - 50, at.y - 140, 100, 150), 255, -1);
  cv::rectangle(m, cv::Rect(at.x - 45, at.y + 10, 35, 180), 255, -1);
  cv::rectangle(m, cv::Rect(at.x + 10, at.y + 10, 35, 180), 255, -1);
  return m;
}

TEST(Eval, TheShiftThatRegistersARenderedBodyOnThePersonIsFound) {
  const cv::Size size(540, 960);
  const cv::Mat person = figure(size, {270, 480});
  // The same body rendered 13 px right and 7 px up of him, an arm more and a little wider: the
  // shape differs, the shift is still the one that undoes the offset.
  cv::Mat rendered = figure(size, {283, 473});
  cv::rectangle(rendered, cv::Rect(283 + 50, 473 - 130, 90, 22), 255, -1);
  cv::dilate(rendered, rendered, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
  const at::MaskShift s = at::bestMaskShift(rendered, person, 40);
  EXPECT_NEAR(s.shift.x, -13, 1);
  EXPECT_NEAR(s.shift.y, 7, 1);
  EXPECT_LT(s.iouBefore, 0.8);
  EXPECT_GT(s.iouAfter, s.iouBefore + 0.1);
  // Beyond the range the search stops at its edge; an empty mask asks for no shift.
  EXPECT_EQ(at::bestMaskShift(rendered, person, 6).shift.x, -6);
  const at::MaskShift none = at::bestMaskShift(cv::Mat::zeros(size, CV_8UC1), person, 40);
  EXPECT_EQ(none.shift, cv::Point(0, 0));
  // A body that lies on the person already stays.
  EXPECT_EQ(at::bestMaskShift(person, person, 40).shift, cv::Point(0, 0));
  EXPECT_THROW(at::bestMaskShift(person, cv::Mat::zeros(10, 10, CV_8UC1), 4), std::invalid_argument);
}

TEST(Eval, PiecewiseWarpMovesTheBodyAndKeepsTheRoom) {
  // A bright square around the keypoints; the keypoints move 20 px right.
  cv::Mat image(300, 300, CV_8UC3, cv::Scalar(20, 20, 20));
  image(cv::Rect(120, 120, 40, 40)).setTo(cv::Scalar(250, 250, 250));
  image(cv::Rect(10, 280, 10, 10)).setTo(cv::Scalar(0, 0, 255));  // a mark in a corner of the room
  const std::vector<cv::Point2f> from = {{110, 110}, {170, 110}, {170, 170}, {110, 170}, {140, 140}};
  std::vector<cv::Point2f> to = from;
  for (auto& p : to) p.x += 20;
  const cv::Mat out = at::piecewiseAffineWarp(image, from, to);
  EXPECT_EQ(out.at<cv::Vec3b>(140, 160), cv::Vec3b(250, 250, 250));  // the square's middle moved
  EXPECT_EQ(out.at<cv::Vec3b>(140, 125), cv::Vec3b(20, 20, 20));    // its old left edge is dark now
  EXPECT_EQ(out.at<cv::Vec3b>(285, 15), cv::Vec3b(0, 0, 255));      // the room stayed
  // Identity keypoints give the image back.
  EXPECT_EQ(cv::norm(at::piecewiseAffineWarp(image, from, from), image, cv::NORM_INF), 0.0);
}

}  // namespace

TEST(Eval, TheComparerAgreesWithTheOneShotComparison) {
  const cv::Mat real = noiseImage(150, 110, 7), other = noiseImage(150, 110, 8);
  const cv::Rect box(20, 30, 60, 50);
  for (const cv::Rect& r : {cv::Rect(), box}) {
    const at::FrameComparer c(real, r);
    const at::FrameScores a = c.compare(other), b = at::compareFrames(real, other, r);
    EXPECT_NEAR(a.ssim, b.ssim, 1e-9);
    EXPECT_NEAR(a.psnr, b.psnr, 1e-9);
    EXPECT_EQ(c.compare(real).psnr, 100.0);
  }
}
