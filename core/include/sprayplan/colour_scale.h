#pragma once
// The fixed colour scales of every picture sprayplan makes (report.html, coating.ply): the same
// value always gets the same colour, whatever the run, so two reports can be compared by eye.
//
// - Error map: the relative error e = (A − S)/S in classes with fixed bounds at ±0.5, 1, 2, 5,
//   10 and 20 % (RdBu, ColorBrewer): white within ±0.5 %, reds thicker than target, blues
//   thinner; beyond ±20 % the darkest class.
// - Thickness map: A in µm, continuous (viridis) from 0 to twice the reference target (the mean
//   target over the coated surface), saturating above: the target itself is the middle colour.
// - Surface that no gun reaches, masked surface and the back side of a sheet (the side that is
//   not coated) have colours of their own that neither scale uses.
// docs/report.md shows and explains them.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace sprayplan {

using Rgb = std::array<std::uint8_t, 3>;

/// A colour scale: either classes (bounds b_0 < … < b_{n−1}, n + 1 colours: below b_0, between
/// consecutive bounds, from b_{n−1} up) or a continuous ramp (colours evenly spaced over
/// [lo, hi], linear between them, clamped outside).
struct ColourScale {
  std::string name;  // "error" or "thickness"
  std::string unit;  // what the legend labels: "%" or "µm"
  bool classes = false;
  std::vector<double> bounds;  // classes: the bounds, in the value's own unit (fraction, mm)
  double lo = 0, hi = 1;       // continuous: the range, in the value's own unit
  std::vector<Rgb> colours;
  double label_factor = 1;  // value -> legend unit (100 for %, 1000 for µm from mm)

  Rgb rgb(double value) const;
};

/// The relative-error classes above (values are fractions).
ColourScale error_scale();
/// Thickness in mm from 0 to 2·reference_target_mm, labelled in µm.
ColourScale thickness_scale(double reference_target_mm);

/// Colours that no scale uses.
constexpr Rgb kUnreachableColour{214, 0, 214};  // magenta: no admissible gun coats it
constexpr Rgb kMaskedColour{40, 40, 40};        // near black: masked, must stay bare
constexpr Rgb kBackSideColour{184, 168, 138};   // tan: the uncoated side of a sheet
constexpr Rgb kBackgroundColour{255, 255, 255};

/// "#rrggbb".
std::string hex(const Rgb& c);

/// Twelve well separated colours for categories (the patches of a distributed run).
const std::vector<Rgb>& category_colours();

}  // namespace sprayplan
