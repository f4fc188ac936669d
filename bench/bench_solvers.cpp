// Solver comparison (issues 3 and 11): on every basic shape and the B-pillar, the reference
// (L-BFGS-B on the hierarchy run to convergence), the default Gauss–Newton, L-BFGS-B, and the
// paper's descent (SPEC §4 defaults). Plain least squares (no weighted rounds), so that the objectives compare. Prints
// a markdown table; with an argument, also writes it as CSV there.
//
//   build/bench/bench_solvers [OUT.csv] [--shapes plane,saddle,...]
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "sprayplan/planner.h"
#include "sprayplan/shapes.h"

using namespace sprayplan;

namespace {

struct Run {
  double z = 0, seconds = 0, time_to_ref = -1;
  std::string iterations, termination;
  double dense_mean = 0, dense_max = 0;
};

Run run(const Mesh& mesh, SolverKind kind, int max_it, double tol, double z_ref) {
  PlanOptions o;
  o.solver = kind;
  o.max_iterations = max_it;
  o.relative_decrease = tol;
  o.wls_rounds = 0;
  Run r;
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  const ProgressFn progress = [&](const ProgressEvent& e) {
    if (z_ref > 0 && r.time_to_ref < 0 && e.phase == "level" && e.level == e.levels - 1 && e.objective <= 1.1 * z_ref)
      r.time_to_ref = elapsed();
  };
  const PlanResult p = plan(mesh, o, progress);
  r.seconds = elapsed();
  r.z = p.hierarchy.levels.back().solve.final.z;
  std::ostringstream its;
  for (size_t l = 0; l < p.hierarchy.levels.size(); ++l)
    its << (l ? "+" : "") << p.hierarchy.levels[l].correction.iterations + p.hierarchy.levels[l].solve.iterations;
  r.iterations = its.str();
  r.termination = std::string(termination_name(p.hierarchy.levels.back().solve.termination));
  r.dense_mean = p.dense.inner.mean_abs_rel_error;
  r.dense_max = p.dense.inner.max_abs_rel_error;
  if (z_ref > 0 && r.time_to_ref < 0 && r.z <= 1.1 * z_ref) r.time_to_ref = r.seconds;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::string csv, shapes = "plane,saddle,cylinder,sphere,interior-cylinder,interior-sphere,bpillar";
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--shapes") && i + 1 < argc)
      shapes = argv[++i];
    else
      csv = argv[i];
  }
  std::ofstream out;
  if (!csv.empty()) {
    out.open(csv);
    out << "shape,solver,z,z_over_reference,iterations_per_level,termination,seconds,seconds_to_within_10pct,"
           "dense_interior_mean,dense_interior_max\n";
  }
  std::printf(
      "| shape | solver | Z (finest level) | Z / reference | iterations per level | stopped | time (s) | time to "
      "within 10 %% (s) | dense interior mean / max (%%) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  std::stringstream list(shapes);
  for (std::string name; std::getline(list, name, ',');) {
    const Mesh mesh = generate_shape(*parse_shape(name));
    const Run ref = run(mesh, SolverKind::kLbfgsb, 20000, 1e-10, 0);
    const Run gn = run(mesh, SolverKind::kGaussNewton, -1, -1, ref.z);
    const Run lbfgsb = run(mesh, SolverKind::kLbfgsb, -1, -1, ref.z);
    const Run descent = run(mesh, SolverKind::kDescent, -1, -1, ref.z);
    for (const auto& [label, r] : {std::pair<const char*, const Run&>{"reference (L-BFGS-B, converged)", ref},
                                   {"gauss-newton (default)", gn},
                                   {"lbfgsb", lbfgsb},
                                   {"descent (paper, SPEC §4)", descent}}) {
      const std::string ttr = r.time_to_ref >= 0 ? std::to_string(r.time_to_ref).substr(0, 6) : "never";
      std::printf("| %s | %s | %.4e | %.3f | %s | %s | %.1f | %s | %.3f / %.3f |\n", name.c_str(), label, r.z,
                  r.z / ref.z, r.iterations.c_str(), r.termination.c_str(), r.seconds, ttr.c_str(), 100 * r.dense_mean,
                  100 * r.dense_max);
      std::fflush(stdout);
      if (out)
        out << name << ',' << label << ',' << r.z << ',' << r.z / ref.z << ',' << r.iterations << ',' << r.termination
            << ',' << r.seconds << ',' << r.time_to_ref << ',' << r.dense_mean << ',' << r.dense_max << '\n';
    }
  }
  return 0;
}
