#pragma once
// A small solver problem built inside the tests: a plane, Turk samples and guns, visibility.

#include "sprayplan/guns.h"
#include "sprayplan/objective.h"
#include "sprayplan/sampling.h"
#include "sprayplan/visibility.h"
#include "test_meshes.h"

namespace sprayplan::test {

struct SmallProblem {
  Mesh mesh;
  SurfacePoints samples;
  GunLevel guns;
  PairSet pairs;
  DepositionModel model;
  Eigen::VectorXd target;
};

/// A side × side plane with a strip of 10 mm, samples at `sample_spacing`, guns at `gun_spacing`.
inline SmallProblem small_plane(double side, double sample_spacing, double gun_spacing, std::uint64_t seed = 3) {
  SmallProblem p;
  p.mesh = grid_plane(side, side, 5);
  const MeshTopology topo = build_topology(p.mesh);
  TurkOptions t;
  t.spacing_mm = sample_spacing;
  t.seed = seed;
  p.samples = distribute_points(p.mesh, topo, t);
  const GunSurface gs = build_gun_surface(p.mesh, topo, 10);
  GunLayoutOptions g;
  g.finest_spacing_mm = gun_spacing;
  g.levels = 1;
  g.seed = seed;
  p.guns = make_gun_levels(gs, g).back();
  const SampleIndex index(p.samples.position, p.samples.normal);
  auto embree = make_embree_backend(p.mesh);
  p.pairs = compute_visibility(index, p.guns.base, p.guns.direction, Eigen::VectorXd::Constant(p.guns.size(), 48.75),
                               VisibilityOptions{}, *embree);
  p.target = Eigen::VectorXd::Ones(p.samples.size());
  return p;
}

inline Objective make_objective(const SmallProblem& p, const ObjectiveOptions& o = {}) {
  return Objective(p.model, p.samples.position, p.samples.normal, p.target, p.guns.base, p.guns.direction, p.pairs, o);
}

}  // namespace sprayplan::test
