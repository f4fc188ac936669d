// Reproduces the experiments of the paper's §6 (Kout & Müller 2009) and writes CSV files and a
// markdown summary (paper.md) into OUT_DIR:
//   table1.csv          Table 1: interior mean and max errors on the six basic shapes, at the
//                       samples and on the independent point set four times denser
//   fig2_cd.csv         Fig. 2 top: mean error on the sphere against c_d (hierarchical)
//   fig2_triangles.csv  Fig. 2 bottom: mean error on the sphere against its triangle count
//   fig3.csv            Fig. 3: work of 100 descent iterations against area (one point per 64 mm²)
//   fig4_constant.csv   Fig. 4 top: objective against iteration, plane, constant target
//   fig4_hill.csv       Fig. 4 bottom: the same with the hill target
//   fig5.csv            Fig. 5: weighted least squares rounds on the hill
//
//   build/bench/bench_paper OUT_DIR
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "sprayplan/planner.h"
#include "sprayplan/shapes.h"

using namespace sprayplan;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

struct Paper {
  double mean, max;  // Table 1, percent
};
const std::map<std::string, Paper> kTable1 = {{"plane", {0.025, 0.07}},
                                              {"saddle", {0.031, 0.12}},
                                              {"cylinder", {0.035, 0.13}},
                                              {"sphere", {0.036, 0.10}},
                                              {"interior-cylinder", {0.043, 0.11}},
                                              {"interior-sphere", {0.043, 0.14}}};

PlanResult run(const Mesh& mesh, PlanOptions o) { return plan(mesh, o); }

