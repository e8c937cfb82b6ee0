#include "target/photo_exif.h"

#include <cmath>
#include <fstream>
#include <iterator>
#include <vector>

#include <libexif/exif-data.h>

namespace at {

namespace {

std::optional<double> fromExif(ExifData* exif, int width, int height) {
  if (!exif || width <= 0 || height <= 0) return std::nullopt;
  const ExifByteOrder order = exif_data_get_byte_order(exif);
  const double diagonal = std::hypot(width, height);
  std::optional<double> focal;
  // The 35 mm equivalent: the focal length a 36 x 24 mm frame (diagonal 43.27 mm) would need for
  // the same field of view; scaled by the diagonals, so the image's orientation does not matter.
  if (ExifEntry* e = exif_data_get_entry(exif, EXIF_TAG_FOCAL_LENGTH_IN_35MM_FILM);
      e && e->format == EXIF_FORMAT_SHORT && e->components >= 1 && e->size >= 2) {
    const double f35 = exif_get_short(e->data, order);
    if (f35 >= 8 && f35 <= 2000) focal = f35 * diagonal / std::hypot(36.0, 24.0);
  }
  if (!focal) {
    // The true focal length over the sensor's pixel pitch (focal plane resolution per unit).
    ExifEntry* f = exif_data_get_entry(exif, EXIF_TAG_FOCAL_LENGTH);
    ExifEntry* xres = exif_data_get_entry(exif, EXIF_TAG_FOCAL_PLANE_X_RESOLUTION);
    ExifEntry* unit = exif_data_get_entry(exif, EXIF_TAG_FOCAL_PLANE_RESOLUTION_UNIT);
    if (f && xres && f->format == EXIF_FORMAT_RATIONAL && xres->format == EXIF_FORMAT_RATIONAL && f->size >= 8 &&
        xres->size >= 8) {
      const ExifRational fr = exif_get_rational(f->data, order), xr = exif_get_rational(xres->data, order);
      double mmPerUnit = 25.4;  // inches, EXIF's default
      if (unit && unit->format == EXIF_FORMAT_SHORT && unit->size >= 2) {
        const int u = exif_get_short(unit->data, order);
        mmPerUnit = u == 3 ? 10.0 : u == 4 ? 1.0 : u == 5 ? 0.001 : 25.4;
      }
      if (fr.denominator && xr.denominator) {
        const double mm = static_cast<double>(fr.numerator) / fr.denominator;
        const double pixelsPerMm = static_cast<double>(xr.numerator) / xr.denominator / mmPerUnit;
        // The resolution is for the sensor's full width, which the image may have been scaled from.
        ExifEntry* pw = exif_data_get_entry(exif, EXIF_TAG_PIXEL_X_DIMENSION);
        double scale = 1.0;
        if (pw && pw->size >= 2) {
          const double original = pw->format == EXIF_FORMAT_LONG && pw->size >= 4 ? exif_get_long(pw->data, order)
                                  : pw->format == EXIF_FORMAT_SHORT              ? exif_get_short(pw->data, order)
                                                                                 : 0;
          if (original > 0) scale = std::max(width, height) / original;
        }
        const double px = mm * pixelsPerMm * scale;
        if (mm > 0.5 && mm < 2000 && px > 0) focal = px;
      }
    }
  }
  // A field of view between about 5 and 150 degrees across the diagonal, or nothing.
  if (focal && (*focal < 0.13 * diagonal || *focal > 11.5 * diagonal)) focal.reset();
  return focal;
}

}  // namespace

std::optional<double> exifFocalPixelsFromData(const unsigned char* data, std::size_t size, int width, int height) {
  if (!data || size == 0 || size > (1u << 30)) return std::nullopt;
  ExifData* exif = exif_data_new_from_data(data, static_cast<unsigned int>(size));
  const std::optional<double> f = fromExif(exif, width, height);
  if (exif) exif_data_unref(exif);
  return f;
}

std::optional<double> exifFocalPixels(const std::string& path, int width, int height) {
  ExifData* exif = exif_data_new_from_file(path.c_str());
  const std::optional<double> f = fromExif(exif, width, height);
  if (exif) exif_data_unref(exif);
  return f;
}

}  // namespace at
