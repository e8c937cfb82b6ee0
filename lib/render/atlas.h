// Body-part colours and the default texture atlas: until a target's texture exists, every part
// gets its colour with a checker pattern on it, so UV errors show as broken or stretched squares.
#pragma once

#include <array>
#include <cstdint>

#include <opencv2/core.hpp>

#include "body/body_model.h"

namespace at {

// One RGB colour per body part (left parts warm, right parts cool), shared by every picture.
std::array<std::uint8_t, 3> partColour(BodyPart p);

// RGBA atlas, `size` x `size`, row 0 at v = 1 (the top of UV space, OBJ convention).
cv::Mat defaultPartAtlas(const BodyModel& m, int size = 1024, int checkerTexels = 32);

// The part of each render triangle: its last vertex's (OpenGL's provoking vertex, used by the
// renderer's flat part attribute), so atlas, part colours and IUV agree.
BodyPart triangleBodyPart(const BodyModel& m, int triangle);

}  // namespace at
