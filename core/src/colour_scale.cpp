#include "sprayplan/colour_scale.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace sprayplan {

Rgb ColourScale::rgb(double v) const {
  if (colours.empty()) return {0, 0, 0};
  if (classes) {
    size_t k = 0;
    while (k < bounds.size() && v >= bounds[k]) ++k;
    return colours[std::min(k, colours.size() - 1)];
  }
  if (!std::isfinite(v)) v = lo;
  if (colours.size() == 1) return colours[0];
  const double t = std::clamp((v - lo) / (hi - lo), 0.0, 1.0) * static_cast<double>(colours.size() - 1);
  const size_t k = std::min(static_cast<size_t>(t), colours.size() - 2);
  const double f = t - static_cast<double>(k);
  Rgb c{};
  for (int i = 0; i < 3; ++i)
    c[i] = static_cast<std::uint8_t>(std::lround((1 - f) * colours[k][i] + f * colours[k + 1][i]));
  return c;
}

ColourScale error_scale() {
  // Strings moved in: assigning a literal trips GCC 12's -Wrestrict false positive at -O3.
  ColourScale s;
  s.name = std::string("error");
  s.unit = std::string("%");
  s.classes = true;
  s.bounds = {-0.2, -0.1, -0.05, -0.02, -0.01, -0.005, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2};
  // ColorBrewer RdBu (11 classes) with one lighter tint on each side for 0.5–1 %.
  s.colours = {{5, 48, 97},     {33, 102, 172},  {67, 147, 195},  {146, 197, 222}, {209, 229, 240},
               {232, 241, 247}, {247, 247, 247}, {252, 236, 226}, {253, 219, 199}, {244, 165, 130},
               {214, 96, 77},   {178, 24, 43},   {103, 0, 31}};
  s.label_factor = 100;
  return s;
}

ColourScale thickness_scale(double reference_target_mm) {
  ColourScale s;
  s.name = std::string("thickness");
  s.unit = std::string("µm");
  s.hi = 2 * (reference_target_mm > 0 ? reference_target_mm : 1.0);
  // viridis at 9 evenly spaced points (matplotlib's table).
  s.colours = {{68, 1, 84},    {71, 44, 122}, {59, 81, 139},  {44, 113, 142}, {33, 144, 141},
               {39, 173, 129}, {92, 200, 99}, {170, 220, 50}, {253, 231, 37}};
  s.label_factor = 1000;
  return s;
}

std::string hex(const Rgb& c) {
  char b[8];
  std::snprintf(b, sizeof b, "#%02x%02x%02x", c[0], c[1], c[2]);
  return b;
}

const std::vector<Rgb>& category_colours() {
  // ColorBrewer Set3/Paired mix: distinguishable and none of them magenta.
  static const std::vector<Rgb> c = {{31, 120, 180},  {51, 160, 44},   {227, 26, 28},   {255, 127, 0},
                                     {106, 61, 154},  {177, 89, 40},   {166, 206, 227}, {178, 223, 138},
                                     {251, 154, 153}, {253, 191, 111}, {202, 178, 214}, {255, 255, 153}};
  return c;
}

}  // namespace sprayplan
