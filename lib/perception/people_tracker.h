// Several people tracked through a video, each with an identity that survives crossings and
// short occlusions, and one of them chosen for the skeleton stream. Every tracked person is
// followed MediaPipe's way (the next region from this frame's landmarks); the detector runs at an
// interval (and every frame while the chosen person is lost) to find newcomers; a person whose
// region lands on somebody else (two regions on one body, or clothes that do not match the
// person's colours) is dropped from that frame rather than handed another's identity, and found
// again by detection and an appearance cue (hue-saturation histograms of the torso and legs).
// Everybody else is followed with the lite model (so numbers do not depend on whom is chosen);
// the chosen person, once decided, with the model asked for, whose landmarks go out (one run a
// frame for him).
#pragma once

#include <deque>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "perception/blazepose.h"

namespace at {

// Whom the skeleton stream follows: `largest` (the tallest on average over the first second in
// which anyone is seen, then kept), an identity number, or `x,y` (the person whose box holds that
// pixel in the first frame where anybody's does).
struct PersonChoice {
  enum class Kind { Largest, Id, Pixel } kind = Kind::Largest;
  int id = 0;
  cv::Point2d pixel;
  // "largest", "3", "640,360"; throws std::invalid_argument saying what is wrong.
  static PersonChoice parse(const std::string& text);
  std::string describe() const;
};

struct PeopleTrackerOptions {
  PoseTrackerOptions pose;           // detection score, pose flag, smoothing, mask (the chosen person's)
  PersonChoice choice;
  int maxPeople = 4;                 // tracked at once (the detector's best)
  double detectEvery = 0.5;          // seconds between detections while the chosen person is tracked
  double decideSeconds = 1.0;        // `largest`: how long the choice is open
  // `largest`: the chosen person gone this long (out of the picture, or back as somebody the
  // tracker does not recognise) while others are in view, the choice opens again: a long video
  // goes on with someone rather than repeating the last pose to its end. An identity asked for is
  // kept.
  double rechooseSeconds = 3.0;
  double rememberSeconds = 10.0;     // a lost person is recognised again for this long
  double appearanceMatch = 0.45;     // Bhattacharyya distance below which two looks are one person
  double appearanceLoose = 0.7;      // ... or below this when clearly nearer than anybody else's
  int confirmFrames = 3;             // a newcomer gets an identity once seen in this many frames in a row
  // A frame that runs the detector does not also look at whom it found: they are followed from
  // the next frame on. A frame then costs one model run, not two (live use: latency is bounded by
  // the slower model, not by their sum), and a person found again comes a frame later.
  bool splitDetection = false;
};

// Where a tracker's time went, in seconds, and how many model runs: finding people (the detector,
// and the lite model's look at each detection nobody is tracked at), the chosen person's
// landmarks, and everybody else's (for benchmarks and the per-stage profile).
struct PeopleTrackerCosts {
  double detector = 0, chosen = 0, others = 0;  // others: their runs and their carrying (followOthersAt)
  int detectorRuns = 0, candidateRuns = 0, chosenRuns = 0, otherRuns = 0;
  int carried = 0;  // frames in which somebody else was carried by the image's motion
};

// What everybody but the chosen person does between the frames the model looks at him
// (PeopleTracker::followOthersAt).
enum class OthersBetweenRuns {
  Held,     // keeps his last landmarks: enough to keep him apart from the chosen person
  Carried,  // moves with the image (each landmark's optical flow): for an output that draws him
};

struct PeopleFrame {
  std::vector<PoseLandmarks> people;  // every person tracked in this frame, `person` set
  int chosen = -1;                    // index into people; -1: the chosen person is not seen
};

class PeopleTracker {
 public:
  // `files.landmarks`: the chosen person's model; `otherLandmarks`: everybody else's (lite).
  PeopleTracker(const BlazePoseFiles& files, const std::string& otherLandmarks, const PeopleTrackerOptions& options);
  PeopleFrame process(const cv::Mat& rgb, double seconds);
  void reset();
  // The chosen identity once decided (0 before).
  int chosenId() const { return chosenId_; }
  // Identities seen so far with the frames they were seen in and their last box.
  struct Seen {
    int frames = 0;
    double first = 0, last = 0;  // seconds
    cv::Rect2d box;              // where first seen
  };
  const std::map<int, Seen>& seen() const { return seen_; }
  int detections() const { return detections_; }
  const PeopleTrackerCosts& costs() const { return costs_; }
  // Everybody but the chosen person is looked at by the model `hz` times a second (0: every
  // frame), at a part of the cost. In the frames between, `Held`: they keep their last landmarks,
  // often enough to keep their identities and places, which keep the chosen person apart from
  // them (a skeleton stream, where only his landmarks go out); newcomers are then looked for at
  // twice detectEvery while he is in view. `Carried`: their landmarks move with the image, for an
  // output that draws everybody. Before the choice everybody is looked at every frame.
  void followOthersAt(double hz, OthersBetweenRuns between = OthersBetweenRuns::Held) {
    othersHz_ = hz;
    carryOthers_ = between == OthersBetweenRuns::Carried;
  }

