#include "sprayplan/report_html.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <sstream>

#include "sprayplan/atomic_file.h"
#include "sprayplan/colour_scale.h"
#include "sprayplan/error.h"
#include "sprayplan/image.h"
#include "sprayplan/stopwatch.h"
#include "sprayplan/surface_render.h"

namespace sprayplan {

namespace {

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&':
        o += "&amp;";
        break;
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string pct(double fraction, const char* f = "%.3f") { return fmt(f, 100 * fraction); }

/// 1, 2 or 5 × 10^k at or above x.
double nice_ceil(double x) {
  if (!(x > 0)) return 1;
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= x * (1 - 1e-12)) return m * p;
  return 10 * p;
}

/// A number for an axis label: no more digits than the step needs.
std::string tick_label(double v, double step) {
  const int digits = std::clamp(static_cast<int>(std::ceil(-std::log10(step) + 1e-9)), 0, 6);
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, std::abs(v) < step * 1e-9 ? 0.0 : v);
  return b;
}

// ---- SVG plots ---------------------------------------------------------------------------

struct Frame {
  double x0, x1, y0, y1;  // data ranges
  int w = 720, h = 300, left = 64, right = 16, top = 16, bottom = 44;
  double X(double x) const { return left + (x - x0) / (x1 - x0) * (w - left - right); }
  double Y(double y) const { return h - bottom - (y - y0) / (y1 - y0) * (h - top - bottom); }
};

std::string axes(const Frame& f, const std::string& xlabel, const std::string& ylabel, double xstep, double ystep,
                 bool log_y = false) {
  std::ostringstream s;
  s << "<rect x='" << f.left << "' y='" << f.top << "' width='" << f.w - f.left - f.right << "' height='"
    << f.h - f.top - f.bottom << "' fill='none' stroke='#888'/>";
  for (double x = std::ceil(f.x0 / xstep) * xstep; x <= f.x1 + 1e-9 * xstep; x += xstep)
    s << "<line x1='" << f.X(x) << "' x2='" << f.X(x) << "' y1='" << f.h - f.bottom << "' y2='" << f.h - f.bottom + 4
      << "' stroke='#888'/><text x='" << f.X(x) << "' y='" << f.h - f.bottom + 16 << "' text-anchor='middle'>"
      << tick_label(x, xstep) << "</text>";
  for (double y = std::ceil(f.y0 / ystep) * ystep; y <= f.y1 + 1e-9 * ystep; y += ystep) {
    const std::string label = log_y ? "1e" + tick_label(y, 1) : tick_label(y, ystep);
    s << "<line x1='" << f.left - 4 << "' x2='" << f.left << "' y1='" << f.Y(y) << "' y2='" << f.Y(y)
      << "' stroke='#888'/><text x='" << f.left - 6 << "' y='" << f.Y(y) + 4 << "' text-anchor='end'>" << label
      << "</text>";
  }
  s << "<text x='" << (f.left + f.w - f.right) / 2 << "' y='" << f.h - 6 << "' text-anchor='middle'>" << esc(xlabel)
    << "</text><text transform='translate(14," << (f.top + f.h - f.bottom) / 2 << ") rotate(-90)' text-anchor='middle'>"
    << esc(ylabel) << "</text>";
  return s.str();
}

std::string svg_open(const Frame& f, const std::string& title) {
  std::ostringstream s;
  s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << f.w << "' height='" << f.h << "' viewBox='0 0 " << f.w
    << " " << f.h << "' font-family='sans-serif' font-size='11' role='img'><title>" << esc(title) << "</title>";
  return s.str();
}

struct Series {
  std::string label;
  const Eigen::VectorXd* error;
  const std::vector<std::uint8_t>* counted;
};

std::vector<std::uint8_t> coated(const EvaluatedPoints& e) {
  std::vector<std::uint8_t> c(static_cast<size_t>(e.points.size()), 0);
  for (size_t i = 0; i < c.size(); ++i)
    c[i] = (i >= e.reachable.size() || e.reachable[i]) && !(i < e.masked.size() && e.masked[i]);
  return c;
}

