#include "perception/monocular_trajectory.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>

namespace at {

namespace {
// BlazePose landmark indices.
constexpr int kLeftShoulder = 11, kRightShoulder = 12, kLeftAnkle = 27, kRightAnkle = 28;
constexpr std::array<std::array<int, 2>, 2> kSoles = {{{29, 31}, {30, 32}}};  // heel, foot index; left, right
}  // namespace

Eigen::Matrix3d intrinsicsFromDiagonalFov(int width, int height, double degrees) {
  if (width <= 0 || height <= 0) throw std::invalid_argument("an image of no size has no field of view");
  if (!(degrees >= 10 && degrees <= 170))
    throw std::invalid_argument("a diagonal field of view of " + std::to_string(degrees) + " degrees is outside 10..170");
  const double diagonal = std::hypot(width, height);
  const double f = diagonal / 2 / std::tan(degrees * M_PI / 360);
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = K(1, 1) = f;
  K(0, 2) = (width - 1) / 2.0;
  K(1, 2) = (height - 1) / 2.0;
  return K;
}

PlacedLandmarks placeInCamera(const PoseLandmarks& pose, const Eigen::Matrix3d& K, double minVisibility) {
  PlacedLandmarks out;
  if (!pose.found) return out;
  const Eigen::Matrix3d Kinv = K.inverse();
  // The model saw a crop as if its camera looked straight at the person: its landmarks are in
  // that view's axes, which the ray through the crop's centre turns into the camera's.
  const Eigen::Vector3d ray = (Kinv * Eigen::Vector3d(pose.region.centre.x(), pose.region.centre.y(), 1)).normalized();
  const Eigen::Matrix3d turn = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), ray).toRotationMatrix();
  std::array<Eigen::Vector3d, kBlazePoseLandmarks> body;
  std::vector<int> used;
  std::vector<Eigen::Vector2d> seen;  // normalised image coordinates
  std::vector<double> weight;
  for (int i = 0; i < kBlazePoseLandmarks; ++i) {
    body[i] = turn * pose.world[i];
    const double v = std::min(pose.visibility[i], pose.presence[i]);
    if (!(v >= minVisibility) || !pose.image[i].allFinite() || !body[i].allFinite()) continue;
    used.push_back(i);
    const Eigen::Vector3d n = Kinv * Eigen::Vector3d(pose.image[i].x(), pose.image[i].y(), 1);
    seen.emplace_back(n.x() / n.z(), n.y() / n.z());
    weight.push_back(v);
  }
  if (used.size() < 6) return out;
  // x (Z + tz) = X + tx  ->  tx - x tz = x Z - X (and the same for y): linear in t. Huber weights
  // on the reprojection error keep a misplaced hand or foot from dragging the body.
  const double f = K(0, 0), huber = std::max(2.0, 0.02 * pose.region.size);
  std::vector<double> robust(used.size(), 1.0);
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  std::vector<double> errors(used.size(), 0.0);
  for (int iteration = 0; iteration < 6; ++iteration) {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < used.size(); ++k) {
      const Eigen::Vector3d& P = body[used[k]];
      const double w = weight[k] * robust[k];
      const Eigen::Vector3d rx(1, 0, -seen[k].x()), ry(0, 1, -seen[k].y());
      A += w * (rx * rx.transpose() + ry * ry.transpose());
      b += w * (rx * (seen[k].x() * P.z() - P.x()) + ry * (seen[k].y() * P.z() - P.y()));
    }
    const Eigen::FullPivLU<Eigen::Matrix3d> lu(A);
    if (!lu.isInvertible()) return out;
    t = lu.solve(b);
    if (!(t.z() > 0.1) || !t.allFinite()) return out;
    for (std::size_t k = 0; k < used.size(); ++k) {
      const Eigen::Vector3d P = body[used[k]] + t;
      const Eigen::Vector2d projected(P.x() / P.z(), P.y() / P.z());
      errors[k] = P.z() > 0 ? f * (projected - seen[k]).norm() : 1e9;
      robust[k] = errors[k] <= huber ? 1.0 : huber / errors[k];
    }
  }
  double sum = 0, weights = 0;
  for (std::size_t k = 0; k < used.size(); ++k) {
    sum += weight[k] * errors[k] * errors[k];
    weights += weight[k];
  }
  out.found = true;
  out.root = t;
  for (int i = 0; i < kBlazePoseLandmarks; ++i) out.joints[i] = body[i] + t;
  out.rmsPixels = std::sqrt(sum / weights);
  out.used = static_cast<int>(used.size());
  return out;
}