/// Objective per iteration of the finest level's solve (the start first).
std::vector<double> finest_history(const PlanResult& r) { return r.hierarchy.levels.back().solve.history; }

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_paper OUT_DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  std::filesystem::create_directories(dir);
  std::ofstream md(dir + "/paper.md");
  const double t_start = now();

  // Table 1.
  {
    std::ofstream csv(dir + "/table1.csv");
    csv << "shape,solver,samples,guns,interior_mean_pct,interior_max_pct,dense_interior_mean_pct,dense_interior_max_"
           "pct,"
           "all_mean_pct,all_max_pct,paper_mean_pct,paper_max_pct,seconds\n";
    md << "## Table 1: coating errors on the basic shapes (interior, %)\n\n"
       << "| shape | solver | samples / guns | mean at samples | max at samples | mean dense | max dense | mean all "
          "samples | max all samples | paper mean | paper max |\n"
       << "|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const char* name : {"plane", "saddle", "cylinder", "sphere", "interior-cylinder", "interior-sphere"}) {
      const Mesh mesh = generate_shape(*parse_shape(name));
      for (SolverKind kind : {SolverKind::kLbfgsb, SolverKind::kDescent}) {
        PlanOptions o;
        o.solver = kind;
        o.wls_judge_factor = 0;  // the paper's rule, as its Table 1 was made (docs/solvers.md)
        const double t0 = now();
        const PlanResult r = run(mesh, o);
        const Paper p = kTable1.at(name);
        char line[512];
        std::snprintf(line, sizeof line,
                      "| %s | %s | %d / %d | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.2f |\n", name,
                      std::string(solver_name(kind)).c_str(), r.samples.points.size(), r.guns.size(),
                      100 * r.samples.inner.mean_abs_rel_error, 100 * r.samples.inner.max_abs_rel_error,
                      100 * r.dense.inner.mean_abs_rel_error, 100 * r.dense.inner.max_abs_rel_error,
                      100 * r.samples.all.mean_abs_rel_error, 100 * r.samples.all.max_abs_rel_error, p.mean, p.max);
        md << line;
        csv << name << ',' << solver_name(kind) << ',' << r.samples.points.size() << ',' << r.guns.size() << ','
            << 100 * r.samples.inner.mean_abs_rel_error << ',' << 100 * r.samples.inner.max_abs_rel_error << ','
            << 100 * r.dense.inner.mean_abs_rel_error << ',' << 100 * r.dense.inner.max_abs_rel_error << ','
            << 100 * r.samples.all.mean_abs_rel_error << ',' << 100 * r.samples.all.max_abs_rel_error << ',' << p.mean
            << ',' << p.max << ',' << now() - t0 << '\n';
        std::fprintf(stderr, "table 1: %s %s done\n", name, std::string(solver_name(kind)).c_str());
      }
    }
  }

  // Fig. 2 top: c_d on the sphere, hierarchical, the default solver.
  {
    std::ofstream csv(dir + "/fig2_cd.csv");
    csv << "cd,interior_mean_pct,dense_interior_mean_pct,interior_max_pct\n";
    md << "\n## Fig. 2 top: mean error on the sphere against c_d (C_d = c_d / gap_mean)\n\n"
       << "| c_d | mean at samples (%) | mean dense (%) | max at samples (%) |\n|---|---|---|---|\n";
    const Mesh mesh = generate_shape(Shape::kSphere);
    for (double cd : {0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 8.0}) {
      PlanOptions o;
      o.cd = cd;
      o.wls_rounds = 0;
      const PlanResult r = run(mesh, o);
      csv << cd << ',' << 100 * r.samples.inner.mean_abs_rel_error << ',' << 100 * r.dense.inner.mean_abs_rel_error
          << ',' << 100 * r.samples.inner.max_abs_rel_error << '\n';
      char line[256];
      std::snprintf(line, sizeof line, "| %.1f | %.4f | %.4f | %.3f |\n", cd, 100 * r.samples.inner.mean_abs_rel_error,
                    100 * r.dense.inner.mean_abs_rel_error, 100 * r.samples.inner.max_abs_rel_error);
      md << line;
    }
    std::fprintf(stderr, "fig 2 top done\n");
  }

  // Fig. 2 bottom: mesh density of the sphere, sample and gun densities unchanged.
  {
    std::ofstream csv(dir + "/fig2_triangles.csv");
    csv << "edge_mm,triangles,interior_mean_pct,dense_interior_mean_pct\n";
    md << "\n## Fig. 2 bottom: mean error on the sphere against its triangle count\n\n"
       << "| edge (mm) | triangles | mean at samples (%) | mean dense (%) |\n|---|---|---|---|\n";
    for (double edge : {40.0, 25.0, 16.0, 11.0, 8.0, 5.5, 4.0, 2.5}) {
      ShapeOptions so;
      so.edge_length_mm = edge;
      const Mesh mesh = generate_shape(Shape::kSphere, so);
      PlanOptions o;
      o.wls_rounds = 0;
      const PlanResult r = run(mesh, o);
      csv << edge << ',' << mesh.num_faces() << ',' << 100 * r.samples.inner.mean_abs_rel_error << ','
          << 100 * r.dense.inner.mean_abs_rel_error << '\n';
      char line[256];
      std::snprintf(line, sizeof line, "| %.1f | %d | %.4f | %.4f |\n", edge, mesh.num_faces(),
                    100 * r.samples.inner.mean_abs_rel_error, 100 * r.dense.inner.mean_abs_rel_error);
      md << line;
    }
    std::fprintf(stderr, "fig 2 bottom done\n");
  }

  // Fig. 3: the work of 100 descent iterations against area, one point per 64 mm².
  {
    std::ofstream csv(dir + "/fig3.csv");
    csv << "area_mm2,samples,guns,pairs,iterations,evaluations,pair_evaluations,optimisation_s,visibility_s\n";
    md << "\n## Fig. 3: descent iterations against area (samples and guns at 8 mm: one per 64 mm²)\n\n"
       << "The work of an iteration is the influence evaluations it makes: pairs × evaluations.\n\n"
       << "| area (mm²) | samples | guns | pairs | pairs per mm² | iterations | evaluations | pair evaluations per "
          "iteration | per iteration and mm² | optimisation (s) | per iteration (ms) | visibility (s) |\n"
       << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (double area = 10000; area <= 80000; area += 10000) {
      const double side = std::sqrt(area);
      Mesh mesh = generate_shape(Shape::kPlane);
      mesh.vertices.leftCols(2) *= side / 200.0;
      PlanOptions o;
      o.sample_spacing_mm = 8;
      o.gun_spacing_mm = 8;
      o.levels = 1;
      o.solver = SolverKind::kDescent;
      o.max_iterations = 100;
      o.relative_decrease = 0;  // all 100 iterations
      o.wls_rounds = 0;
      o.dense_factor = 0;
      o.extend_boundary_mm = 0;  // the paper's patches had none
      const PlanResult r = run(mesh, o);
      double opt_s = 0, vis_s = 0;
      for (const auto& [name, s] : r.timings_s) {
        if (name == "optimisation") opt_s = s;
        if (name == "visibility") vis_s = s;
      }
      const auto& lv = r.hierarchy.levels.back();
      const int its = std::max(1, lv.solve.iterations);
      const double per_it = static_cast<double>(r.hierarchy.pair_evaluations) / its;
      csv << area << ',' << r.samples.points.size() << ',' << r.guns.size() << ',' << lv.pairs << ','
          << lv.solve.iterations << ',' << lv.solve.evaluations << ',' << r.hierarchy.pair_evaluations << ',' << opt_s
          << ',' << vis_s << '\n';
      char line[384];
      std::snprintf(line, sizeof line, "| %.0f | %d | %d | %ld | %.3f | %d | %d | %.0f | %.2f | %.3f | %.3f | %.3f |\n",
                    area, r.samples.points.size(), r.guns.size(), static_cast<long>(lv.pairs), lv.pairs / area,
                    lv.solve.iterations, lv.solve.evaluations, per_it, per_it / area, opt_s, 1e3 * opt_s / its, vis_s);
      md << line;
    }
    std::fprintf(stderr, "fig 3 done\n");
  }

  // Fig. 4: objective against iteration, plain descent and the hierarchy's last stage.
  for (const char* target : {"constant", "hill"}) {
    const Mesh mesh = generate_shape(std::string(target) == "hill" ? Shape::kHill : Shape::kPlane);
    std::ofstream csv(dir + "/fig4_" + std::string(target) + ".csv");
    csv << "iteration,descent_plain,descent_hierarchy,lbfgsb_plain,lbfgsb_hierarchy\n";
    std::vector<std::vector<double>> curves;
    for (SolverKind kind : {SolverKind::kDescent, SolverKind::kLbfgsb})
      for (int levels : {1, 3}) {
        PlanOptions o;
        o.solver = kind;
        o.levels = levels;
        o.wls_rounds = 0;
        o.dense_factor = 0;
        curves.push_back(finest_history(run(mesh, o)));
      }
    size_t n = 0;
    for (const auto& c : curves) n = std::max(n, c.size());
    for (size_t i = 0; i < n; ++i) {
      csv << i;
      for (const auto& c : curves) csv << ',' << (i < c.size() ? c[i] : c.back());
      csv << '\n';
    }
    md << "\n## Fig. 4 (" << target << " target): objective of the finest level against iteration\n\n"
       << "| iteration | descent, plain | descent, hierarchy | L-BFGS-B, plain | L-BFGS-B, hierarchy "
          "|\n|---|---|---|---|---|\n";
    for (size_t i : {0, 1, 2, 5, 10, 20, 50, 100, 200, 500}) {
      if (i >= n) break;
      char line[256];
      auto at = [&](const std::vector<double>& c) { return i < c.size() ? c[i] : c.back(); };
      std::snprintf(line, sizeof line, "| %zu | %.3e | %.3e | %.3e | %.3e |\n", i, at(curves[0]), at(curves[1]),
                    at(curves[2]), at(curves[3]));
      md << line;
    }
    std::fprintf(stderr, "fig 4 %s done\n", target);
  }

  // Fig. 5: the weighted rounds on the hill.
  {
    const Mesh mesh = generate_shape(Shape::kHill);
    PlanOptions o;
    o.wls_rounds = 5;
    o.wls_judge_factor = 0;  // the paper's rule: the rounds judged at the samples
    const PlanResult r = run(mesh, o);
    std::ofstream csv(dir + "/fig5.csv");
    csv << "round,interior_mean_pct,interior_max_pct,objective\n";
    md << "\n## Fig. 5: weighted least squares rounds on the hill (interior errors at the samples)\n\n"
       << "| round | mean (%) | max (%) | weighted objective |\n|---|---|---|---|\n";
    for (const WlsRound& w : r.hierarchy.wls) {
      csv << w.round << ',' << 100 * w.interior_mean_abs_rel_error << ',' << 100 * w.interior_max_abs_rel_error << ','
          << w.solve.final.z << '\n';
      char line[256];
      std::snprintf(line, sizeof line, "| %d | %.4f | %.4f | %.3e |\n", w.round, 100 * w.interior_mean_abs_rel_error,
                    100 * w.interior_max_abs_rel_error, w.solve.final.z);
      md << line;
    }
    md << "\nKept round: " << r.hierarchy.kept_round << "; dense interior mean "
       << 100 * r.dense.inner.mean_abs_rel_error << " %, max " << 100 * r.dense.inner.max_abs_rel_error << " %.\n";
    std::fprintf(stderr, "fig 5 done\n");
  }
  md << "\nTotal time " << now() - t_start << " s.\n";
  md.close();
  std::printf("%s", std::string(std::istreambuf_iterator<char>(std::ifstream(dir + "/paper.md").rdbuf()), {}).c_str());
  return 0;
}
