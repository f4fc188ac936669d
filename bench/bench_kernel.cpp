// The pair kernel alone (issue 11 item 1): the objective with its gradient, the thickness alone,
// the Gauss–Newton diagonal, the linearisation (Z, gradient and the pairs' f and ∂f/∂d kept) and
// one Gauss–Newton product over the kept pairs, on the B-pillar's finest level (about 18,000 samples, 15,000
// guns) at the solver's pairs, in ns per pair evaluation for each thread count asked. Prints Z
// and the gradient's norm per thread count as well: they must agree to the last bit. "cores used":
// the process's CPU time over wall time while measuring Z and gradient (a busy neighbour, or
// OpenMP threads spinning while they wait, shows there).
//
//   build/bench/bench_kernel [--threads 1,2] [--seconds S] [--scale F]
//
// --seconds: how long each figure is measured (default 2; the figure is the median of 5 such
// blocks, so that a neighbour's burst on a shared machine moves it less). --scale: the B-pillar's
// unit scale (3: 9x the area), to see the cost once the working set leaves the caches.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <sstream>
#include <string>
#include <vector>

#include "sprayplan/guns.h"
#include "sprayplan/objective.h"
#include "sprayplan/sampling.h"
#include "sprayplan/shapes.h"
#include "sprayplan/visibility.h"

using namespace sprayplan;

namespace {
double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Figure {
  double ns = 0;     // wall time per pair, the median of 5 blocks
  double cores = 0;  // process CPU time over wall time in that block: the cores it got (or spun)
};

// Median over 5 blocks of about `seconds`/5 each of ns per pair for `op`.
template <class Op>
Figure ns_per_pair(Op op, std::int64_t pairs, double seconds) {
  op();  // warm the caches and the thread pool
  const double t0 = now();
  op();
  const double once = std::max(1e-6, now() - t0);
  const int reps = std::max(1, static_cast<int>(seconds / 5 / once));
  std::vector<Figure> f;
  for (int b = 0; b < 5; ++b) {
    const double s = now(), c = cpu_seconds();
    for (int r = 0; r < reps; ++r) op();
    const double wall = now() - s;
    f.push_back({wall * 1e9 / (static_cast<double>(reps) * static_cast<double>(pairs)), (cpu_seconds() - c) / wall});
  }
  std::sort(f.begin(), f.end(), [](const Figure& a, const Figure& b) { return a.ns < b.ns; });
  return f[2];
}
}  // namespace

int main(int argc, char** argv) {
  std::string threads = "1,2";
  double seconds = 2, scale = 1;
  for (int i = 1; i + 1 < argc; ++i) {
    if (!std::strcmp(argv[i], "--threads"))
      threads = argv[++i];
    else if (!std::strcmp(argv[i], "--seconds"))
      seconds = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--scale"))
      scale = std::atof(argv[++i]);
  }
  Mesh mesh = generate_shape(Shape::kBpillar);
  mesh.vertices *= scale;
  const MeshTopology topo = build_topology(mesh);
  const SurfacePoints samples = distribute_points(mesh, topo, TurkOptions{});
  const GunSurface surface = build_gun_surface(mesh, topo, 16.15);
  GunLayoutOptions g;
  g.levels = 1;
  const GunLevel guns = make_gun_levels(surface, g).back();
  auto embree = make_embree_backend(mesh);
  const SampleIndex index(samples.position, samples.normal);
  const Index n = guns.size();
  const PairSet pairs = compute_visibility(index, guns.base, guns.direction, Eigen::VectorXd::Constant(n, 48.75),
                                           VisibilityOptions{}, *embree);
  const DepositionModel model;
  Objective obj(model, samples.position, samples.normal, Eigen::VectorXd::Ones(samples.size()), guns.base,
                guns.direction, pairs, ObjectiveOptions{});
  // Distances spread over the interval, as during a solve (a constant d would make every gun's
  // cone alike), times at the best common time.
  Eigen::VectorXd d(n);
  for (Index j = 0; j < n; ++j) d[j] = 48.75 + 12 * std::sin(0.7 * static_cast<double>(j));
  obj.hold_means(d, Eigen::VectorXd::Ones(n));
  const Eigen::VectorXd t = Eigen::VectorXd::Constant(n, obj.best_common_time(d));
  obj.hold_means(d, t);
  std::printf("bench_kernel: bpillar x%g, %lld samples, %lld guns, %lld pairs (%.0f per sample)\n", scale,
              static_cast<long long>(samples.size()), static_cast<long long>(n), static_cast<long long>(pairs.size()),
              static_cast<double>(pairs.size()) / static_cast<double>(samples.size()));
  std::printf(
      "| threads | Z and gradient (ns/pair) | thickness (ns/pair) | GN diagonal (ns/pair) | cores used | Z | |grad| "
      "| linearise (ns/pair) | GN product (ns/pair) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  std::stringstream list(threads);
  for (std::string item; std::getline(list, item, ',');) {
    const int nt = std::atoi(item.c_str());
    omp_set_num_threads(nt);
    Eigen::VectorXd gd, gt, hd, ht;
    const std::int64_t p = pairs.size();
    const Figure grad = ns_per_pair([&] { obj.evaluate(d, t, &gd, &gt); }, p, seconds);
    const Figure thick = ns_per_pair([&] { (void)obj.thickness(d, t); }, p, seconds);
    const Figure diag = ns_per_pair([&] { obj.curvature_diagonal(d, t, hd, ht); }, p, seconds);
    const Figure lin = ns_per_pair([&] { obj.linearise(d, t, gd, gt); }, p, seconds);
    const Eigen::VectorXd vd = d / 48.75, vt = t;
    const Figure prod = ns_per_pair([&] { obj.gauss_newton_product(vd, vt, hd, ht); }, p, seconds);
    const Objective::Terms z = obj.evaluate(d, t, &gd, &gt);
    std::printf("| %d | %.2f | %.2f | %.2f | %.2f | %.17g | %.17g | %.2f | %.2f |\n", nt, grad.ns, thick.ns, diag.ns,
                grad.cores, z.z, std::sqrt(gd.squaredNorm() + gt.squaredNorm()), lin.ns, prod.ns);
    std::fflush(stdout);
  }
  return 0;
}