Eigen::Vector3d RayDepthFilter::update(const Eigen::Vector3d& measured, double seconds) {
  const double depth = std::max(0.1, measured.norm());
  const Eigen::Vector3d along = measured / depth;
  const double across = settings_.acrossRay * depth, alongSigma = settings_.alongRay * depth;
  const Eigen::Matrix3d R = across * across * (Eigen::Matrix3d::Identity() - along * along.transpose()) +
                            alongSigma * alongSigma * along * along.transpose();
  const double dt = seconds - time_;
  if (!initialised_ || dt < 0 || dt > settings_.forgetSeconds) {
    x_ << measured, Eigen::Vector3d::Zero();
    P_.setZero();
    P_.topLeftCorner<3, 3>() = R;
    P_.bottomRightCorner<3, 3>() = Eigen::Matrix3d::Identity();  // (1 m/s)^2: a person may be moving
    initialised_ = true;
    time_ = seconds;
    return measured;
  }
  time_ = seconds;
  Eigen::Matrix<double, 6, 6> F = Eigen::Matrix<double, 6, 6>::Identity();
  F.topRightCorner<3, 3>() = dt * Eigen::Matrix3d::Identity();
  const double q = settings_.acceleration * settings_.acceleration;
  Eigen::Matrix<double, 6, 6> Q;
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  Q << q * dt * dt * dt * dt / 4 * I, q * dt * dt * dt / 2 * I, q * dt * dt * dt / 2 * I, q * dt * dt * I;
  x_ = F * x_;
  P_ = F * P_ * F.transpose() + Q;
  const Eigen::Matrix3d S = P_.topLeftCorner<3, 3>() + R;
  const Eigen::Matrix<double, 6, 3> gain = P_.leftCols<3>() * S.inverse();
  x_ += gain * (measured - x_.head<3>());
  P_ = (Eigen::Matrix<double, 6, 6>::Identity() - gain * (Eigen::Matrix<double, 6, 6>::Identity().topRows<3>())) * P_;
  return x_.head<3>();
}

Camera FloorPlane::cameraOver(int width, int height, const Eigen::Matrix3d& K) const {
  Eigen::Vector3d right = Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitX().dot(up) * up;
  if (right.norm() < 1e-6) right = Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitZ().dot(up) * up;
  right.normalize();
  Eigen::Matrix3d A;  // rows: the world's axes in the camera's frame (world = A p + (0, h, 0))
  A.row(0) = right.transpose();
  A.row(1) = up.transpose();
  A.row(2) = right.cross(up).transpose();
  Camera c;
  c.width = width;
  c.height = height;
  c.K = K;
  c.R = A.transpose();
  c.t = -c.R * Eigen::Vector3d(0, this->height, 0);
  return c;
}

double FloorPlane::pitchDegrees() const { return -std::asin(std::clamp(up.z(), -1.0, 1.0)) * 180 / M_PI; }