std::string histogram_svg(const PlanResult& r) {
  const std::vector<std::uint8_t> cs = coated(r.samples), cd = coated(r.dense);
  std::vector<Series> series;
  if (r.dense.points.size() > 0) series.push_back({"dense points", &r.dense.rel_error, &cd});
  series.push_back({"samples", &r.samples.rel_error, &cs});
  double m = 0;
  for (const Series& s : series)
    for (Index i = 0; i < s.error->size(); ++i)
      if ((*s.counted)[static_cast<size_t>(i)]) m = std::max(m, std::abs((*s.error)[i]));
  const double range = nice_ceil(std::max(100 * m, 0.05));  // percent
  constexpr int kBins = 50;
  std::vector<std::vector<double>> share(series.size(), std::vector<double>(kBins, 0));
  double ymax = 0;
  for (size_t k = 0; k < series.size(); ++k) {
    Index n = 0;
    for (Index i = 0; i < series[k].error->size(); ++i) {
      if (!(*series[k].counted)[static_cast<size_t>(i)]) continue;
      const double e = 100 * (*series[k].error)[i];
      const int b = std::clamp(static_cast<int>(std::floor((e + range) / (2 * range) * kBins)), 0, kBins - 1);
      share[k][b] += 1, ++n;
    }
    for (double& v : share[k]) v = n > 0 ? 100 * v / n : 0, ymax = std::max(ymax, v);
  }
  Frame f{-range, range, 0, nice_ceil(std::max(ymax, 1e-3) * 1.05)};
  std::ostringstream s;
  s << svg_open(f, "error histogram");
  const double bw = 2 * range / kBins;
  for (int b = 0; b < kBins; ++b) {
    const double x = -range + b * bw, v = share[0][b];
    const Rgb c = error_scale().rgb((x + 0.5 * bw) / 100);
    if (v > 0)
      s << "<rect x='" << f.X(x) << "' y='" << f.Y(v) << "' width='" << f.X(x + bw) - f.X(x) << "' height='"
        << f.Y(0) - f.Y(v) << "' fill='" << hex(c) << "' stroke='#555' stroke-width='0.5'/>";
  }
  if (series.size() > 1) {
    s << "<polyline fill='none' stroke='#e6550d' stroke-width='1.5' points='";
    for (int b = 0; b < kBins; ++b) {
      const double x = -range + b * bw;
      s << f.X(x) << "," << f.Y(share[1][b]) << " " << f.X(x + bw) << "," << f.Y(share[1][b]) << " ";
    }
    s << "'/>";
  }
  const double tol = r.options.tolerance_pct;
  for (double t : {-tol, tol})
    if (std::abs(t) < range)
      s << "<line x1='" << f.X(t) << "' x2='" << f.X(t) << "' y1='" << f.top << "' y2='" << f.h - f.bottom
        << "' stroke='#333' stroke-dasharray='4 3'/>";
  s << axes(f, "relative error (A − S)/S, % (reachable coated points)", "share of points, %", range / 5,
            nice_ceil(f.y1 / 5));
  s << "<text x='" << f.w - f.right - 4 << "' y='" << f.top + 14 << "' text-anchor='end'>bars: " << esc(series[0].label)
    << (series.size() > 1 ? "; orange line: samples" : "")
    << (std::abs(tol) < range ? "; dashed: ±" + fmt("%g", tol) + " % tolerance" : "") << "</text></svg>";
  return s.str();
}

struct Stage {
  std::string label;
  const std::vector<double>* z;
};