 private:
  struct Track {
    int id = 0;
    RegionOfInterest next;
    cv::Rect2d box;
    cv::Mat appearance;  // normalised H-S histogram (CV_32F), empty until seen well
    std::vector<OneEuroFilter> filters;
    double lastSeen = 0;
    bool alive = true;
    double heightSum = 0;  // for `largest`
    int heightFrames = 0;
    int hits = 0;          // frames in a row seen
    PoseLandmarks raw;     // this frame's landmarks before the filters
    bool rawIsChosenModel = false;  // ... from the chosen person's model (not the lite one)
    bool chosenModelLost = false;   // the chosen model lost him in this frame (the lite one held him)
    PoseLandmarks last;             // the last landmarks given out (filtered)
    double lastLooked = -1e9;       // when the model last ran on him
    cv::Mat flowPatch;              // carried: the grey frame around him, for the flow into the next
    cv::Rect flowRect;              // ... where it was cut
  };
  Track& newTrack(double seconds);
  void confirm(Track& t, double seconds);
  bool choose(double seconds);
  PoseLandmarks runLandmarks(const cv::Mat& rgb, Track& t, double seconds);
  bool carry(const cv::Mat& rgb, const Track& t, PoseLandmarks& moved) const;
  void keepPatch(const cv::Mat& rgb, Track& t) const;
  bool isOther(const Track& t) const { return chosenId_ != 0 && t.id != 0 && t.id != chosenId_; }
  PoseDetector detector_;
  PoseLandmarker chosenModel_, otherModel_;
  bool chosenIsOther_ = false;  // one model file for both: the tracking run is the chosen one's
  PeopleTrackerOptions options_;
  std::deque<Track> tracks_;  // a deque: adding one keeps references to the others
  std::map<int, Seen> seen_;
  std::vector<OneEuroFilter> outputFilters_;  // the chosen person's full-model landmarks
  int outputId_ = 0;
  int nextId_ = 1, chosenId_ = 0, detections_ = 0;
  double lastDetection_ = -1e9, firstSeen_ = -1, chosenSeen_ = -1;
  double lastFrame_ = -1e9;  // the last frame's time (the next one is expected as far on)
  double othersHz_ = 0;
  bool carryOthers_ = false;
  PeopleTrackerCosts costs_;
};

// A person's look: hue-saturation histogram inside the polygon of shoulders, hips and knees
// (the clothes), empty when too little of it is in the frame.
cv::Mat appearanceOf(const cv::Mat& rgb, const PoseLandmarks& pose);
// Bhattacharyya distance of two looks (0 same, 1 unlike); 1 when either is empty.
double appearanceDistance(const cv::Mat& a, const cv::Mat& b);
// The box of a person's visible landmarks (frame pixels).
cv::Rect2d landmarkBox(const PoseLandmarks& pose, double minVisibility = 0.3);

}  // namespace at
