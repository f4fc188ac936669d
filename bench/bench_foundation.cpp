// The foundation's phases on the bpillar (about 18,000 samples and 15,000 guns): load,
// sampling, directions, gun placement, visibility, one simulation, and peak memory.
// Goal (issue 2): all of it under 3 s on a 2-core machine; the paper spent 32 s on visibility.
//
//   build/bench/bench_foundation [--triangles N]
#include <omp.h>
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "sprayplan/coating.h"
#include "sprayplan/guns.h"
#include "sprayplan/mesh_io.h"
#include "sprayplan/objective.h"
#include "sprayplan/sampling.h"
#include "sprayplan/shapes.h"
#include "sprayplan/statistics.h"
#include "sprayplan/visibility.h"

using namespace sprayplan;

namespace {
double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
double peak_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}
}  // namespace

int main(int argc, char** argv) {
  ShapeOptions so;
  for (int i = 1; i + 1 < argc; ++i)
    if (!std::strcmp(argv[i], "--triangles")) so.bpillar_triangles = std::atoi(argv[i + 1]);
  const std::string path = (std::filesystem::temp_directory_path() / "sprayplan_bench_bpillar.ply").string();
  write_ply(path, generate_shape(Shape::kBpillar, so));

  std::printf("bench_foundation: bpillar, %d OpenMP threads\n", omp_get_max_threads());
  std::printf("%-28s %10s  %s\n", "phase", "seconds", "what");
  double total = 0;
  auto phase = [&](const char* name, double t0, const std::string& what) {
    const double s = now() - t0;
    total += s;
    std::printf("%-28s %10.3f  %s\n", name, s, what.c_str());
  };

  double t = now();
  MeshLoadReport lr;
  const Mesh mesh = load_mesh(path, {}, &lr);
  const MeshTopology topo = build_topology(mesh);
  phase("load (PLY) + topology", t, std::to_string(mesh.num_faces()) + " triangles");

  t = now();
  TurkOptions turk;
  TurkSummary ts;
  const SurfacePoints samples = distribute_points(mesh, topo, turk, &ts);
  const Eigen::VectorXd bd = boundary_distance(mesh, topo, samples.position, 16.15);
  phase("sampling (Turk, 4.2 mm)", t,
        std::to_string(samples.size()) + " samples, " + std::to_string(ts.neighbour_tests) + " neighbour tests");

  t = now();
  const GunSurface surface = build_gun_surface(mesh, topo, 16.15);
  phase("directions + boundary strip", t,
        std::to_string(surface.mesh.num_faces() - surface.workpiece_faces) + " strip faces");

  t = now();
  GunLayoutOptions g;
  g.levels = 1;
  const std::vector<GunLevel> levels = make_gun_levels(surface, g);
  const GunLevel& guns = levels.back();
  phase("gun placement (Turk, 4.7 mm)", t, std::to_string(guns.size()) + " guns");

  t = now();
  auto embree = make_embree_backend(mesh);
  const SampleIndex index(samples.position, samples.normal);
  VisibilitySummary vs;
  const Eigen::VectorXd d = Eigen::VectorXd::Constant(guns.size(), 48.75);
  const PairSet pairs = compute_visibility(index, guns.base, guns.direction, d, VisibilityOptions{}, *embree, &vs);
  phase("visibility (Embree)", t,
        std::to_string(vs.candidates) + " candidates, " + std::to_string(vs.visible) + " visible (cone " +
            std::to_string(vs.candidate_seconds).substr(0, 5) + " s, rays " +
            std::to_string(vs.occlusion_seconds).substr(0, 5) + " s)");

  t = now();
  const DepositionModel model;
  Objective obj(model, samples.position, samples.normal, Eigen::VectorXd::Ones(samples.size()), guns.base,
                guns.direction, pairs, ObjectiveOptions{});
  const double tau = obj.best_common_time(d);
  const GunState state{guns.base, guns.direction, d, Eigen::VectorXd::Constant(guns.size(), tau)};
  const Eigen::VectorXd a = simulate_thickness(model, samples.position, samples.normal, state, pairs);
  const ErrorStats st = error_stats(relative_errors(a, Eigen::VectorXd::Ones(samples.size())));
  char buf[160];
  std::snprintf(buf, sizeof buf, "t* = %.4f s; initial cover mean %.2f %%, max %.2f %%", tau,
                100 * st.mean_abs_rel_error, 100 * st.max_abs_rel_error);
  phase("one simulation (t*, A)", t, buf);

  std::printf("%-28s %10.3f  goal < 3 s (paper: 32 s for visibility alone)\n", "total", total);
  std::printf("%-28s %10.1f  MiB\n", "peak memory (RSS)", peak_mib());
  std::filesystem::remove(path);
  return 0;
}
