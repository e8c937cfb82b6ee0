// Our JSON skeleton-sequence format (documented in docs/formats.md):
// {"format": "actiontransfer.skeleton", "version": 1, "layout": "smpl-24", "space": "world",
//  "fps": 120, "joints": ["pelvis", ...], "frames": [[[x, y, z, confidence], ...], ...]}
// The writer emits it piece by piece so an encoder can stream it.
#pragma once

#include <string>

#include "skeleton/skeleton.h"

namespace at {

std::string jsonSequenceHeader(const JointLayout& layout, SkeletonSpace space, double fps);
// One frame; `first` says whether it is the first (no leading comma).
std::string jsonSequenceFrame(const Skeleton& frame, bool first);
std::string jsonSequenceFooter();

// Parses a whole JSON document; throws InputError naming the source and line or frame.
SkeletonSequence parseJsonSequence(const std::string& text, const std::string& sourceName);

}  // namespace at
