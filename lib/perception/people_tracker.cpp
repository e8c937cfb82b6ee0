#include "perception/people_tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace at {

PersonChoice PersonChoice::parse(const std::string& text) {
  PersonChoice c;
  if (text.empty() || text == "largest") return c;
  const auto bad = [&] {
    return std::invalid_argument("person: 'largest', an identity number (1, 2, ...) or 'x,y' (a pixel of the person), not '" +
                                 text + "'");
  };
  const auto comma = text.find(',');
  try {
    std::size_t used = 0;
    if (comma == std::string::npos) {
      c.kind = Kind::Id;
      c.id = std::stoi(text, &used);
      if (used != text.size() || c.id < 1) throw bad();
      return c;
    }
    c.kind = Kind::Pixel;
    const std::string xs = text.substr(0, comma), ys = text.substr(comma + 1);
    c.pixel.x = std::stod(xs, &used);
    if (used != xs.size()) throw bad();
    c.pixel.y = std::stod(ys, &used);
    if (used != ys.size() || !(c.pixel.x >= 0) || !(c.pixel.y >= 0)) throw bad();
    return c;
  } catch (const std::invalid_argument&) {
    throw bad();
  } catch (const std::out_of_range&) {
    throw bad();
  }
}

std::string PersonChoice::describe() const {
  switch (kind) {
    case Kind::Largest: return "largest";
    case Kind::Id: return std::to_string(id);
    case Kind::Pixel: return std::to_string(static_cast<int>(pixel.x)) + "," + std::to_string(static_cast<int>(pixel.y));
  }
  return "?";
}

cv::Rect2d landmarkBox(const PoseLandmarks& pose, double minVisibility) {
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (int i = 0; i < kBlazePoseLandmarks; ++i) {
    if (pose.visibility[i] < minVisibility) continue;
    x0 = std::min(x0, pose.image[i].x()), x1 = std::max(x1, pose.image[i].x());
    y0 = std::min(y0, pose.image[i].y()), y1 = std::max(y1, pose.image[i].y());
  }
  if (x1 < x0) return {};
  return {x0, y0, x1 - x0, y1 - y0};
}

cv::Mat appearanceOf(const cv::Mat& rgb, const PoseLandmarks& pose) {
  // Shoulders, hips and knees around the clothes (left shoulder, right shoulder, right hip,
  // right knee, left knee, left hip).
  std::vector<cv::Point> polygon;
  for (int i : {11, 12, 24, 26, 25, 23}) polygon.emplace_back(cvRound(pose.image[i].x()), cvRound(pose.image[i].y()));
  const cv::Rect bounds = cv::boundingRect(polygon) & cv::Rect(0, 0, rgb.cols, rgb.rows);
  if (bounds.area() < 64) return {};
  cv::Mat mask = cv::Mat::zeros(bounds.size(), CV_8U);
  for (auto& p : polygon) p -= bounds.tl();
  cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{polygon}, cv::Scalar(255));
  if (cv::countNonZero(mask) < 64) return {};
  cv::Mat hsv;
  cv::cvtColor(rgb(bounds), hsv, cv::COLOR_RGB2HSV);
  const int channels[] = {0, 1}, bins[] = {16, 8};
  const float hue[] = {0, 180}, saturation[] = {0, 256};
  const float* ranges[] = {hue, saturation};
  cv::Mat hist;
  cv::calcHist(&hsv, 1, channels, mask, hist, 2, bins, ranges);
  cv::normalize(hist, hist, 1.0, 0.0, cv::NORM_L1);
  return hist;
}

double appearanceDistance(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || b.empty()) return 1.0;
  return cv::compareHist(a, b, cv::HISTCMP_BHATTACHARYYA);
}

namespace {
// Runs `f`, adding its time to `seconds` (the tracker's own clock).
template <typename F>
void timed(double& seconds, F&& f) {
  const auto start = std::chrono::steady_clock::now();
  f();
  seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}
// ... and one to `runs`, giving back what `f` gives.
template <typename F>
auto timed(double& seconds, int& runs, F&& f) {
  decltype(f()) result;
  timed(seconds, [&] { result = f(); });
  ++runs;
  return result;
}
double iou(const cv::Rect2d& a, const cv::Rect2d& b) {
  const double i = (a & b).area(), u = a.area() + b.area() - i;
  return u > 0 ? i / u : 0.0;
}
double overlapOfSmaller(const cv::Rect2d& a, const cv::Rect2d& b) {
  const double i = (a & b).area(), s = std::min(a.area(), b.area());
  return s > 0 ? i / s : 0.0;
}
// A track whose look is this far from its own is on somebody else.
constexpr double kSwitchDistance = 0.7;
}  // namespace