std::string convergence_svg(const std::vector<Stage>& stages) {
  double n = 0, lo = 1e300, hi = -1e300;
  for (const Stage& st : stages) {
    n += static_cast<double>(st.z->size());
    for (double z : *st.z)
      if (z > 0 && std::isfinite(z)) lo = std::min(lo, std::log10(z)), hi = std::max(hi, std::log10(z));
  }
  if (!(hi >= lo)) return "<p>No objective history was recorded (no solver ran).</p>";
  lo = std::floor(lo), hi = std::max(lo + 1, std::ceil(hi));
  Frame f{0, std::max(1.0, n), lo, hi};
  f.h = 320;
  std::ostringstream s;
  s << svg_open(f, "objective against iteration");
  const std::vector<Rgb>& colours = category_colours();
  double x = 0;
  int k = 0;
  std::ostringstream legend;
  for (const Stage& st : stages) {
    if (st.z->empty()) continue;
    const std::string c = hex(colours[static_cast<size_t>(k) % colours.size()]);
    s << "<line x1='" << f.X(x) << "' x2='" << f.X(x) << "' y1='" << f.top << "' y2='" << f.h - f.bottom
      << "' stroke='#ccc'/><polyline fill='none' stroke='" << c << "' stroke-width='1.5' points='";
    for (size_t i = 0; i < st.z->size(); ++i) {
      const double z = (*st.z)[i];
      if (z > 0 && std::isfinite(z)) s << f.X(x + static_cast<double>(i)) << "," << f.Y(std::log10(z)) << " ";
    }
    s << "'/>";
    legend << "<rect x='" << f.w - f.right - 170 << "' y='" << f.top + 6 + 14 * k << "' width='10' height='10' fill='"
           << c << "'/><text x='" << f.w - f.right - 156 << "' y='" << f.top + 15 + 14 * k << "'>" << esc(st.label)
           << " (" << st.z->size() - 1 << " it.)</text>";
    x += static_cast<double>(st.z->size());
    ++k;
  }
  s << legend.str();
  s << axes(f, "iteration (stages one after another)", "objective Z (log scale)", nice_ceil(f.x1 / 8), 1, true);
  s << "</svg>";
  return s.str();
}

std::string colour_bar_svg(const ColourScale& sc) {
  const int w = 720, h = 52, left = 20, right = 20, bar = 18;
  std::ostringstream s;
  s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << w << "' height='" << h << "' font-family='sans-serif' "
    << "font-size='11' role='img'><title>colour scale: " << esc(sc.name) << "</title>";
  const double span = w - left - right;
  if (sc.classes) {
    const size_t n = sc.colours.size();
    for (size_t k = 0; k < n; ++k)
      s << "<rect x='" << left + span * k / n << "' y='4' width='" << span / n + 0.5 << "' height='" << bar
        << "' fill='" << hex(sc.colours[k]) << "'/>";
    for (size_t k = 0; k < sc.bounds.size(); ++k)
      s << "<text x='" << left + span * (k + 1) / n << "' y='" << bar + 18 << "' text-anchor='middle'>"
        << fmt("%+g", sc.bounds[k] * sc.label_factor) << "</text>";
  } else {
    for (int k = 0; k < 120; ++k) {
      const double v = sc.lo + (sc.hi - sc.lo) * (k + 0.5) / 120;
      s << "<rect x='" << left + span * k / 120 << "' y='4' width='" << span / 120 + 0.5 << "' height='" << bar
        << "' fill='" << hex(sc.rgb(v)) << "'/>";
    }
    for (int k = 0; k <= 4; ++k)
      s << "<text x='" << left + span * k / 4 << "' y='" << bar + 18 << "' text-anchor='"
        << (k == 0   ? "start"
            : k == 4 ? "end"
                     : "middle")
        << "'>" << (k == 4 ? "≥ " : "") << fmt("%.4g", (sc.lo + (sc.hi - sc.lo) * k / 4) * sc.label_factor)
        << "</text>";
  }
  s << "<rect x='" << left << "' y='4' width='" << span << "' height='" << bar << "' fill='none' stroke='#555'/>";
  s << "<text x='" << w / 2 << "' y='" << h - 2 << "' text-anchor='middle'>" << esc(sc.name) << ", " << esc(sc.unit)
    << "</text></svg>";
  return s.str();
}

std::string swatch(const Rgb& c, const std::string& label) {
  return "<span class='sw' style='background:" + hex(c) + "'></span>" + esc(label) + " ";
}

// ---- pictures ---------------------------------------------------------------------------

