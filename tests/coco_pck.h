// PCK against a COCO-17 annotation: the fraction of the visible annotated joints whose estimate
// lies within `fraction` of the box's longer side (joints not found count as misses).
#pragma once

#include <algorithm>
#include <array>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

inline double cocoPck(const nlohmann::json& a, const std::array<Eigen::Vector2d, 17>& points,
                      const std::array<bool, 17>& found, double fraction) {
  const double size = std::max(a["bbox"][2].get<double>(), a["bbox"][3].get<double>());
  int visible = 0, close = 0;
  for (int j = 0; j < 17; ++j) {
    if (a["keypoints"][3 * j + 2].get<int>() == 0) continue;
    ++visible;
    const Eigen::Vector2d truth(a["keypoints"][3 * j].get<double>(), a["keypoints"][3 * j + 1].get<double>());
    close += found[j] && (points[j] - truth).norm() < fraction * size;
  }
  return visible ? static_cast<double>(close) / visible : 0;
}