PeopleTracker::PeopleTracker(const BlazePoseFiles& files, const std::string& otherLandmarks, const PeopleTrackerOptions& options)
    : detector_(files.detector),
      chosenModel_(files.landmarks),
      otherModel_(otherLandmarks),
      chosenIsOther_(files.landmarks == otherLandmarks),
      options_(options) {
  reset();
}

void PeopleTracker::reset() {
  tracks_.clear();
  outputFilters_.clear();
  for (int i = 0; i < kBlazePoseLandmarks; ++i) {
    for (int k = 0; k < 3; ++k) outputFilters_.emplace_back(options_.pose.imageFilter);
    for (int k = 0; k < 3; ++k) outputFilters_.emplace_back(options_.pose.worldFilter);
  }
  outputId_ = 0;
  seen_.clear();
  nextId_ = 1;
  chosenId_ = options_.choice.kind == PersonChoice::Kind::Id ? options_.choice.id : 0;
  lastDetection_ = -1e9;
  lastFrame_ = -1e9;
  firstSeen_ = -1;
  chosenSeen_ = -1;
}

PeopleTracker::Track& PeopleTracker::newTrack(double) {
  Track t;  // tentative (id 0) until seen in a few frames in a row
  for (int i = 0; i < kBlazePoseLandmarks; ++i) {
    for (int k = 0; k < 3; ++k) t.filters.emplace_back(options_.pose.imageFilter);
    for (int k = 0; k < 3; ++k) t.filters.emplace_back(options_.pose.worldFilter);
  }
  tracks_.push_back(std::move(t));
  return tracks_.back();
}

void PeopleTracker::confirm(Track& t, double seconds) {
  // Somebody seen before? The lost person who looks most alike: alike enough, or clearly more
  // alike than anybody else lost (a look changes in shade or mid-turn; a stranger is unlike all),
  // or the one lost just now near here who does not look unlike.
  Track* match = nullptr;
  Track* near = nullptr;
  int nearCount = 0;
  double best = 1.0, second = 1.0;
  const cv::Point2d centre(t.box.x + t.box.width / 2, t.box.y + t.box.height / 2);
  for (Track& u : tracks_) {
    if (&u == &t || u.id == 0 || u.alive || seconds - u.lastSeen > options_.rememberSeconds) continue;
    const double d = appearanceDistance(t.appearance, u.appearance);
    if (d < best) second = best, best = d, match = &u;
    else if (d < second) second = d;
    const double gone = seconds - u.lastSeen;
    const cv::Point2d was(u.box.x + u.box.width / 2, u.box.y + u.box.height / 2);
    const double reach = std::max(u.box.height, t.box.height) * (1.0 + 1.5 * gone);
    if (gone <= 2.0 && cv::norm(centre - was) <= reach && d < 0.9) near = &u, ++nearCount;
  }
  const bool alike = match && (best < options_.appearanceMatch || (best < options_.appearanceLoose && second - best > 0.15));
  Track* same = alike ? match : nearCount == 1 ? near : nullptr;
  if (!same) {
    t.id = nextId_++;
    return;
  }
  t.id = same->id;
  t.heightSum += same->heightSum;
  t.heightFrames += same->heightFrames;
  same->id = 0;  // the old track is this one now; it goes with the lost tentative ones
  same->lastSeen = -1e9;
}

PoseLandmarks PeopleTracker::runLandmarks(const cv::Mat& rgb, Track& t, double) {
  // Everybody else is followed with the lite model: numbers then do not depend on whom is chosen,
  // and the lite model keeps hold of people through turns and flips at least as well (measured on
  // the Sports2D clip: the man is kept in 45 of his last 80 frames, against 15 with the full
  // model). The chosen person, once decided, is followed with the model asked for: its landmarks
  // are the output, so one run a frame serves both (it was a lite run and then a full one). Where
  // that run loses him, the lite model looks in the same place before he is let go.
  t.rawIsChosenModel = false;
  t.chosenModelLost = false;
  const bool his = chosenId_ != 0 && t.id == chosenId_;
  if (his && !chosenIsOther_) {
    PoseLandmarks l = timed(costs_.chosen, costs_.chosenRuns, [&] { return chosenModel_.run(rgb, t.next, options_.pose.mask); });
    if (l.found && l.poseFlag >= options_.pose.minPoseFlag) {
      t.rawIsChosenModel = true;
      return l;
    }
    t.chosenModelLost = true;  // the same crop would lose him again below
  }
  // His (a fallback, or one model for all) or somebody else's.
  return timed(his ? costs_.chosen : costs_.others, his ? costs_.chosenRuns : costs_.otherRuns,
               [&] { return otherModel_.run(rgb, t.next, chosenIsOther_ && options_.pose.mask && his); });
}