std::array<RestingFeet::Foot, 2> RestingFeet::update(const PlacedLandmarks& p, const Eigen::Vector3d& up, double seconds) {
  std::array<Foot, 2> feet;
  for (int side = 0; side < 2; ++side) {
    const Eigen::Vector3d& heel = p.joints[kSoles[side][0]];
    const Eigen::Vector3d& toe = p.joints[kSoles[side][1]];
    feet[side].sole = up.dot(heel) < up.dot(toe) ? heel : toe;
  }
  while (!history_.empty() && (history_.back().seconds > seconds || seconds - history_.front().seconds > 1.0))
    history_.pop_front();  // out of order (a seek) or stale
  // The oldest view at least a window ago, if the history reaches that far.
  const Seen* before = nullptr;
  for (const Seen& h : history_)
    if (seconds - h.seconds >= settings_.window) before = &h;
  const double lower = std::min(up.dot(feet[0].sole), up.dot(feet[1].sole));
  for (int side = 0; side < 2; ++side) {
    const bool low = up.dot(feet[side].sole) - lower < (history_.empty() ? 0.03 : settings_.aboveOther);
    const bool slow = history_.empty() ||
                      (before && (feet[side].sole - before->soles[side]).norm() / (seconds - before->seconds) < settings_.speed);
    feet[side].resting = low && slow;
  }
  history_.push_back({seconds, {feet[0].sole, feet[1].sole}});
  if (history_.size() > 240) history_.pop_front();
  return feet;
}

void FloorEstimator::reset() {
  floor_ = FloorPlane{};
  feet_.reset();
  upSum_.setZero();
  samples_.clear();
  below_.clear();
  started_ = false;
  contacts_ = 0;
}

const FloorPlane& FloorEstimator::update(const PlacedLandmarks& p, double seconds) {
  if (!p.found) {
    feet_.reset();
    return floor_;
  }
  // The body's up on average: ankles to shoulders, in the camera's frame (y down).
  const Eigen::Vector3d bodyUp = (p.joints[kLeftShoulder] + p.joints[kRightShoulder]) / 2 -
                                 (p.joints[kLeftAnkle] + p.joints[kRightAnkle]) / 2;
  if (bodyUp.norm() > 0.3) upSum_ += bodyUp.normalized();
  if (upSum_.norm() == 0) return floor_;
  const Eigen::Vector3d up = upSum_.normalized();
  bool added = false;
  const std::array<RestingFeet::Foot, 2> feet = feet_.update(p, up, seconds);
  const bool known = started_ && settled();
  if (started_) {
    // Both feet below the floor for half a second, resting or not, are on a lower one (a person
    // stepping down from a platform onto the ground): that level becomes the floor.
    const Eigen::Vector3d& low = floor_.up.dot(feet[0].sole) < floor_.up.dot(feet[1].sole) ? feet[0].sole : feet[1].sole;
    while (!below_.empty() && (below_.front().first > seconds || seconds - below_.front().first > 2.0)) below_.pop_front();
    if (floor_.up.dot(low) + floor_.height < -settings_.newLevelBelow) {
      below_.emplace_back(seconds, low);
      if (below_.back().first - below_.front().first >= settings_.newLevelSeconds &&
          static_cast<int>(below_.size()) >= settings_.newLevelSamples) {
        samples_.clear();
        for (const auto& b : below_) samples_.push_back(b.second);
        below_.clear();
        refit();
        return floor_;
      }
    } else {
      below_.clear();
    }
  }
  for (const RestingFeet::Foot& foot : feet) {
    if (!foot.resting) continue;
    const double above = floor_.up.dot(foot.sole) + floor_.height;
    if (known && (above > settings_.contactAbove || above < -settings_.newLevelBelow)) continue;  // on something, in the air, or below
    samples_.push_back(foot.sole);
    if (samples_.size() > settings_.maxSamples) samples_.pop_front();
    added = true;
    ++contacts_;
  }
  if (!started_ && samples_.empty()) return floor_;
  started_ = true;
  if (added) refit();  // else the floor stays: the feet are in the air, or on something
  return floor_;
}

void FloorScale::reset() {
  feet_.reset();
  ratios_.clear();
  scale_ = 1.0;
}