/// The workpiece face that each face of the coating map shows, by patch: the patch of a sample
/// on its workpiece face, else of the nearest face reached across edges.
std::vector<Index> map_face_patches(const PlanResult& r) {
  const Index nf = r.mesh.num_faces();
  std::vector<Index> patch(static_cast<size_t>(nf), -1);
  const auto& sp = r.additions.sample_region;
  for (Index i = 0; i < r.samples.points.size() && static_cast<size_t>(i) < sp.size(); ++i) {
    const Index f = r.samples.points.face[static_cast<size_t>(i)];
    if (f >= 0 && f < nf && patch[static_cast<size_t>(f)] < 0)
      patch[static_cast<size_t>(f)] = sp[static_cast<size_t>(i)];
  }
  std::deque<Index> queue;
  for (Index f = 0; f < nf; ++f)
    if (patch[static_cast<size_t>(f)] >= 0) queue.push_back(f);
  while (!queue.empty()) {
    const Index f = queue.front();
    queue.pop_front();
    for (int k = 0; k < 3; ++k) {
      const Index g = r.topology.face_neighbors.rows() == nf ? r.topology.face_neighbors(f, k) : -1;
      if (g >= 0 && patch[static_cast<size_t>(g)] < 0)
        patch[static_cast<size_t>(g)] = patch[static_cast<size_t>(f)], queue.push_back(g);
    }
  }
  std::vector<Index> out(r.coating_map.face_parent.size(), 0);
  for (size_t t = 0; t < out.size(); ++t)
    out[t] = std::max<Index>(0, patch[static_cast<size_t>(r.coating_map.face_parent[t])]);
  return out;
}

void ring(Image& im, const Eigen::Vector2d& c, double radius) {
  for (int a = 0; a < 720; ++a) {
    const double t = a * 3.14159265358979323846 / 360;
    for (double dr = -1.5; dr <= 1.5; dr += 0.5) {
      const int x = static_cast<int>(std::lround(c.x() + (radius + dr) * std::cos(t)));
      const int y = static_cast<int>(std::lround(c.y() + (radius + dr) * std::sin(t)));
      im.set(x, y, std::abs(dr) > 1 ? Rgb{255, 255, 255} : Rgb{0, 0, 0});
    }
  }
}

struct Picture {
  std::string file, caption;
  std::string png;
};

struct Worst {
  bool found = false;
  Eigen::Vector3d position, normal;
  double error = 0;
  std::string set;
};

Worst worst_point(const PlanResult& r) {
  Worst w;
  for (const EvaluatedPoints* e : {&r.dense, &r.samples}) {
    if (e->points.size() == 0) continue;
    const std::vector<std::uint8_t> c = coated(*e);
    for (Index i = 0; i < e->points.size(); ++i)
      if (c[static_cast<size_t>(i)] && (!w.found || std::abs(e->rel_error[i]) > std::abs(w.error))) {
        w.found = true;
        w.error = e->rel_error[i];
        w.position = e->points.position.row(i).transpose();
        w.normal = e->points.normal.row(i).transpose();
      }
    if (w.found) {
      w.set = e == &r.dense ? "dense point" : "sample";
      break;
    }
  }
  return w;
}

double reference_target(const PlanResult& r) {
  const CoatingMap& c = r.coating_map;
  double sum = 0;
  Index n = 0;
  for (Index v = 0; v < c.target_mm.size(); ++v)
    if (c.target_mm[v] > 0) sum += c.target_mm[v], ++n;
  return n > 0 ? sum / n : r.options.target_mm;
}

