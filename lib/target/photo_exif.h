// A photo's focal length from its EXIF data (libexif), for uncalibrated photos: a phone writes
// the 35 mm equivalent, which with the image size gives the focal length in pixels. Without it
// the target step assumes a field of view (fit/view_fit's default).
#pragma once

#include <cstddef>
#include <optional>
#include <string>

namespace at {

// Focal length in pixels for an image of width x height pixels (as decoded, either orientation):
// from FocalLengthIn35mmFilm, else from FocalLength and the focal plane resolution. Nothing when
// the file has no EXIF, no such tags, or implausible values. Never throws on malformed data.
std::optional<double> exifFocalPixels(const std::string& path, int width, int height);
// The same from the bytes of a JPEG file (or of a bare EXIF block).
std::optional<double> exifFocalPixelsFromData(const unsigned char* data, std::size_t size, int width, int height);

}  // namespace at