double FloorScale::update(const PlacedLandmarks& p, const FloorPlane& floor, double seconds) {
  if (!p.found) {
    feet_.reset();
    return scale_;
  }
  while (!ratios_.empty() && (ratios_.back().first > seconds || seconds - ratios_.front().first > window_)) ratios_.pop_front();
  // Scaling the body about the camera keeps its picture: k p is on the floor for k = h / -(up.p).
  for (const RestingFeet::Foot& foot : feet_.update(p, floor.up, seconds)) {
    const double below = -floor.up.dot(foot.sole);
    if (foot.resting && below > 0.1) ratios_.emplace_back(seconds, floor.height / below);
  }
  if (ratios_.empty()) return scale_;  // in the air: the body keeps its size
  std::vector<double> recent;
  for (const auto& r : ratios_) recent.push_back(r.second);
  std::nth_element(recent.begin(), recent.begin() + recent.size() / 2, recent.end());
  scale_ = std::clamp(recent[recent.size() / 2], 0.7, 1.4);
  return scale_;
}

void FloorEstimator::refit() {
  const Eigen::Vector3d prior = upSum_.normalized();
  std::vector<double> robust(samples_.size(), 1.0);
  Eigen::Vector3d n = prior;
  double h = floor_.height;
  for (int iteration = 0; iteration < 3; ++iteration) {
    double total = 0;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < samples_.size(); ++k) {
      total += robust[k];
      mean += robust[k] * samples_[k];
    }
    mean /= total;
    // The plane through the contacts whose normal departs least from the body's up: the smallest
    // eigenvector of their scatter plus a prior that costs (1 - (n.prior)^2) per unit weight.
    Eigen::Matrix3d scatter = total * settings_.priorSpread * settings_.priorSpread *
                              (Eigen::Matrix3d::Identity() - prior * prior.transpose());
    for (std::size_t k = 0; k < samples_.size(); ++k) {
      const Eigen::Vector3d d = samples_[k] - mean;
      scatter += robust[k] * d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);
    n = eigen.eigenvectors().col(0);
    if (n.dot(prior) < 0) n = -n;
    h = -n.dot(mean);
    for (std::size_t k = 0; k < samples_.size(); ++k) {
      const double r = std::abs(n.dot(samples_[k]) + h);
      robust[k] = r <= 0.03 ? 1.0 : 0.03 / r;
    }
  }
  floor_.up = n;
  floor_.height = h;
}

MonocularTrajectory::MonocularTrajectory(const Camera& camera, bool calibrated) : camera_(camera), calibrated_(calibrated) {}

void MonocularTrajectory::reset() {
  depth_.reset();
  floorEstimator_.reset();
  scale_.reset();
}

std::optional<std::array<Eigen::Vector3d, kBlazePoseLandmarks>> MonocularTrajectory::process(const PoseLandmarks& pose,
                                                                                             double seconds) {
  PlacedLandmarks p = placeInCamera(pose, camera_.K);
  if (!p.found) {
    depth_.reset();
    floorEstimator_.update(p, seconds);
    scale_.update(p, FloorPlane{}, seconds);
    return std::nullopt;
  }
  const Eigen::Vector3d root = depth_.update(p.root, seconds);
  for (auto& j : p.joints) j += root - p.root;
  p.root = root;
  Camera c = camera_;
  FloorPlane floor;
  if (calibrated_) {
    floor.up = camera_.R.col(1);  // the calibration's floor, y = 0, in the camera's frame
    floor.height = camera_.centre().y();
  } else {
    floor = floorEstimator_.update(p, seconds);
    c = floor.cameraOver(camera_.width, camera_.height, camera_.K);
  }
  if (calibrated_ || floorEstimator_.settled()) {
    const double k = scale_.update(p, floor, seconds);
    for (auto& j : p.joints) j *= k;
  }
  std::array<Eigen::Vector3d, kBlazePoseLandmarks> world;
  const Eigen::Matrix3d toWorld = c.R.transpose();
  for (int i = 0; i < kBlazePoseLandmarks; ++i) world[i] = toWorld * (p.joints[i] - c.t);
  return world;
}

Camera MonocularTrajectory::camera() const {
  return calibrated_ ? camera_ : floorEstimator_.floor().cameraOver(camera_.width, camera_.height, camera_.K);
}

}  // namespace at