std::vector<Picture> render_pictures(const PlanResult& r, const ReportHtmlOptions& o, ReportHtmlSummary& summary,
                                     const Worst& worst) {
  std::vector<Picture> pics;
  const CoatingMap& c = r.coating_map;
  if (c.mesh.num_faces() == 0) {
    summary.renderer = "no pictures: the run has no coating map";
    return pics;
  }
  SurfaceRenderOptions ro;
  ro.width_px = o.width_px;
  ro.height_px = o.height_px;
  ro.egl.threads = 1;
  SurfaceRenderer renderer(c.mesh, ro);
  summary.renderer = renderer.description();
  std::vector<std::uint8_t> unreachable(c.reachable.size());
  for (size_t i = 0; i < unreachable.size(); ++i) unreachable[i] = !c.reachable[i] && !c.masked[i];
  const ColourScale thick = thickness_scale(reference_target(r)), err = error_scale();
  std::vector<SurfaceView> views = overview_views(c.mesh, o.width_px, o.height_px);
  if (worst.found) {
    SurfaceView v;
    v.name = "worst";
    v.centre = worst.position;
    v.toward_camera = worst.normal;
    v.up = views.empty() ? worst.normal.unitOrthogonal() : views[0].up;
    v.half_width_mm = std::max(2.5 * r.options.footprint_radius_mm(), 25.0);
    v.clip_front_mm = v.half_width_mm;
    views.push_back(v);
  }
  auto add = [&](Image im, const std::string& file, const std::string& caption, const SurfaceView& v) {
    if (v.name == "worst") ring(im, v.pixel(worst.position, im.width, im.height), 14);
    pics.push_back({file, caption, encode_png(im)});
  };
  for (const SurfaceView& v : views) {
    const std::string where = v.name == "worst" ? "around the largest error (ringed)" : "from the " + v.name;
    add(renderer.render(c.thickness_mm, unreachable, c.masked, thick, v), "thickness_" + v.name + ".png",
        "Thickness " + where, v);
    add(renderer.render(c.rel_error, unreachable, c.masked, err, v), "error_" + v.name + ".png",
        "Relative error " + where, v);
  }
  if (!r.additions.sample_region.empty() && !views.empty())
    add(renderer.render_categories(map_face_patches(r), views[0]), r.additions.region_file, r.additions.region_caption,
        views[0]);
  summary.pictures = true;
  return pics;
}

std::string row(std::initializer_list<std::string> cells, bool head = false) {
  std::string s = "<tr>";
  for (const std::string& c : cells) s += (head ? "<th>" : "<td>") + c + (head ? "</th>" : "</td>");
  return s + "</tr>";
}

std::string stats_row(const std::string& name, const ErrorStats& s) {
  return row({esc(name), pct(s.mean_abs_rel_error), pct(s.p95_abs_rel_error), pct(s.max_abs_rel_error),
              std::to_string(s.count)});
}

