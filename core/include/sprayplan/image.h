#pragma once
// An 8-bit RGB raster and its PNG encoding (for report.html, which embeds the PNGs as base64,
// and the PNG files written beside it).

#include <cstdint>
#include <string>
#include <vector>

#include "sprayplan/colour_scale.h"

namespace sprayplan {

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // width·height·3 bytes, rows top to bottom

  Image() = default;
  Image(int w, int h, Rgb fill);
  Rgb at(int x, int y) const;
  void set(int x, int y, Rgb c);
};

/// The PNG file's bytes (8-bit RGB, no interlace; zlib at its default level).
std::string encode_png(const Image& image);

/// Writes encode_png(image) atomically; Error(kEnvironment) naming the path when it cannot.
void write_png(const std::string& path, const Image& image);

/// Standard base64 (RFC 4648, with padding), for data: URLs.
std::string base64(const std::string& bytes);

}  // namespace sprayplan
