#include "perception/monocular_trajectory.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>

#include "skeleton/layout.h"

namespace at {

namespace {
// BlazePose landmark indices.
constexpr int kLeftShoulder = 11, kRightShoulder = 12, kLeftAnkle = 27, kRightAnkle = 28;
constexpr std::array<int, 2> kAnkles = {kLeftAnkle, kRightAnkle};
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

Eigen::Vector3d RayDepthFilter::predict(double seconds) const {
  if (!initialised_) return Eigen::Vector3d::Zero();
  return x_.head<3>() + std::max(0.0, seconds - time_) * x_.tail<3>();
}

void RayDepthFilter::correct(const Eigen::Vector3d& z, const Eigen::Matrix3d& R) {
  const Eigen::Matrix3d S = P_.topLeftCorner<3, 3>() + R;
  const Eigen::Matrix<double, 6, 3> gain = P_.leftCols<3>() * S.inverse();
  x_ += gain * (z - x_.head<3>());
  P_ = (Eigen::Matrix<double, 6, 6>::Identity() - gain * (Eigen::Matrix<double, 6, 6>::Identity().topRows<3>())) * P_;
}

namespace {
// A measurement's covariance: `across` metres across the ray through `at`, `along` along it.
Eigen::Matrix3d rayNoise(const Eigen::Vector3d& at, double across, double along) {
  const Eigen::Vector3d ray = at.normalized();
  const Eigen::Matrix3d onRay = ray * ray.transpose();
  return across * across * (Eigen::Matrix3d::Identity() - onRay) + along * along * onRay;
}
}  // namespace

Eigen::Vector3d RayDepthFilter::update(const Eigen::Vector3d& measured, double seconds, const std::vector<Pinned>& pinned) {
  const double depth = std::max(0.1, measured.norm());
  const Eigen::Matrix3d R = rayNoise(measured, settings_.acrossRay * depth, settings_.alongRay * depth);
  const double dt = seconds - time_;
  const bool lostTrack = rejectedSince_ >= 0 && seconds - rejectedSince_ > settings_.rejectSeconds;
  if (!initialised_ || dt < 0 || dt > settings_.forgetSeconds || lostTrack) {
    x_ << measured, Eigen::Vector3d::Zero();
    P_.setZero();
    P_.topLeftCorner<3, 3>() = R;
    P_.bottomRightCorner<3, 3>() = Eigen::Matrix3d::Identity();  // (1 m/s)^2: a person may be moving
    initialised_ = true;
    time_ = seconds;
    rejectedSince_ = -1;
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
  // The planted feet first: they know the depth better than the body's size does (across the ray
  // the image knows better). Never gated: a planted foot is where the body is.
  // A foot that just landed is trusted gradually (its noise shrinking over `pinnedSeconds`), so the
  // body eases to the depth it tells rather than jumping there.
  for (const Pinned& z : pinned) {
    const double ease = std::max(1.0, settings_.pinnedSeconds > 0 ? 10 * (1 - z.since / settings_.pinnedSeconds) : 1.0);
    correct(z.position, rayNoise(z.position, ease * settings_.pinnedAcross, ease * settings_.pinnedAlong));
  }
  // The image places the body across the ray: always taken (a jump, a fall are real). Along the
  // ray the depth from the body's size can jump where no body does: beyond `gate` standard
  // deviations of the prediction it is rejected, and only the image's part is taken.
  const Eigen::Vector3d ray = measured / depth;
  const double innovation = ray.dot(measured - x_.head<3>());
  const double spread = ray.dot((P_.topLeftCorner<3, 3>() + R) * ray);
  if (innovation * innovation <= settings_.gate * settings_.gate * spread) {
    correct(measured, R);
    rejectedSince_ = -1;
  } else {
    correct(measured, rayNoise(measured, settings_.acrossRay * depth, 1e3));
    ++rejectedTotal_;
    if (rejectedSince_ < 0) rejectedSince_ = seconds;
  }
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

std::optional<Eigen::Vector3d> FloorPlane::meetRay(const Eigen::Vector3d& direction, double level) const {
  // up.(s d) + height = level  ->  s = (level - height) / up.d, in front of the camera.
  const double towardsUp = up.dot(direction);
  if (!(towardsUp < -1e-6)) return std::nullopt;
  const double s = (level - height) / towardsUp;
  if (!(s > 0)) return std::nullopt;
  return Eigen::Vector3d(s * direction);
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
  levels_ = 0;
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
        ++levels_;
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

void PlantedFeet::reset() {
  history_.clear();
  feet_ = {};
  slowSince_ = {-1, -1};
  unseenSince_ = {-1, -1};
  bearing_ = {false, false};
}

namespace {
// A line through (seconds, value) samples: Theil-Sen's slope (the median of the slopes between
// every two samples, which a few swapped or misplaced landmarks in the window do not move), and
// its standard error from the samples' scatter about the line (the residuals' median absolute
// deviation, robust to those same outliers).
struct RobustLine {
  double slope = 0, slopeError = 0;
};

RobustLine robustLine(const std::vector<std::pair<double, double>>& samples) {
  std::vector<double> slopes;
  for (std::size_t i = 0; i < samples.size(); ++i)
    for (std::size_t j = i + 1; j < samples.size(); ++j)
      if (samples[j].first - samples[i].first > 1e-6)
        slopes.push_back((samples[j].second - samples[i].second) / (samples[j].first - samples[i].first));
  if (slopes.empty()) return {};
  const auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  RobustLine line;
  line.slope = median(slopes);
  std::vector<double> offsets, residuals;
  double meanTime = 0;
  for (const auto& [t, v] : samples) offsets.push_back(v - line.slope * t), meanTime += t / samples.size();
  const double offset = median(offsets);
  double spread = 0;  // the sum of squared time deviations
  for (const auto& [t, v] : samples) residuals.push_back(std::abs(v - offset - line.slope * t)), spread += (t - meanTime) * (t - meanTime);
  // 1.4826 MAD: the standard deviation of normally distributed residuals.
  if (spread > 0) line.slopeError = 1.4826 * median(residuals) / std::sqrt(spread);
  return line;
}
}  // namespace

const std::array<PlantedFeet::Foot, 2>& PlantedFeet::update(const PoseLandmarks& pose, const PlacedLandmarks& placed,
                                                           const FloorPlane* floor, double level, double focal,
                                                           double seconds) {
  Seen now{seconds, {}, {false, false}, {0, 0}};
  std::array<double, 2> height = {0, 0};
  for (int side = 0; side < 2; ++side) {
    // The foot in the image: the mean of ankle, heel and toe (three landmarks jitter less than one).
    bool seen = true;
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    for (int i : {kAnkles[side], kSoles[side][0], kSoles[side][1]}) {
      seen = seen && std::min(pose.visibility[i], pose.presence[i]) >= settings_.minVisibility && pose.image[i].allFinite();
      centre += pose.image[i].head<2>() / 3;
    }
    now.seen[side] = seen;
    now.image[side] = centre;
    const Eigen::Vector3d up = floor ? floor->up : Eigen::Vector3d(0, -1, 0);
    const int heel = kSoles[side][0], toe = kSoles[side][1];
    feet_[side].sole = up.dot(placed.joints[heel]) < up.dot(placed.joints[toe]) ? heel : toe;
    feet_[side].position = placed.joints[feet_[side].sole];
    height[side] = up.dot(feet_[side].position) + (floor ? floor->height - level : 0.0);
    now.height[side] = height[side];
  }
  while (!history_.empty() && (history_.back().seconds >= seconds || seconds - history_.front().seconds > settings_.window))
    history_.pop_front();  // out of order (a seek), or out of the window
  history_.push_back(now);
  const bool filled = seconds - history_.front().seconds >= 0.75 * settings_.window;
  const std::array<double, 2> recent = {recentHeight(0), recentHeight(1)};
  for (int side = 0; side < 2; ++side) {
    Foot& f = feet_[side];
    const bool was = f.planted;
    f.seen = now.seen[side];
    f.planted = false;
    if (!f.seen) {
      // A planted foot hidden for a moment (the other leg passing in front of it, a landmark's
      // visibility dipping for a frame) stays planted: a contact that ends and starts again is a
      // jump of the held foot. Never planted while unseen otherwise.
      if (unseenSince_[side] < 0) unseenSince_[side] = seconds;
      f.planted = was && seconds - unseenSince_[side] <= settings_.hiddenHold;
      if (!f.planted) slowSince_[side] = -1;
      continue;
    }
    unseenSince_[side] = -1;
    if (!filled) {
      slowSince_[side] = -1;
      continue;
    }
    // The foot's speed across the ray (pixels per second at its depth, in metres per second).
    std::vector<std::pair<double, double>> xs, ys;
    for (const Seen& h : history_)
      if (h.seen[side]) xs.emplace_back(h.seconds, h.image[side].x()), ys.emplace_back(h.seconds, h.image[side].y());
    if (xs.size() < 3) continue;
    const RobustLine lx = robustLine(xs), ly = robustLine(ys);
    const double pixels = std::hypot(lx.slope, ly.slope);
    // The speed's standard error along the direction it moves (the delta method).
    const double pixelsError =
        pixels > 0 ? std::hypot(lx.slope * lx.slopeError, ly.slope * ly.slopeError) / pixels : std::hypot(lx.slopeError, ly.slopeError);
    const double toMetres = std::max(0.1, placed.joints[kAnkles[side]].z()) / focal;
    const double speed = pixels * toMetres, speedError = pixelsError * toMetres;
    const bool otherSeen = now.seen[1 - side];
    // A planted foot's heights: the recent median (kRecentHeights), so one frame does not lift it.
    const std::array<double, 2>& h = was ? recent : height;
    const double above = otherSeen ? h[side] - std::min(h[side], h[1 - side]) : 0.0;
    if (speed >= settings_.plantSpeed) slowSince_[side] = -1;
    else if (slowSince_[side] < 0) slowSince_[side] = seconds;
    // Well above the floor a foot is in the air (a jump's apex is slow for a moment), unless it
    // stays still there: a platform, a step.
    const bool offFloor = floor && h[side] > settings_.lifted &&
                          !(slowSince_[side] >= 0 && seconds - slowSince_[side] >= settings_.standing);
    // The other foot well up in the air: this one carries the body, and it is not its image speed
    // that lifts it (a landmark's wander over a few frames looks like a step) but its rising.
    const bool bearing = was && otherSeen &&
                         (h[1 - side] - h[side] >= settings_.lifted || (bearing_[side] && h[1 - side] - h[side] >= settings_.stillBearing));
    bearing_[side] = bearing;
    if (was)
      f.planted = (bearing || speed - settings_.liftSure * speedError < settings_.liftSpeed) && above < settings_.lifted && !offFloor;
    else
      f.planted = speed < settings_.plantSpeed && !offFloor &&
                  (above < settings_.aboveOther || (floor && height[side] < settings_.nearFloor));
  }
  return feet_;
}

double PlantedFeet::recentHeight(int side) const {
  std::array<double, kRecentHeights> last{};
  int n = 0;
  for (auto it = history_.rbegin(); it != history_.rend() && n < kRecentHeights; ++it)
    if (it->seen[side]) last[n++] = it->height[side];
  if (n == 0) return 0.0;
  std::sort(last.begin(), last.begin() + n);
  return n % 2 ? last[n / 2] : (last[n / 2 - 1] + last[n / 2]) / 2;
}

void BodyScale::reset() {
  ratios_.clear();
  scale_ = 1.0;
  set_ = false;
}

void BodyScale::addContact(const Eigen::Vector3d& foot, const Eigen::Vector3d& onFloor, double seconds) {
  const double depth = foot.norm();
  if (depth > 0.1) ratios_.emplace_back(seconds, onFloor.norm() / depth);
}

void BodyScale::start(const Eigen::Vector3d& foot, const Eigen::Vector3d& onFloor) {
  const double depth = foot.norm();
  if (set_ || !(depth > 0.1)) return;
  scale_ = std::clamp(onFloor.norm() / depth, 0.6, 1.6);
  set_ = true;
}

double BodyScale::update(double seconds) {
  while (!ratios_.empty() && (ratios_.back().first > seconds || seconds - ratios_.front().first > settings_.window))
    ratios_.pop_front();
  const double dt = std::clamp(seconds - time_, 0.0, 1.0);
  time_ = seconds;
  if (static_cast<int>(ratios_.size()) < settings_.minSamples) return scale_;  // not yet, or in the air: kept
  std::vector<double> r;
  for (const auto& x : ratios_) r.push_back(x.second);
  std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
  const double target = std::clamp(r[r.size() / 2], 0.6, 1.6);
  if (!set_) {
    scale_ = target;
    set_ = true;
  } else {
    const double most = settings_.rate * dt * scale_;
    scale_ += std::clamp(target - scale_, -most, most);
  }
  return scale_;
}

void FloorLevel::reset() {
  level_ = 0;
  away_.clear();
}

double FloorLevel::update(double height, double seconds) {
  while (!away_.empty() && (away_.back().first > seconds || seconds - away_.front().first > settings_.seconds)) away_.pop_front();
  away_.emplace_back(seconds, height);
  if (static_cast<int>(away_.size()) < settings_.samples || away_.back().first - away_.front().first < 0.75 * settings_.seconds)
    return level_;
  std::vector<double> h;
  for (const auto& a : away_) h.push_back(a.second);
  std::nth_element(h.begin(), h.begin() + h.size() / 2, h.end());
  if (std::abs(h[h.size() / 2] - level_) >= settings_.step) {
    level_ = h[h.size() / 2];
    away_.clear();
  }
  return level_;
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

namespace {
constexpr double kTimeSlack = 1e-6;  // s: timestamps in nanoseconds round
constexpr double kRunBreak = 0.5;    // s: frames further apart are not smoothed together
constexpr int kLeftHip = 23, kRightHip = 24;  // BlazePose's
// s: a Gaussian of this sigma halves the power at 6 Hz, the low-pass cutoff biomechanics uses
// for human movement's markers (Winter, Biomechanics and Motor Control of Human Movement).
constexpr double kPoseSigma = 0.022;

FootContactOptions landmarkLock() {
  FootContactOptions o;
  o.stretch = true;  // a landmark stream: the foot stays, whatever the shin's length
  return o;
}

Eigen::Vector3d pelvisOf(const std::array<Eigen::Vector3d, kBlazePoseLandmarks>& joints) {
  return (joints[kLeftHip] + joints[kRightHip]) / 2;
}

// The joints with the planted feet held where they landed (frames in order through one lock).
std::array<Eigen::Vector3d, kBlazePoseLandmarks> withFeetHeld(FootLock& lock,
                                                              const std::array<Eigen::Vector3d, kBlazePoseLandmarks>& joints,
                                                              const FootContacts& contacts, double dt) {
  static const JointLayout& layout = jointLayout("blazepose-33");
  Skeleton world(layout);
  for (int i = 0; i < kBlazePoseLandmarks; ++i) {
    world.position[i] = joints[i];
    world.confidence[i] = 1;
  }
  lock.apply(world, contacts, dt);
  std::array<Eigen::Vector3d, kBlazePoseLandmarks> out;
  for (int i = 0; i < kBlazePoseLandmarks; ++i) out[i] = world.position[i];
  return out;
}
}  // namespace

MonocularTrajectory::MonocularTrajectory(const Camera& camera, bool calibrated)
    : camera_(camera), Kinv_(camera.K.inverse()), calibrated_(calibrated), lock_(jointLayout("blazepose-33"), landmarkLock()) {}

void MonocularTrajectory::reset() {
  depth_.reset();
  floorEstimator_.reset();
  feet_.reset();
  scale_.reset();
  level_.reset();
  lock_.reset();
  anchoredSole_ = {-1, -1};
  shownAt_ = -1;
  everPlanted_ = false;
  placedSeconds_ = 0;
  lastPlaced_ = -1;
}

std::optional<std::array<Eigen::Vector3d, kBlazePoseLandmarks>> MonocularTrajectory::process(const PoseLandmarks& pose,
                                                                                             double seconds) {
  const double previous = lastPlaced_;  // the last frame placed, the one the lock last held
  std::optional<Placement> placed = place(pose, seconds);
  if (!placed) return std::nullopt;
  return withFeetHeld(lock_, placed->joints, placed->contacts, previous >= 0 ? seconds - previous : 0.0);
}

std::optional<MonocularTrajectory::Placement> MonocularTrajectory::place(const PoseLandmarks& pose, double seconds) {
  const PlacedLandmarks raw = placeInCamera(pose, camera_.K);
  if (!raw.found) {
    depth_.reset();
    floorEstimator_.update(raw, seconds);
    feet_.reset();
    lock_.reset();
    anchoredSole_ = {-1, -1};
    return std::nullopt;
  }
  if (lastPlaced_ >= 0 && seconds > lastPlaced_ && seconds - lastPlaced_ < 1.0) placedSeconds_ += seconds - lastPlaced_;
  lastPlaced_ = seconds;
  FloorPlane floor = floorEstimator_.floor();
  const bool floorKnown = calibrated_ || floorEstimator_.settled();
  if (calibrated_) {
    floor.up = camera_.R.col(1);  // the calibration's floor, y = 0, in the camera's frame
    floor.height = camera_.centre().y();
  }
  auto rayOf = [&](int landmark) { return Eigen::Vector3d(Kinv_ * Eigen::Vector3d(pose.image[landmark].x(), pose.image[landmark].y(), 1)); };
  // The person's own size (calibrated: the uncalibrated floor is itself in the body's units).
  // Before the first contacts, the size a person standing at the start would have (the lowest
  // sole seen on the floor): the first contacts then only correct it, at the scale's own rate,
  // instead of moving the body in depth by the whole of BlazePose's error in one frame.
  if (calibrated_ && !scale_.set()) {
    int lowest = -1;
    for (int side = 0; side < 2; ++side)
      for (int i : kSoles[side])
        if (std::min(pose.visibility[i], pose.presence[i]) >= feet_.settings().minVisibility &&
            (lowest < 0 || floor.up.dot(raw.joints[i]) < floor.up.dot(raw.joints[lowest])))
          lowest = i;
    const std::optional<Eigen::Vector3d> onFloor = lowest >= 0 ? floor.meetRay(rayOf(lowest)) : std::nullopt;
    const double ratio = onFloor ? onFloor->norm() / raw.joints[lowest].norm() : 0.0;
    if (ratio > 0.7 && ratio < 1.4) scale_.start(raw.joints[lowest], *onFloor);
  }
  const double k = calibrated_ ? scale_.update(seconds) : 1.0;
  PlacedLandmarks p = raw;
  p.root *= k;
  for (auto& j : p.joints) j *= k;
  const double level = level_.level();
  // The feet's heights from where the filter expects the body: the body-size depth of one frame
  // would shake them by centimetres.
  PlacedLandmarks expected = p;
  if (depth_.initialised()) {
    const Eigen::Vector3d shift = depth_.predict(seconds) - p.root;
    for (auto& j : expected.joints) j += shift;
  }
  const auto& feet = feet_.update(pose, expected, floorKnown ? &floor : nullptr, level, camera_.K(0, 0), seconds);
  std::vector<RayDepthFilter::Pinned> pinned;
  if (level != anchoredLevel_) anchoredSole_ = {-1, -1};  // a new floor under the feet: anchored anew
  anchoredLevel_ = level;
  for (int side = 0; side < 2; ++side) {
    const PlantedFeet::Foot& foot = feet[side];
    if (!foot.planted) {
      anchoredSole_[side] = -1;
      continue;
    }
    everPlanted_ = true;
    const int sole = anchoredSole_[side] >= 0 ? anchoredSole_[side] : foot.sole;
    const Eigen::Vector3d offset = p.joints[sole] - p.root;
    // The ray through the sole meets the floor under the feet: a depth that does not depend on
    // the body's size (taken where it is plausible: within 0.7..1.4 of the size's).
    std::optional<Eigen::Vector3d> onFloor;
    if (floorKnown) {
      onFloor = floor.meetRay(rayOf(sole), level);
      const double ratio = onFloor ? onFloor->norm() / p.joints[sole].norm() : 0.0;
      if (!(ratio > 0.7 && ratio < 1.4)) onFloor.reset();
    }
    if (anchoredSole_[side] < 0) {  // it landed: here it stays while planted
      anchoredSole_[side] = sole;
      anchors_[side] = onFloor ? *onFloor : (depth_.initialised() ? depth_.predict(seconds) : p.root) + offset;
      landedAt_[side] = seconds;
    }
    if (!foot.seen) continue;  // held while hidden, but its landmarks say nothing of the body's place
    pinned.push_back({anchors_[side] - offset, seconds - landedAt_[side]});
    if (calibrated_ && onFloor) {
      scale_.addContact(raw.joints[sole], *onFloor, seconds);
      level_.update(floor.up.dot(p.joints[sole]) + floor.height, seconds);
    }
  }
  const Eigen::Vector3d root = depth_.update(p.root, seconds, pinned);
  for (auto& j : p.joints) j += root - p.root;
  p.root = root;
  Camera c = camera_;
  if (!calibrated_) {
    floor = floorEstimator_.update(p, seconds);
    // Each refit of the floor moves the whole world: the world shown follows it with a time
    // constant of a second, so that a refit is never a pop (a new level, a step down, is taken at
    // once).
    const double dt = seconds - shownAt_;
    if (shownAt_ < 0 || dt < 0 || dt > 1.0 || floorEstimator_.levels() != shownLevels_) {
      shownFloor_ = floor;
      shownLevels_ = floorEstimator_.levels();
    } else {
      const double a = 1 - std::exp(-dt / 1.0);
      shownFloor_.up = ((1 - a) * shownFloor_.up + a * floor.up).normalized();
      shownFloor_.height += a * (floor.height - shownFloor_.height);
    }
    shownAt_ = seconds;
    c = shownFloor_.cameraOver(camera_.width, camera_.height, camera_.K);
  }
  Placement out;
  const Eigen::Matrix3d toWorld = c.R.transpose();
  for (int i = 0; i < kBlazePoseLandmarks; ++i) out.joints[i] = toWorld * (p.joints[i] - c.t);
  out.contacts.planted = {feet[0].planted, feet[1].planted};
  out.camera = c;
  return out;
}

Camera MonocularTrajectory::camera() const {
  return calibrated_ ? camera_ : shownFloor_.cameraOver(camera_.width, camera_.height, camera_.K);
}


FixedLagTrajectory::FixedLagTrajectory(const Camera& camera, bool calibrated, double lag)
    : trajectory_(camera, calibrated), lag_(lag), lock_(jointLayout("blazepose-33"), landmarkLock()) {
  if (!(lag >= 0 && lag <= 2.0)) throw std::invalid_argument("the trajectory's lag must be 0..2 s");
}

std::vector<FixedLagTrajectory::Frame> FixedLagTrajectory::process(const PoseLandmarks& pose, double seconds) {
  if (lag_ <= 0) {
    Frame f;
    f.seconds = seconds;
    if (pose.found) f.joints = trajectory_.process(pose, seconds);
    f.camera = trajectory_.camera();
    if (f.joints) f.contacts.planted = {trajectory_.feet()[0].planted, trajectory_.feet()[1].planted};
    return {f};
  }
  std::optional<MonocularTrajectory::Placement> placed;
  if (pose.found) placed = trajectory_.place(pose, seconds);
  // A placed frame continues the run of the placed frame before it; anything else starts one.
  const bool continues = placed && !held_.empty() && held_.back().placed && held_.back().run == run_ &&
                         seconds > held_.back().seconds && seconds - held_.back().seconds <= kRunBreak;
  if (!continues) ++run_;
  held_.push_back({seconds, std::move(placed), run_});
  if (!held_.back().placed) ++run_;  // a gap is a run of its own
  std::vector<Frame> ready;
  for (std::size_t i = 0; i < held_.size(); ++i) {
    if (held_[i].out) continue;
    const Held& h = held_[i];
    const Held& last = held_.back();
    const bool done = !h.placed || last.run != h.run || last.seconds >= h.seconds + lag_ - kTimeSlack;
    if (!done) break;  // in order: the frames after it wait too
    ready.push_back(emit(i));
  }
  prune();
  return ready;
}

std::vector<FixedLagTrajectory::Frame> FixedLagTrajectory::flush() {
  std::vector<Frame> ready;
  for (std::size_t i = 0; i < held_.size(); ++i)
    if (!held_[i].out) ready.push_back(emit(i));
  held_.clear();
  ++run_;
  return ready;
}

void FixedLagTrajectory::reset() {
  held_.clear();
  trajectory_.reset();
  ++run_;
}

FixedLagTrajectory::Frame FixedLagTrajectory::emit(std::size_t c) {
  Held& h = held_[c];
  h.out = true;
  Frame f;
  f.seconds = h.seconds;
  if (!h.placed) {
    f.camera = trajectory_.camera();
    return f;
  }
  f.camera = h.placed->camera;
  // The contacts as decided the delay later, from the frames around this one (the nearest in its
  // run where the run ends sooner).
  const double delay = std::min(lag_, trajectory_.contactDelay());
  f.contacts = h.placed->contacts;
  for (std::size_t i = c + 1; i < held_.size() && held_[i].run == h.run && held_[i].placed; ++i) {
    f.contacts = held_[i].placed->contacts;
    if (held_[i].seconds >= h.seconds + delay - kTimeSlack) break;
  }
  // As many frames after as before, each within the lag: a symmetric window has no lag of its own.
  const auto within = [&](std::size_t i) {
    return held_[i].run == h.run && held_[i].placed && std::abs(held_[i].seconds - h.seconds) <= lag_ + kTimeSlack;
  };
  std::size_t reach = 0;
  while (reach < c && c + reach + 1 < held_.size() && within(c - reach - 1) && within(c + reach + 1)) ++reach;
  // The path (the pelvis) over the whole window; the pose about it (each joint's offset from the
  // pelvis) over human movement's band, as motion capture filters its markers.
  const double pathSigma = lag_ / 2, poseSigma = std::min(lag_ / 2, kPoseSigma);
  Eigen::Vector3d path = Eigen::Vector3d::Zero();
  std::array<Eigen::Vector3d, kBlazePoseLandmarks> pose;
  pose.fill(Eigen::Vector3d::Zero());
  double pathWeights = 0, poseWeights = 0;
  for (std::size_t i = c - reach; i <= c + reach; ++i) {
    const double dt = held_[i].seconds - h.seconds;
    const double wPath = std::exp(-0.5 * dt * dt / (pathSigma * pathSigma));
    const double wPose = std::exp(-0.5 * dt * dt / (poseSigma * poseSigma));
    const auto& joints = held_[i].placed->joints;
    const Eigen::Vector3d pelvis = pelvisOf(joints);
    path += wPath * pelvis;
    for (int j = 0; j < kBlazePoseLandmarks; ++j) pose[j] += wPose * (joints[j] - pelvis);
    pathWeights += wPath, poseWeights += wPose;
  }
  std::array<Eigen::Vector3d, kBlazePoseLandmarks> smoothed;
  for (int j = 0; j < kBlazePoseLandmarks; ++j) smoothed[j] = path / pathWeights + pose[j] / poseWeights;
  // A new run (after a gap, a jump in time): the feet held in the last one are not held in this one.
  if (h.run != lockRun_) lock_.reset(), lockRun_ = h.run, lockedAt_ = -1;
  f.joints = withFeetHeld(lock_, smoothed, f.contacts, lockedAt_ >= 0 ? h.seconds - lockedAt_ : 0.0);
  lockedAt_ = h.seconds;
  return f;
}

void FixedLagTrajectory::prune() {
  // The frames given keep only what the next one to give needs as its past: its run, within the lag.
  std::size_t next = 0;
  while (next < held_.size() && held_[next].out) ++next;
  if (next == held_.size()) {
    // Everything given: the last frame's run may go on, so its frames within the lag stay.
    while (!held_.empty() && (held_.front().run != held_.back().run ||
                              held_.front().seconds < held_.back().seconds - lag_ - kTimeSlack))
      held_.pop_front();
    return;
  }
  const Held& n = held_[next];
  std::size_t drop = 0;
  while (drop < next && (held_[drop].run != n.run || held_[drop].seconds < n.seconds - lag_ - kTimeSlack)) ++drop;
  held_.erase(held_.begin(), held_.begin() + drop);
}

}  // namespace at
