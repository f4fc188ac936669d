#include <gtest/gtest.h>

#include <fstream>
#include <numbers>

#include "cli_runner.h"
#include "sprayplan/error.h"
#include "sprayplan/keep_out.h"
#include "sprayplan/mesh_io.h"
#include "sprayplan/planner.h"
#include "test_meshes.h"

namespace sprayplan {
namespace {

PlanOptions quick_options() {
  PlanOptions o;
  o.dense_factor = 0;
  o.levels = 2;
  return o;
}

TEST(Masks, DoorSkinPocketStaysBareAndTheRestIsCoated) {
  const Mesh door = test::door_skin_with_pocket();
  PlanOptions o = quick_options();
  o.mask.tolerance_um = 20;
  // Asked for Gauss–Newton, a masked plan is solved by L-BFGS-B (planner.cpp).
  o.solver = SolverKind::kGaussNewton;
  const PlanResult r = plan(door, o);
  EXPECT_EQ(r.options.solver, SolverKind::kLbfgsb);
  const EvaluatedPoints& s = r.samples;
  ASSERT_GT(s.mask.points, 100);
  // The pocket: below the tolerance everywhere, far below on average.
  EXPECT_LT(s.mask.max_um, 20.0);
  EXPECT_LT(s.mask.mean_um, 5.0);
  EXPECT_GT(r.guns_on_mask, 0);
  // No gun stands on the pocket: every base is farther than a gun spacing's fraction from it
  // or outside its rim.
  for (Index j = 0; j < r.guns.size(); ++j) {
    const double x = r.guns.base(j, 0) - 30, y = r.guns.base(j, 1);
    EXPECT_GE(std::hypot(x / 40, y / 18), 0.9) << "gun " << j << " stands in the pocket";
  }
  // Beyond the ramp band (a footprint's diameter at d_max from the rim), the usual error (an
  // unmasked plan of this door: 0.5 % mean, bench_process).
  const ErrorStats& rest = s.beyond_mask_band;
  ASSERT_GT(rest.count, 400);
  EXPECT_NEAR(o.mask_band_mm(), 2 * 65 * std::tan(18.33 * std::numbers::pi / 180), 1e-9);
  EXPECT_LT(rest.mean_abs_rel_error, 0.006);
  EXPECT_LT(rest.max_abs_rel_error, 0.05);
  // Masked samples are out of the error statistics, which stay finite.
  EXPECT_TRUE(std::isfinite(s.all.max_abs_rel_error));
  EXPECT_EQ(s.all.count + s.mask.points + s.unreachable, s.points.size());
  // Unmasked, even the initial cover sprays the pocket as it sprays the rest.
  Mesh plain = door;
  plain.vertex_mask.resize(0);
  PlanOptions initial = o;
  initial.solver = SolverKind::kNone;
  const PlanResult u = plan(plain, initial);
  const std::vector<std::uint8_t> pocket = masked_points(door, u.samples.points);
  double deposit = 0;
  Index n = 0;
  for (Index i = 0; i < u.samples.points.size(); ++i)
    if (pocket[static_cast<size_t>(i)]) deposit += u.samples.thickness_mm[i], ++n;
  EXPECT_GT(deposit / n, 0.5);
}

TEST(Masks, RimPointsLieOnTheMaskedSideOfTheRim) {
  const Mesh door = test::door_skin_with_pocket();
  const double spacing = 1.05;
  const SurfacePoints rim = mask_rim_points(door, spacing);
  // The pocket's rim is an ellipse of semi-axes 40 and 18 mm (about 187 mm round): a row about a
  // spacing apart.
  ASSERT_GT(rim.size(), 150);
  ASSERT_LT(rim.size(), 400);
  // Every point is masked as masked_points draws the mask, and lies on the rim: between a masked
  // vertex (e < 1) and a coated one, so within a face's diagonal of e = 1.
  const std::vector<std::uint8_t> m = masked_points(door, rim);
  for (Index i = 0; i < rim.size(); ++i) {
    EXPECT_TRUE(m[static_cast<size_t>(i)]) << "rim point " << i;
    const double x = rim.position(i, 0) - 30, y = rim.position(i, 1);
    const double e = std::hypot(x / 40, y / 18);
    const double grad = std::hypot(x / (40 * 40), y / (18 * 18)) / e;  // |∇e|: e − 1 over it is the distance
    EXPECT_LT(std::abs(e - 1) / grad, 3 * std::sqrt(2.0)) << "rim point " << i;
    EXPECT_NEAR(rim.normal.row(i).norm(), 1.0, 1e-12);
  }
  // No two points closer than half a spacing, no gap wider than 1.5 spacings.
  const Eigen::VectorXd nn = nearest_neighbour_distances(rim.position, 4 * spacing);
  EXPECT_GE(nn.minCoeff(), 0.5 * spacing);
  EXPECT_LE(nn.maxCoeff(), 1.5 * spacing);
  // Deterministic, and empty without a mask.
  EXPECT_EQ(mask_rim_points(door, spacing).position, rim.position);
  Mesh plain = door;
  plain.vertex_mask.resize(0);
  EXPECT_EQ(mask_rim_points(plain, spacing).size(), 0);
}

TEST(Masks, DoorSkinRimHoldsTheToleranceBetweenTheSamples) {
  // The dense set (half the sample spacing, its own seed) judges the rim, where the coating's
  // ramp meets the mask. Before the rim row the samples held 9.3 µm while the dense set found
  // 212 µm and 4.7 % of the pocket above τ (bench_process); with it, nothing above τ.
  const Mesh door = test::door_skin_with_pocket();
  PlanOptions o;
  o.mask.tolerance_um = 20;
  const PlanResult r = plan(door, o);
  ASSERT_GT(r.mask_rim_samples, 150);
  ASSERT_GT(r.dense.mask.points, 400);
  EXPECT_EQ(r.dense.mask.above_tolerance, 0.0);
  EXPECT_LT(r.dense.mask.max_um, 20.0);
  EXPECT_LT(r.samples.mask.max_um, 20.0);
  // Beyond the ramp band, the usual error still (0.24 % mean without the row).
  EXPECT_LT(r.dense.beyond_mask_band.mean_abs_rel_error, 0.003);
  EXPECT_LT(r.dense.beyond_mask_band.max_abs_rel_error, 0.02);
  // The row is what holds it: without it the dense set shows the ramp in the mask (2.3 % of the
  // pocket above τ, 120 µm).
  PlanOptions off = o;
  off.mask.rim_spacing = 0;
  const PlanResult u = plan(door, off);
  EXPECT_EQ(u.mask_rim_samples, 0);
  EXPECT_GT(u.dense.mask.above_tolerance, 0.01);
  EXPECT_GT(u.dense.mask.max_um, 3 * 20.0);
}

TEST(Masks, SecondMeshAndPlyPropertyMarkTheSameSurface) {
  const Mesh door = test::door_skin_with_pocket();
  const std::string dir = test::scratch_dir("masks_files");
  write_ply(dir + "/door.ply", door);
  const Mesh read = load_mesh(dir + "/door.ply");
  ASSERT_TRUE(read.has_mask());
  EXPECT_DOUBLE_EQ(read.vertex_mask.sum(), door.vertex_mask.sum());
  // The pocket's faces as a mesh of their own, as a CAD export of the masked faces would be.
  Mesh pocket;
  pocket.vertices = door.vertices;
  std::vector<Index> rows;
  for (Index f = 0; f < door.num_faces(); ++f)
    if (door.vertex_mask[door.faces(f, 0)] > 0 && door.vertex_mask[door.faces(f, 1)] > 0 &&
        door.vertex_mask[door.faces(f, 2)] > 0)
      rows.push_back(f);
  pocket.faces.resize(static_cast<Index>(rows.size()), 3);
  for (size_t k = 0; k < rows.size(); ++k) pocket.faces.row(static_cast<Index>(k)) = door.faces.row(rows[k]);
  Mesh marked = door;
  marked.vertex_mask.resize(0);
  mask_from_mesh(marked, pocket, 0.5);
  EXPECT_EQ((marked.vertex_mask - door.vertex_mask).cwiseAbs().maxCoeff(), 0.0);
}

TEST(Masks, CommandLineReportsThePocketAndRefusesDistributedRuns) {
  const std::string dir = test::scratch_dir("masks_cli");
  write_ply(dir + "/door.ply", test::door_skin_with_pocket(120, 80, 4, 1500, 0, 30, 14, 6));
  const test::CliRun run = test::run_cli("plan " + dir + "/door.ply -o " + dir +
                                             "/o --levels 2 --dense-factor 0 "
                                             "--mask-tolerance-um 25 -q",
                                         dir);
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_NE(run.out.find("mask deposit mean"), std::string::npos);
  const std::string report = test::slurp(dir + "/o/report.json");
  EXPECT_NE(report.find("\"masks\""), std::string::npos);
  EXPECT_NE(report.find("\"mask_tolerance_um\": 25"), std::string::npos);
  EXPECT_NE(test::slurp(dir + "/o/samples.csv").find(",masked\n"), std::string::npos);
  const test::CliRun dist = test::run_cli("plan " + dir + "/door.ply -o " + dir + "/d --workers 2", dir);
  EXPECT_EQ(dist.status, 2);
  EXPECT_EQ(dist.err_lines(), 1);
  EXPECT_NE(dist.err.find("distributed"), std::string::npos);
}

TEST(KeepOut, FixtureBoxOverAPlateHoldsNoGun) {
  const Mesh plate = test::grid_plane(150, 150, 5);
  const std::string dir = test::scratch_dir("keep_out");
  // A clamp's arm 20 mm over the middle of the plate, 50 × 40 mm and 60 mm tall.
  std::ofstream(dir + "/fixture.json") << R"({"boxes": [{"min": [-25, -20, 20], "max": [25, 20, 80]}]})";
  PlanOptions o = quick_options();
  o.keep_out = dir + "/fixture.json";
  const PlanResult r = plan(plate, o);
  const KeepOut box = KeepOut::load(o.keep_out);
  const Points g = r.guns.positions();
  Index below = 0;
  for (Index j = 0; j < r.guns.size(); ++j) {
    const Eigen::Vector3d b = r.guns.base.row(j).transpose(), n = r.guns.direction.row(j).transpose();
    ASSERT_FALSE(box.contains(g.row(j).transpose())) << "gun " << j << " stands in the fixture";
    // Not through it either: the gun reaches its stand without passing the fixture.
    EXPECT_GT(box.entry(b, n, r.guns.distance_mm[j]), r.guns.distance_mm[j]) << "gun " << j;
    below += std::abs(b.x()) < 25 && std::abs(b.y()) < 20;
  }
  EXPECT_GT(below, 20);  // tilted out from under the arm, not all dropped
  // Without the keep-out, guns stand in the fixture (the initial cover, at mid distance,
  // shows it): the test tests something.
  PlanOptions free = quick_options();
  free.solver = SolverKind::kNone;
  const PlanResult f = plan(plate, free);
  const Points fg = f.guns.positions();
  Index inside = 0;
  for (Index j = 0; j < f.guns.size(); ++j) inside += box.contains(fg.row(j).transpose());
  EXPECT_GT(inside, 10);
  EXPECT_LT(r.samples.inner.mean_abs_rel_error, 0.02);
}

TEST(KeepOut, BadFilesGiveOneClearLine) {
  const std::string dir = test::scratch_dir("keep_out_bad");
  std::ofstream(dir + "/flat.json") << R"({"boxes": [{"min": [0, 0, 0], "max": [1, 1, 0]}]})";
  try {
    KeepOut::load(dir + "/flat.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInput);
    EXPECT_NE(std::string(e.what()).find("box 0"), std::string::npos);
  }
  write_ply(dir + "/open.ply", test::grid_plane(10, 10, 5));
  write_ply(dir + "/plate.ply", test::grid_plane(60, 60, 5));
  const test::CliRun run = test::run_cli(
      "plan " + dir + "/plate.ply -o " + dir + "/out --solver none --dense-factor 0 --keep-out " + dir + "/open.ply",
      dir);
  EXPECT_EQ(run.status, 3);
  EXPECT_EQ(run.err_lines(), 1);
  EXPECT_NE(run.err.find("not closed"), std::string::npos);
}

}  // namespace
}  // namespace sprayplan