// Somebody else's landmarks of the last frame moved into this one by pyramidal Lucas-Kanade
// flow, inside the patch kept around him; a point the flow loses moves with the median of the
// others. False (he is held) where the flow follows too few of them.
bool PeopleTracker::carry(const cv::Mat& rgb, const Track& t, PoseLandmarks& moved) const {
  if (t.flowPatch.empty() || !t.raw.found || (t.flowRect & cv::Rect(0, 0, rgb.cols, rgb.rows)) != t.flowRect)
    return false;  // nothing to start from, or a frame of another size
  cv::Mat now;
  cv::cvtColor(rgb(t.flowRect), now, cv::COLOR_RGB2GRAY);
  std::vector<cv::Point2f> from, to;
  const cv::Point2f origin(static_cast<float>(t.flowRect.x), static_cast<float>(t.flowRect.y));
  for (const Eigen::Vector3d& p : t.raw.image) from.emplace_back(cv::Point2f(p.x(), p.y()) - origin);
  for (const Eigen::Vector2d& p : t.raw.alignment) from.emplace_back(cv::Point2f(p.x(), p.y()) - origin);
  std::vector<unsigned char> found;
  std::vector<float> error;
  cv::calcOpticalFlowPyrLK(t.flowPatch, now, from, to, found, error, cv::Size(21, 21), 3);
  std::vector<float> dx, dy;
  for (std::size_t i = 0; i < from.size(); ++i)
    if (found[i]) dx.push_back(to[i].x - from[i].x), dy.push_back(to[i].y - from[i].y);
  if (dx.size() < from.size() / 3) return false;
  auto median = [](std::vector<float> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  const cv::Point2f shift(median(dx), median(dy));
  moved = t.raw;
  for (std::size_t i = 0; i < from.size(); ++i) {
    const cv::Point2f d = found[i] ? to[i] - from[i] : shift;
    if (i < kBlazePoseLandmarks) moved.image[i] += Eigen::Vector3d(d.x, d.y, 0);
    else moved.alignment[i - kBlazePoseLandmarks] += Eigen::Vector2d(d.x, d.y);
  }
  return true;
}

// The grey frame around a person, grown by a quarter of his box's size each way (room for the
// flow's window and his motion to the next frame).
void PeopleTracker::keepPatch(const cv::Mat& rgb, Track& t) const {
  const cv::Rect2d& b = t.box;
  const double mx = b.width / 4, my = b.height / 4;
  t.flowRect = cv::Rect(cv::Point(static_cast<int>(std::floor(b.x - mx)), static_cast<int>(std::floor(b.y - my))),
                        cv::Point(static_cast<int>(std::ceil(b.br().x + mx)), static_cast<int>(std::ceil(b.br().y + my)))) &
               cv::Rect(0, 0, rgb.cols, rgb.rows);
  if (t.flowRect.width < 8 || t.flowRect.height < 8) {
    t.flowPatch.release();
    return;
  }
  cv::cvtColor(rgb(t.flowRect), t.flowPatch, cv::COLOR_RGB2GRAY);
}

bool PeopleTracker::choose(double seconds) {
  if (chosenId_ != 0) return true;
  if (options_.choice.kind == PersonChoice::Kind::Pixel) {
    double best = 1e18;
    for (const Track& t : tracks_)
      if (t.alive && t.box.contains(options_.choice.pixel)) {
        const cv::Point2d c(t.box.x + t.box.width / 2, t.box.y + t.box.height / 2);
        const double d = cv::norm(c - options_.choice.pixel);
        if (d < best) best = d, chosenId_ = t.id;
      }
    return chosenId_ != 0;
  }
  // Largest: open for the first second in which anybody is seen.
  return firstSeen_ >= 0 && seconds - firstSeen_ > options_.decideSeconds;
}

PeopleFrame PeopleTracker::process(const cv::Mat& rgb, double seconds) {
  PeopleFrame out;
  std::vector<Track*> inFrame;                // everybody followed in this frame, tentative ones too
  std::vector<PoseLandmarks> landmarks;       // theirs
  const double minFlag = options_.pose.minPoseFlag;
  auto accept = [&](Track& t, PoseLandmarks& l, const cv::Mat& look) {
    t.next = regionFromLandmarks(l);  // from the raw landmarks: the filters must not steer the crop
    t.raw = l;
    if (options_.pose.smoothing) {
      const double scale = l.region.size;
      for (int i = 0; i < kBlazePoseLandmarks; ++i)
        for (int k = 0; k < 3; ++k) {
          l.image[i][k] = t.filters[6 * i + k].filter(l.image[i][k], seconds, scale);
          l.world[i][k] = t.filters[6 * i + 3 + k].filter(l.world[i][k], seconds);
        }
    }
    t.box = landmarkBox(l);
    if (!look.empty()) {
      if (t.appearance.empty()) t.appearance = look.clone();
      else cv::addWeighted(t.appearance, 0.9, look, 0.1, 0.0, t.appearance);
    }
    t.lastSeen = seconds;
    t.alive = true;
    ++t.hits;
    t.last = l;
    inFrame.push_back(&t);
    landmarks.push_back(l);
  };

  // 1. Follow everybody tracked.
  int looked = 0;  // landmark runs
  for (Track& t : tracks_) {
    if (!t.alive) continue;
    // Somebody other than the chosen person, looked at less often (followOthersAt): between his
    // runs he is carried by the image's motion, or stays where his last landmarks put him.
    const bool resting = othersHz_ > 0 && isOther(t) && t.last.found && seconds >= t.lastLooked &&
                         seconds - t.lastLooked < 0.999 / othersHz_;
    if (resting && carryOthers_) {
      PoseLandmarks moved;
      bool carried = false;
      timed(costs_.others, [&] { carried = carry(rgb, t, moved); });
      if (carried) {
        ++costs_.carried;
        // The filters as after a run; his look is not measured again. The model's next look
        // stays where its last one put him: a region the flow drags along with somebody else's
        // motion would keep a phantom (a region half on a person, half on the trees) alive.
        const RegionOfInterest looked = t.next;
        accept(t, moved, cv::Mat());
        t.next = looked;
        continue;
      }
    }
    if (resting) {
      t.lastSeen = seconds;
      ++t.hits;
      inFrame.push_back(&t);
      landmarks.push_back(t.last);
      continue;
    }
    ++looked;
    t.lastLooked = seconds;
    PoseLandmarks l = runLandmarks(rgb, t, seconds);
    if (!l.found || l.poseFlag < minFlag) {
      t.alive = false;
      continue;
    }
    const cv::Mat look = appearanceOf(rgb, l);
    if (appearanceDistance(look, t.appearance) > kSwitchDistance && !t.appearance.empty() && !look.empty()) {
      t.alive = false;  // the region slid onto somebody else
      continue;
    }
    accept(t, l, look);
  }
  // 2. Two regions on one body: the one whose look fits it less lets go (a tentative one first).
  for (std::size_t i = 0; i < inFrame.size(); ++i)
    for (std::size_t j = i + 1; j < inFrame.size(); ++j) {
      if (!inFrame[i]->alive || !inFrame[j]->alive || iou(inFrame[i]->box, inFrame[j]->box) < 0.5) continue;
      const cv::Mat look = appearanceOf(rgb, landmarks[i]);
      bool dropJ = appearanceDistance(look, inFrame[i]->appearance) <= appearanceDistance(look, inFrame[j]->appearance);
      if ((inFrame[i]->id == 0) != (inFrame[j]->id == 0)) dropJ = inFrame[j]->id == 0;
      inFrame[dropJ ? j : i]->alive = false;
    }
  for (std::size_t i = inFrame.size(); i-- > 0;)
    if (!inFrame[i]->alive) {
      inFrame.erase(inFrame.begin() + i);
      landmarks.erase(landmarks.begin() + i);
    }
  // 3. Newcomers, at an interval (five times as often while the chosen person is lost); not while
  // as many people as may be tracked are, since none could be added.
  const bool room = static_cast<int>(inFrame.size()) < options_.maxPeople;
  // Split detection: a frame whose landmark runs all lost their people has had its model run;
  // the detector waits for the next.
  const bool spent = options_.splitDetection && looked > 0 && inFrame.empty();
  // Only the chosen person going out (followOthersAt) and he is in view: a newcomer matters only
  // as someone not to take for him, so he is looked for half as often.
  bool chosenInView = false;
  for (const Track* t : inFrame) chosenInView = chosenInView || (chosenId_ != 0 && t->id == chosenId_);
  const double interval = options_.detectEvery * (othersHz_ > 0 && !carryOthers_ && chosenInView ? 2 : 1);
  if (!spent &&
      (inFrame.empty() || (room && (seconds - lastDetection_ >= interval || seconds < lastDetection_)))) {
    lastDetection_ = seconds;
    ++detections_;
    int waiting = 0;  // split detection: found in this frame, followed from the next
    std::vector<PoseDetection> found = timed(costs_.detector, costs_.detectorRuns,
                                             [&] { return detector_.detectAll(rgb, options_.pose.minDetectionScore); });
    if (options_.splitDetection) {
      // Whom the detector found cannot be looked at in this frame, so the one nearest where the
      // chosen person was lost goes first: he is most likely found again there.
      const Track* lost = nullptr;
      for (const Track& t : tracks_)
        if (chosenId_ != 0 && t.id == chosenId_ && !t.alive) lost = &t;
      if (lost) {
        const cv::Point2d was(lost->box.x + lost->box.width / 2, lost->box.y + lost->box.height / 2);
        auto away = [&](const PoseDetection& d) {
          return cv::norm(cv::Point2d(d.box.x + d.box.width / 2, d.box.y + d.box.height / 2) - was);
        };
        std::stable_sort(found.begin(), found.end(),
                         [&](const PoseDetection& a, const PoseDetection& b) { return away(a) < away(b); });
      }
    }
    for (const PoseDetection& d : found) {
      if (static_cast<int>(inFrame.size()) + waiting >= options_.maxPeople) break;
      bool known = false;
      for (const Track* t : inFrame) known = known || overlapOfSmaller(t->box, d.box) > 0.6 || iou(t->box, d.box) > 0.3;
      if (known) continue;
      if (options_.splitDetection) {
        Track& t = newTrack(seconds);  // tentative, alive: step 1 of the next frame looks there
        t.next = d.region();
        t.box = d.box;
        t.lastSeen = seconds;
        ++waiting;
        continue;
      }
      // Looked at with the lite model: most detections that are not yet tracked are nobody.
      // (Finding newcomers: part of the detection's cost.)
      PoseLandmarks l = timed(costs_.detector, costs_.candidateRuns, [&] { return otherModel_.run(rgb, d.region(), false); });
      if (!l.found || l.poseFlag < minFlag) continue;
      const cv::Rect2d box = landmarkBox(l);
      for (const Track* t : inFrame) known = known || iou(t->box, box) > 0.5;
      if (known || box.height < 0.05 * rgb.rows) continue;
      Track& t = newTrack(seconds);  // a deque: the other tracks stay where they are
      accept(t, l, appearanceOf(rgb, l));
    }
  }
  // Tentative people seen often enough get their identity; the confirmed go out.
  for (std::size_t i = 0; i < inFrame.size(); ++i) {
    Track& t = *inFrame[i];
    // The people there from the start are not newcomers: they get their numbers at once. So does
    // whoever split detection finds when there is room for one only: the detector saw him a frame
    // before, and no crossing can mix him up with another (measured on Sports2D at 10 frames/s:
    // the man is kept through his flip; waiting three frames lost him in ten).
    const bool atOnce = options_.splitDetection && options_.maxPeople == 1;
    if (t.id == 0 && (t.hits >= options_.confirmFrames || firstSeen_ < 0 || atOnce)) confirm(t, seconds);
    if (t.id == 0) continue;
    // Room for one only, and he is not the one chosen: let go, so that the search goes on.
    if (options_.maxPeople == 1 && chosenId_ != 0 && t.id != chosenId_) {
      t.alive = false;
      continue;
    }
    landmarks[i].person = t.id;
    out.people.push_back(landmarks[i]);
  }
  for (Track& t : tracks_)
    if (!t.alive) t.hits = 0;
  // Forget people lost long ago, and tentative ones lost at all.
  tracks_.erase(std::remove_if(tracks_.begin(), tracks_.end(),
                               [&](const Track& t) {
                                 return !t.alive && (t.id == 0 || seconds - t.lastSeen > options_.rememberSeconds);
                               }),
                tracks_.end());
  inFrame.clear();
  for (const PoseLandmarks& p : out.people)
    for (Track& u : tracks_)
      if (u.id == p.person) inFrame.push_back(&u);

  // 4. The choice (opened again when the largest chosen has been gone for long, others in view).
  if (options_.choice.kind == PersonChoice::Kind::Largest && chosenId_ != 0) {
    bool there = false;
    for (const Track* t : inFrame) there = there || t->id == chosenId_;
    if (there || chosenSeen_ < 0 || seconds < chosenSeen_) chosenSeen_ = seconds;
    if (!there && !out.people.empty() && seconds - chosenSeen_ > options_.rechooseSeconds) {
      chosenId_ = 0;
      firstSeen_ = -1;
      chosenSeen_ = -1;
      for (Track& t : tracks_) t.heightSum = 0, t.heightFrames = 0;
    }
  }
  if (!out.people.empty() && firstSeen_ < 0) firstSeen_ = seconds;
  if (options_.choice.kind == PersonChoice::Kind::Largest && chosenId_ == 0)
    for (Track* t : inFrame) t->heightSum += t->box.height, ++t->heightFrames;
  const bool decided = choose(seconds);
  int wanted = chosenId_;
  if (!decided && options_.choice.kind == PersonChoice::Kind::Largest) {
    double most = -1;
    for (const Track& t : tracks_)
      if (t.heightSum > most) most = t.heightSum, wanted = t.id;
  }
  if (decided && chosenId_ == 0) {  // largest, decided now
    double most = -1;
    for (const Track& t : tracks_)
      if (t.heightSum > most) most = t.heightSum, chosenId_ = t.id;
    wanted = chosenId_;
  }
  for (std::size_t i = 0; i < out.people.size(); ++i)
    if (out.people[i].person == wanted) out.chosen = static_cast<int>(i);
  if (out.chosen >= 0) {
    // The chosen person's landmarks from the model asked for, where the tracker looked.
    PoseLandmarks& c = out.people[out.chosen];
    const Track* tracked = nullptr;
    for (const Track& t : tracks_)
      if (t.id == c.person && t.alive) tracked = &t;
    // Where this frame's tracking run was the chosen model's (with the mask if asked), its raw
    // landmarks are taken; before the choice it takes one run more; where that model lost him
    // and the lite one held him, the lite landmarks go out.
    const bool sameRun =
        tracked && (tracked->rawIsChosenModel || (chosenIsOther_ && (!options_.pose.mask || !tracked->raw.mask.empty())));
    PoseLandmarks full;
    if (sameRun) {
      full = tracked->raw;
    } else if (!tracked || !tracked->chosenModelLost) {
      full = timed(costs_.chosen, costs_.chosenRuns, [&] { return chosenModel_.run(rgb, c.region, options_.pose.mask); });
    }
    if (full.found && full.poseFlag >= minFlag) {
      if (wanted != outputId_) {
        for (auto& f : outputFilters_) f.reset();
        outputId_ = wanted;
      }
      if (options_.pose.smoothing)
        for (int i = 0; i < kBlazePoseLandmarks; ++i)
          for (int k = 0; k < 3; ++k) {
            full.image[i][k] = outputFilters_[6 * i + k].filter(full.image[i][k], seconds, full.region.size);
            full.world[i][k] = outputFilters_[6 * i + 3 + k].filter(full.world[i][k], seconds);
          }
      full.person = c.person;
      c = full;
    }
  }
  // The patches the next frame's flow starts from, for whom it will carry if the next frame
  // comes as this one came (a frame that comes otherwise looks at him, or holds him).
  if (carryOthers_ && othersHz_ > 0) {
    const double next = seconds + (lastFrame_ < seconds ? seconds - lastFrame_ : 0);
    timed(costs_.others, [&] {
      for (Track& t : tracks_)
        if (t.alive && isOther(t) && next - t.lastLooked < 0.999 / othersHz_) keepPatch(rgb, t);
        else t.flowPatch.release();
    });
  }
  lastFrame_ = seconds;
  for (const PoseLandmarks& p : out.people) {
    Seen& s = seen_[p.person];
    if (s.frames++ == 0) s.first = seconds, s.box = landmarkBox(p);
    s.last = seconds;
  }
  return out;
}

}  // namespace at
