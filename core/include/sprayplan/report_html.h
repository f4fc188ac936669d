#pragma once
// report.html: what a coating engineer reads first. One self-contained file (no network, no
// script, every picture inline as a base64 PNG, every plot inline SVG), written beside the
// other outputs, with the PNGs also written as files:
// - pictures of the thickness (µm) and the relative error (%) from the front, obliquely, from
//   the back and of the region with the largest error between the samples (rendered with
//   surface_render.h on the coating map, colour_scale.h's fixed scales, with colour bars);
//   for distributed runs the patches on the part;
// - the key figures (errors over all, interior and dense points, spray time, transfer
//   efficiency, area inside the tolerance band, unreachable surface, warnings);
// - the error histogram, the objective against iteration per level and weighted round, and
//   for distributed runs the per-patch table.
// Where EGL cannot serve, the pictures are replaced by a note saying why; the rest is written.

#include <string>
#include <vector>

#include "sprayplan/colour_scale.h"
#include "sprayplan/outputs.h"
#include "sprayplan/planner.h"

namespace sprayplan {

struct ReportHtmlOptions {
  int width_px = 960;  // of each picture
  int height_px = 600;
  bool pictures = true;  // false: no rendering (the report says so)
};

struct ReportHtmlSummary {
  bool pictures = false;            // rendered
  std::string renderer;             // the GL renderer, or why there are no pictures
  std::vector<std::string> images;  // PNG file names written beside report.html
  double render_s = 0;              // rendering and PNG encoding, wall clock
  std::size_t bytes = 0;            // of report.html
};

/// The thickness scale of the report's pictures: 0 to twice the mean target over the coated
/// vertices of the coating map (colour_scale.h).
ColourScale report_thickness_scale(const PlanResult& result);

/// Writes dir/report.html and its PNGs (dir must exist). Error(kEnvironment) when a file cannot
/// be written; an EGL failure is not an error (the report carries the note).
ReportHtmlSummary write_report_html(const std::string& dir, const PlanResult& result, const RunInfo& info,
                                    const ReportHtmlOptions& options = {});

}  // namespace sprayplan
