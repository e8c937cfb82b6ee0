// Camera calibration files in the OpenCV / Pose2Sim TOML form: one table per camera with
// `size` [w, h], `matrix` (K), `distortions`, `rotation` (Rodrigues, world to camera),
// `translation` (metres), `fisheye`. Other tables (Pose2Sim's [metadata]) are skipped.
#pragma once

#include <string>
#include <vector>

#include "common/camera.h"

namespace at {

struct CalibratedCamera {
  std::string name;
  Camera camera;
  std::vector<double> distortion;  // OpenCV's k1, k2, p1, p2[, k3...]
  bool fisheye = false;
};

// Throws InputError naming the file and the camera or key that is wrong.
std::vector<CalibratedCamera> readCalibration(const std::string& path);

// Cameras of a Z-up calibration (a lab frame, floor at Z = 0: Pose2Sim, most rigs) re-expressed in
// our Y-up world the way OpenSim and Pose2Sim's TRC files do: x = Y_lab, y = Z_lab, z = X_lab,
// so that motion read from such a TRC is in the cameras' world.
void calibrationToYUp(std::vector<CalibratedCamera>& cameras);
// The camera of that name; throws InputError listing the names there are.
const CalibratedCamera& calibratedCamera(const std::vector<CalibratedCamera>& cameras, const std::string& name,
                                         const std::string& source);

}  // namespace at
