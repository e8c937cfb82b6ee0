// NumPy .npz archives (a zip of .npy arrays, read and written with libzip): what SMPL model files
// are. Values are held as doubles whatever the stored dtype; C order.
#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <vector>

namespace at {

struct NpyArray {
  std::vector<std::size_t> shape;
  std::vector<double> values;  // row-major (C order)
  std::size_t size() const;
};

// Throws InputError naming the file (and the array) for anything unreadable.
std::map<std::string, NpyArray> readNpz(const std::string& path);
// One .npy array from its bytes; `where` names it in errors.
NpyArray parseNpy(const std::string& bytes, const std::string& where);
// Writes float64 arrays (a test and export helper).
void writeNpz(const std::string& path, const std::map<std::string, NpyArray>& arrays);

}  // namespace at