constexpr const char* kStyle = R"(
body{font-family:sans-serif;margin:24px;color:#222;max-width:1500px}
h1{font-size:22px;margin-bottom:4px}h2{font-size:18px;margin-top:28px;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f0f0f0}td:first-child,th:first-child{text-align:left}
.warn{background:#fff3cd;border:1px solid #e0c060;padding:8px 12px}.note{background:#eef;border:1px solid #99c;padding:8px 12px}
.pics{display:grid;grid-template-columns:repeat(2,minmax(0,1fr));gap:12px}figure{margin:0}figcaption{font-size:13px;color:#444}
img{border:1px solid #ccc;width:100%;height:auto}.sw{display:inline-block;width:14px;height:14px;border:1px solid #555;vertical-align:middle;margin:0 4px 0 10px}
code{background:#f4f4f4;padding:0 3px}
)";

}  // namespace

ColourScale report_thickness_scale(const PlanResult& r) { return thickness_scale(reference_target(r)); }

ReportHtmlSummary write_report_html(const std::string& dir, const PlanResult& r, const RunInfo& info,
                                    const ReportHtmlOptions& o) {
  ReportHtmlSummary summary;
  const Worst worst = worst_point(r);
  std::vector<Picture> pics;
  const auto t0 = Clock::now();
  if (!o.pictures) {
    summary.renderer = "no pictures: turned off";
  } else {
    try {
      pics = render_pictures(r, o, summary, worst);
    } catch (const Error& e) {
      // EGL cannot serve here: the report says why and goes on without pictures.
      pics.clear();
      summary.pictures = false;
      summary.renderer = std::string("no pictures: ") + e.what();
    }
  }
  summary.render_s = seconds_since(t0);
  for (const Picture& p : pics) {
    AtomicFile f(dir + "/" + p.file);
    std::fwrite(p.png.data(), 1, p.png.size(), f.file());
    f.commit();
    summary.images.push_back(p.file);
  }

  std::ostringstream h;
  h << "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>sprayplan report: " << esc(info.workpiece)
    << "</title><style>" << kStyle << "</style></head><body>";
  h << "<h1>sprayplan " << esc(info.command) << ": " << esc(info.workpiece) << "</h1>";
  h << "<div>sprayplan " << SPRAYPLAN_VERSION << " · <code>" << esc(info.command_line) << "</code></div>";
  if (!r.warnings.empty() || !info.load.warnings.empty()) {
    h << "<h2>Warnings</h2><div class='warn'><ul>";
    for (const std::string& w : info.load.warnings) h << "<li>" << esc(w) << "</li>";
    for (const std::string& w : r.warnings) h << "<li>" << esc(w) << "</li>";
    h << "</ul></div>";
  }

  // Pictures first: that is what an engineer looks for.
  h << "<h2>Coating</h2>";
  const ColourScale thick = thickness_scale(reference_target(r)), err = error_scale();
  if (summary.pictures) {
    h << "<p>Thickness and relative error e = (A − S)/S on the workpiece, at " << r.coating_map.mesh.num_vertices()
      << " vertices (the part's edges split to at most " << fmt("%.3g", r.coating_map.max_edge_mm) << " mm"
      << (r.coating_map.complete ? "" : "; the face budget stopped the splitting early") << "). Fixed colour scales "
      << "(the same in every report; docs/report.md):</p>";
    h << colour_bar_svg(thick) << "<br>" << colour_bar_svg(err) << "<div>" << swatch(kUnreachableColour, "unreachable")
      << swatch(kMaskedColour, "masked") << swatch(kBackSideColour, "back side of a sheet (not coated)") << "</div>";
    if (worst.found)
      h << "<p>Largest error between the samples: " << pct(worst.error, "%+.3f") << " % at a " << worst.set << " ("
        << fmt("%.1f", worst.position.x()) << ", " << fmt("%.1f", worst.position.y()) << ", "
        << fmt("%.1f", worst.position.z()) << ") mm, ringed in its pictures (dense.csv lists every point).</p>";
    h << "<div class='pics'>";
    for (const Picture& p : pics)
      h << "<figure><img alt='" << esc(p.caption) << "' width='" << o.width_px << "' height='" << o.height_px
        << "' src='data:image/png;base64," << base64(p.png) << "'><figcaption>" << esc(p.caption) << " (" << esc(p.file)
        << ")</figcaption></figure>";
    h << "</div><p style='font-size:12px'>Rendered off-screen with " << esc(summary.renderer) << " in "
      << fmt("%.2f", summary.render_s) << " s.</p>";
  } else {
    h << "<div class='note'>" << esc(summary.renderer)
      << ". The figures below are complete; coating.ply carries the same map for a viewer (MeshLab, f3d).</div>";
  }

  h << "<h2>Key figures</h2><table>" << row({"relative error |e|, %", "mean", "95th pct", "max", "points"}, true);
  h << stats_row("all samples", r.samples.all) << stats_row("interior samples", r.samples.inner);
  if (r.dense.points.size() > 0)
    h << stats_row("dense points, all", r.dense.all) << stats_row("dense points, interior", r.dense.inner);
  h << stats_row("samples away from creases", r.samples.away_from_creases) << "</table>";
  h << "<p style='font-size:12px'>Over the reachable coated points; interior: farther than R = "
    << fmt("%.2f", r.options.footprint_radius_mm()) << " mm from the boundary; dense: an independent point set at "
    << fmt("%.3g", r.options.dense_factor > 0 ? r.options.sample_spacing_mm / r.options.dense_factor : 0)
    << " mm spacing.</p>";
  const double sprayed = r.model ? r.model->flow_rate() * r.total_spray_time_s : 0;
  const EvaluatedPoints& judged = r.dense.points.size() > 0 ? r.dense : r.samples;
  h << "<table>" << row({"figure", "value"}, true);
  h << row({"spray time (sum over guns)", fmt("%.2f", r.total_spray_time_s) + " s"});
  h << row({"transfer efficiency (deposited / sprayed)", pct(r.transfer_efficiency, "%.1f") + " %"});
  h << row({"sprayed / deposited volume", fmt("%.4g", sprayed) + " / " + fmt("%.4g", r.deposited_volume_mm3) + " mm³"});
  h << row({"area within ±" + fmt("%g", r.options.tolerance_pct) + " % of target (" +
                (r.dense.points.size() > 0 ? std::string("dense points") : std::string("samples")) + ")",
            pct(judged.band.inside, "%.2f") + " % (above " + pct(judged.band.above, "%.2f") + " %, below " +
                pct(judged.band.below, "%.2f") + " %)"});
  h << row({"unreachable surface",
            pct(r.samples.unreachable_share(), "%.2f") + " % (" + std::to_string(r.samples.unreachable) + " samples)"});
  h << row(
      {"workpiece", std::to_string(r.mesh.num_faces()) + " triangles, " + fmt("%.0f", r.surface_area_mm2) + " mm²"});
  h << row({"samples / dense points / guns", std::to_string(r.samples.points.size()) + " / " +
                                                 std::to_string(r.dense.points.size()) + " / " +
                                                 std::to_string(r.guns.size())});
  if (r.guns.size() > 0)
    h << row({"gun distance min / mean / max", fmt("%.1f", r.guns.distance_mm.minCoeff()) + " / " +
                                                   fmt("%.1f", r.guns.distance_mm.mean()) + " / " +
                                                   fmt("%.1f", r.guns.distance_mm.maxCoeff()) + " mm"});
  if (r.samples.mask.points > 0)
    h << row({"deposit on masks mean / max",
              fmt("%.3g", r.samples.mask.mean_um) + " / " + fmt("%.3g", r.samples.mask.max_um) + " µm"});
  double total = 0;
  for (const auto& t : r.timings_s) total += t.second;
  h << row({"warnings", std::to_string(r.warnings.size())}) << row({"computing time", fmt("%.2f", total) + " s"})
    << "</table>";

  h << "<h2>Error histogram</h2>" << histogram_svg(r);

  h << "<h2>Convergence</h2>";
  std::vector<Stage> stages;
  for (const LevelReport& l : r.hierarchy.levels) {
    stages.push_back(
        {"level " + std::to_string(l.level + 1) + "/" + std::to_string(r.hierarchy.levels.size()), &l.solve.history});
    if (!l.polish.history.empty())
      stages.push_back({"level " + std::to_string(l.level + 1) + " L-BFGS-B", &l.polish.history});
  }
  for (const WlsRound& w : r.hierarchy.wls)
    if (w.round > 0) stages.push_back({"weighted round " + std::to_string(w.round), &w.solve.history});
  for (const auto& [label, z] : r.additions.convergence) stages.push_back({label, &z});
  h << convergence_svg(stages);
  if (!r.hierarchy.wls.empty()) h << "<p>Kept weighted round: " << r.hierarchy.kept_round << ".</p>";

  const std::vector<Rgb>& cc = category_colours();
  for (const OutputAdditions::Table& t : r.additions.tables) {
    h << "<h2>" << esc(t.title) << "</h2>";
    if (!t.note.empty()) h << "<p>" << esc(t.note) << "</p>";
    h << "<table><tr>";
    for (const std::string& c : t.columns) h << "<th>" << esc(c) << "</th>";
    h << "</tr>";
    for (size_t i = 0; i < t.rows.size(); ++i) {
      h << "<tr>";
      for (size_t k = 0; k < t.rows[i].size(); ++k) {
        h << "<td>" << esc(t.rows[i][k]) << "</td>";
        if (k == 0 && i < t.row_region.size())
          h << "<td><span class='sw' style='background:"
            << hex(cc[static_cast<size_t>(std::max(0, t.row_region[i])) % cc.size()]) << "'></span></td>";
      }
      h << "</tr>";
    }
    h << "</table>";
  }

  h << "<h2>Files</h2><p><code>guns.csv</code> the guns, <code>samples.csv</code> and <code>dense.csv</code> the "
       "points with their thickness and error, <code>report.json</code> every figure and parameter, "
       "<code>coating.ply</code> the coating map (open it in MeshLab or f3d)";
  for (const Picture& p : pics) h << ", <code>" << esc(p.file) << "</code>";
  h << ".</p></body></html>\n";

  const std::string text = h.str();
  AtomicFile f(dir + "/report.html");
  std::fwrite(text.data(), 1, text.size(), f.file());
  f.commit();
  summary.bytes = text.size();
  return summary;
}

}  // namespace sprayplan
