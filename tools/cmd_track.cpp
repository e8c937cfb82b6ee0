// actiontransfer track VIDEO: the people poseestimate finds and follows in a video, with their
// numbers (what person= and --person take), the frames they are seen in and where, and a picture
// with their numbers to choose from.
#include <gst/gst.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cli.h"
#include "perception/people_tracker.h"
#include "pipeline_watch.h"
#include "posemeta.h"
#include "render/pose_overlay.h"

namespace {

const char* kTrackUsage =
    "Usage: actiontransfer track VIDEO [--picture OUT.png] [--person P] [--pose-model M]\n"
    "\n"
    "Lists the people found in a video with the numbers poseestimate gives them (the numbers\n"
    "'transfer --person' and 'poseestimate person=' take): the frames each is seen in, their box\n"
    "where first seen, and whom the skeleton stream follows.\n"
    "\n"
    "Options:\n"
    "  --picture FILE   save the frame that shows the most people (the earliest such), each with\n"
    "                   their number (PNG or JPEG by the name)\n"
    "  --person P       largest (default), a number, or x,y: whom to mark as followed\n"
    "  --pose-model M   lite, full (default) or heavy\n"
    "\n"
    "Example:\n"
    "  actiontransfer track two_dancers.mp4 --picture people.png\n"
    "  actiontransfer transfer --target me.target --motion two_dancers.mp4 --person 2 -o me.mp4\n";

struct PersonSeen {
  int frames = 0, first = -1, last = -1, followed = 0;
  cv::Rect2d box;
};

}  // namespace

int cmdTrack(int argc, char** argv) {
  const Args a = parseArgs(argc, argv, 2, {"--picture", "--person", "--pose-model"}, {}, kTrackUsage, true);
  if (a.positional.size() != 1) usageError("track takes one video", kTrackUsage);
  const std::string video = a.positional[0], picture = a.get("--picture"), person = a.get("--person", "largest");
  const std::string model = a.get("--pose-model", "full");
  if (model != "lite" && model != "full" && model != "heavy") usageError("--pose-model: lite, full or heavy", kTrackUsage);
  try {
    at::PersonChoice::parse(person);
  } catch (const std::invalid_argument& e) {
    usageError(std::string("--") + e.what(), kTrackUsage);
  }
  if (!picture.empty()) {
    const std::string ext = std::filesystem::path(picture).extension().string();
    if (ext != ".png" && ext != ".jpg" && ext != ".jpeg") usageError("--picture: a .png or .jpg name", kTrackUsage);
  }
  if (!std::filesystem::exists(video)) throw std::runtime_error(video + ": no such file");
  if (std::filesystem::is_regular_file(video) && std::filesystem::file_size(video) == 0) throw PipelineFailure(video + ": empty file");
  OutputFile output(picture.empty() ? "/dev/null" : picture, {video});  // the place checked before any work

  FramePuller frames("filesrc name=input location=\"" + video +
                         "\" ! decodebin name=decode ! videoconvert ! video/x-raw,format=RGB ! poseestimate model=" + model +
                         " person=\"" + person + "\"",
                     video);
  std::map<int, PersonSeen> people;
  cv::Mat frame, best;
  std::vector<at::PoseLandmarks> bestPeople;
  int bestChosen = 0, count = 0;
  Progress progress;
  while (true) {
    std::vector<at::PoseLandmarks> here;
    int chosen = 0;
    const bool more = frames.pull(frame, [&](GstBuffer* b) {
      if (const AtPoseMeta* m = at_buffer_get_pose_meta(b)) {
        if (m->people) here = *m->people;
        if (m->pose && m->pose->found) chosen = m->pose->person;
      }
    });
    if (!more) break;
    for (const at::PoseLandmarks& p : here) {
      PersonSeen& s = people[p.person];
      if (s.frames++ == 0) s.first = count, s.box = at::landmarkBox(p);
      s.last = count;
      s.followed += p.person == chosen;
    }
    if (!picture.empty() && here.size() > bestPeople.size()) {
      best = frame.clone();
      bestPeople = here;
      bestChosen = chosen;
    }
    ++count;
    if (count % 30 == 0) progress.update(std::to_string(count) + " frames", -1);
  }
  progress.finish();
  if (count == 0) throw PipelineFailure(video + ": no video frames (empty, truncated or damaged?)");
  std::printf("%s: %d frames, %zu %s\n", video.c_str(), count, people.size(), people.size() == 1 ? "person" : "people");
  if (!people.empty()) std::printf("person  frames  first   last  followed  box where first seen (x,y wxh)\n");
  for (const auto& [id, s] : people)
    std::printf("%6d  %6d  %5d  %5d  %8d  %.0f,%.0f %.0fx%.0f\n", id, s.frames, s.first, s.last, s.followed, s.box.x, s.box.y,
                s.box.width, s.box.height);
  if (!picture.empty()) {
    if (best.empty()) {
      printWarning("nobody found: no picture written");
    } else {
      at::PoseOverlayStyle style;
      style.mask = false;
      at::drawPeopleOverlay(best, bestPeople, bestChosen, style);
      cv::Mat bgr;
      cv::cvtColor(best, bgr, cv::COLOR_RGB2BGR);
      std::vector<unsigned char> bytes;  // encoded by the name's extension, written under the temporary name
      cv::imencode(std::filesystem::path(picture).extension().string(), bgr, bytes);
      std::ofstream out(output.writePath(), std::ios::binary);
      out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
      if (!out.flush()) throw PipelineFailure(picture + ": cannot write the picture");
      out.close();
      output.commit();
      std::printf("%s: the frame with the most people, numbered\n", picture.c_str());
    }
  }
  return 0;
}

const char* trackUsage() { return kTrackUsage; }
