// `sprayplan`: the command-line front door (SPEC §7).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "calibrate_command.h"
#include "dds_commands.h"
#include "dds_transport.h"
#include "json_config.h"
#include "plan_options.h"
#include "progress.h"
#include "serve_command.h"
#include "sprayplan/budget.h"
#include "sprayplan/dist/coordinator.h"
#include "sprayplan/error.h"
#include "sprayplan/mesh_io.h"
#include "sprayplan/outputs.h"
#include "sprayplan/shapes.h"
#include "sprayplan/visibility_egl.h"

namespace sprayplan::cli {
namespace {

std::string joined(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) s += (i ? " " : "") + std::string(argv[i]);
  return s;
}

Mesh load_workpiece(const std::string& path, const PlanOptions& o, MeshLoadReport& report, bool quiet,
                    Progress& progress) {
  MeshLoadOptions lo;
  lo.unit_scale = o.unit_scale;
  lo.flip = false;  // the planner flips after orienting the closed solids (PlanOptions::flip)
  Mesh mesh = load_mesh(path, lo, &report);
  if (!quiet)
    for (const std::string& w : report.warnings) progress.warn(w);
  return mesh;
}

void print_summary(const std::string& dir, const PlanResult& r, bool quiet, bool json, Progress& progress) {
  if (!quiet)
    for (const std::string& w : r.warnings) progress.warn(w);
  std::fflush(stderr);
  const Index dropped = r.admissibility.empty() || r.guns_input_given ? 0 : r.admissibility.back().dropped;
  std::string s;
  char b[512];
  auto add = [&](const char* f, auto... v) {
    std::snprintf(b, sizeof b, f, v...);
    s += b;
  };
  add("%d guns", r.guns.size());
  if (dropped > 0) add(" (%d dropped)", dropped);
  add(", %d samples", r.samples.points.size());
  if (r.samples.unreachable > 0) add(" (%.2f %% unreachable)", 100 * r.samples.unreachable_share());
  add("; reachable interior mean %.3f %%, max %.3f %%", 100 * r.samples.inner.mean_abs_rel_error,
      100 * r.samples.inner.max_abs_rel_error);
  if (r.dense.points.size() > 0)
    add("; dense mean %.3f %%, max %.3f %%", 100 * r.dense.all.mean_abs_rel_error, 100 * r.dense.all.max_abs_rel_error);
  if (r.samples.mask.points > 0)
    add("; mask deposit mean %.3g um, max %.3g um (tolerance %.3g um), beyond its %.0f mm ramp band mean %.3f %%",
        r.samples.mask.mean_um, r.samples.mask.max_um, r.options.mask.tolerance_um, r.options.mask_band_mm(),
        100 * r.samples.beyond_mask_band.mean_abs_rel_error);
  double total = 0;
  for (const auto& t : r.timings_s) total += t.second;
  if (!r.warnings.empty()) add("; %zu warning%s", r.warnings.size(), r.warnings.size() == 1 ? "" : "s");
  add("; %.2f s", total);
  nlohmann::ordered_json j;
  j["output"] = dir;
  j["guns"] = r.guns.size();
  j["samples"] = r.samples.points.size();
  j["unreachable_share"] = r.samples.unreachable_share();
  j["interior_mean_abs_rel_error"] = r.samples.inner.mean_abs_rel_error;
  j["interior_max_abs_rel_error"] = r.samples.inner.max_abs_rel_error;
  if (r.dense.points.size() > 0) {
    j["dense_mean_abs_rel_error"] = r.dense.all.mean_abs_rel_error;
    j["dense_max_abs_rel_error"] = r.dense.all.max_abs_rel_error;
  }
  j["spray_time_s"] = r.total_spray_time_s;
  j["transfer_efficiency"] = r.transfer_efficiency;
  j["warnings"] = r.warnings.size();
  j["seconds"] = total;
  std::string fields = j.dump();
  fields = fields.substr(1, fields.size() - 2);
  progress.finish(s, fields);
  if (!json)
    std::printf("sprayplan: wrote %s/{guns.csv,samples.csv,dense.csv,report.json,coating.ply,report.html}: %s\n",
                dir.c_str(), s.c_str());
}

int run(int argc, char** argv) {
  CLI::App app{"sprayplan: spray gun configuration covers (Kout & Müller 2009)", "sprayplan"};
  app.require_subcommand(1);
  app.set_version_flag("--version", [] {
    // The renderer is what a plant needs to know about --visibility egl: llvmpipe or a GPU.
    std::string why, egl;
    if (egl_display_available(&why)) {
      egl = egl_renderer_description();
    } else {
      egl = "unavailable (" + why + ")";
    }
    const char* wait = std::getenv("OMP_WAIT_POLICY");
    return std::string("sprayplan ") + SPRAYPLAN_VERSION + "\nvisibility: embree (" + embree_description() +
           "), egl (" + egl + ")\nOpenMP threads wait: " + (wait ? wait : "libgomp's default") +
           " (OMP_WAIT_POLICY; passive unless set)";
  });

  std::string workpiece, out_dir, guns_csv, shape, out_file, config;

  PlanArguments plan_args;
  CLI::App* plan = app.add_subcommand("plan", "compute a gun configuration cover for a workpiece");
  plan->add_option("workpiece", workpiece, "mesh file (STL, OBJ, PLY, OFF, glTF)")->required();
  plan->add_option("-o,--output", out_dir, "output folder")->required();
  add_model_options(*plan, plan_args);
  add_solver_options(*plan, plan_args);
  add_distribution_options(*plan, plan_args, true);
  plan->add_option("--config", config,
                   "JSON file of options: keys are the long option names or report.json parameters keys (a report's "
                   "parameters repeat its run)");

  PlanArguments eval_args;
  CLI::App* eval = app.add_subcommand("evaluate", "simulate a given gun set on a workpiece");
  eval->add_option("workpiece", workpiece, "mesh file")->required();
  eval->add_option("--guns", guns_csv, "gun table (guns.csv format)")->required();
  eval->add_option("-o,--output", out_dir, "output folder")->required();
  add_model_options(*eval, eval_args);
  eval->add_option("--config", config,
                   "JSON file of options: keys are the long option names or report.json parameters keys (a report's "
                   "parameters repeat its run)");
  LogArguments log_args;
  add_log_options(*plan, log_args);
  add_log_options(*eval, log_args);

  WorkerArguments worker_args;
  CLI::App* worker = nullptr;
  add_worker_command(app, worker_args, &worker);
  CoordinatorArguments coord_args;
  CLI::App* coord = nullptr;
  add_coordinator_command(app, coord_args, workpiece, out_dir, config, &coord);
  add_log_options(*coord, log_args);

  ServeArguments serve_args;
  SubmitArguments submit_args;
  JobsArguments jobs_args;
  CancelArguments cancel_args;
  const ServiceCommands service = add_service_commands(app, serve_args, submit_args, jobs_args, cancel_args);

  CalibrateArguments calibrate_args;
  CLI::App* calibrate = nullptr;
  add_calibrate_command(app, calibrate_args, &calibrate);

  ShapeOptions shape_opt;
  CLI::App* gen = app.add_subcommand("generate", "write one of the procedural workpieces");
  gen->add_option("shape", shape,
                  "plane, cylinder, sphere, saddle, interior-cylinder, interior-sphere, hill, bpillar, hat, rib-lip")
      ->required();
  gen->add_option("-o,--output", out_file, "output mesh file (.ply keeps the hill's target_mm; .stl, .obj)")
      ->required();
  gen->add_option("--edge-length", shape_opt.edge_length_mm, "triangle edge length of the basic shapes (mm)")
      ->capture_default_str();
  gen->add_option("--triangles", shape_opt.bpillar_triangles, "approximate triangle count of the bpillar")
      ->capture_default_str();
  gen->add_option("--target", shape_opt.target_mm, "T of the hill target (mm)")->capture_default_str();
  double wall_height_mm = 0;
  gen->add_option("--wall-height", wall_height_mm,
                  "hat: wall height (default 60 mm); rib-lip: rib height (default 40 mm)");
  gen->add_option("--draft", shape_opt.draft_deg, "hat: the walls' draft from the vertical (degrees)")
      ->capture_default_str();
  gen->add_option("--fillet-radius", shape_opt.fillet_radius_mm, "hat: radius of the four fillets (mm)")
      ->capture_default_str();
  gen->add_option("--lip-height", shape_opt.lip_height_mm,
                  "rib-lip: height of the lip's underside above the plate (mm)")
      ->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "sprayplan: %s (see sprayplan --help)\n", e.what());
    return static_cast<int>(ErrorKind::kUsage);
  }

  if (gen->parsed()) {
    const auto s = parse_shape(shape);
    if (!s) throw usage_error("unknown shape '" + shape + "'");
    if (gen->count("--wall-height") > 0) shape_opt.wall_height_mm = wall_height_mm;
    std::string why;
    if (!shape_opt.validate(*s, &why)) throw usage_error(why);
    const Mesh mesh = generate_shape(*s, shape_opt);
    const std::string ext = std::filesystem::path(out_file).extension().string();
    if (ext == ".ply")
      write_ply(out_file, mesh);
    else if (ext == ".stl")
      write_stl(out_file, mesh);
    else if (ext == ".obj")
      write_obj(out_file, mesh);
    else
      throw usage_error("output '" + out_file + "': the extension must be .ply, .stl or .obj");
    if (ext != ".ply" && mesh.has_target())
      std::fprintf(stderr, "sprayplan: warning: only .ply keeps the per-vertex target_mm of '%s'\n", shape.c_str());
    std::printf("sprayplan: wrote %s: %s, %d triangles, %.0f mm²\n", out_file.c_str(), shape.c_str(), mesh.num_faces(),
                surface_area(mesh));
    return 0;
  }

  if (worker->parsed()) return run_worker(worker_args);
  if (service.serve->parsed()) return run_serve(serve_args);
  if (service.submit->parsed()) return run_submit(submit_args, *service.submit);
  if (service.jobs->parsed()) return run_jobs(jobs_args);
  if (service.cancel->parsed()) return run_cancel(cancel_args);
  if (calibrate->parsed()) return run_calibrate(calibrate_args, joined(argc, argv));

  const bool is_plan = plan->parsed(), is_coord = coord->parsed();
  PlanArguments& args = is_plan ? plan_args : is_coord ? coord_args.plan : eval_args;
  if (!config.empty()) apply_json_config(is_plan ? *plan : is_coord ? *coord : *eval, config);
  finalise(args);
  ProgressOptions po;
  po.terminal = !args.quiet && !log_args.json_progress && stderr_is_terminal();
  po.level = args.quiet ? LogLevel::kError : parse_log_level(log_args.level);
  po.json = log_args.json_progress;
  Progress progress(po);
  RunInfo info;
  info.command = is_plan ? "plan" : is_coord ? "coordinator" : "evaluate";
  info.workpiece = workpiece;
  info.command_line = joined(argc, argv);
  Mesh mesh = load_workpiece(workpiece, args.plan, info.load, args.quiet, progress);
  const ProgressFn report = [&](const ProgressEvent& e) { progress(e); };
  PlanResult result;
  // Workers take targets > 0 only and no mask tolerance yet: masks are a local run's.
  if ((is_coord || args.plan.distribution.distributed()) && (mesh.has_mask() || !args.plan.mask.mesh_path.empty()))
    throw usage_error(
        "masks (--mask or a PLY 'mask' property) are not supported in distributed runs yet: plan without "
        "--workers/--patches");
  if (is_coord) {
    dist::DdsOptions dds;
    dds.domain_id = coord_args.domain;
    dds.profile_file = coord_args.profile;
    dds.security_dir = coord_args.security;
    dds.lease_s = coord_args.lease_s;
    dds.max_worker_lease_s = coord_args.max_worker_lease_s;
    dds.participant_name = "sprayplan coordinator";
    std::string why;
    if (!dds.validate(&why)) throw usage_error(why);
    auto transport = dist::make_dds_coordinator_transport(dds);
    dist::CoordinatorOptions co;
    co.min_workers = coord_args.min_workers;
    co.worker_wait_s = coord_args.worker_wait_s;
    co.patch_timeout_s = coord_args.patch_timeout_s;
    co.ack_timeout_s = coord_args.ack_timeout_s;
    co.job_id = coord_args.job_id;
    co.transport_name = "fast-dds";
    if (!co.validate(&why)) throw usage_error(why);
    result = dist::Coordinator(*transport, co).run(std::move(mesh), args.plan, report);
  } else if (is_plan && args.plan.distribution.distributed()) {
    result = dist::run_in_process(std::move(mesh), args.plan, {}, report);
  } else if (is_plan) {
    result = sprayplan::plan(std::move(mesh), args.plan, report);
  } else {
    std::vector<std::uint8_t> strip;
    GunState guns = read_guns_csv(guns_csv, &strip);
    check_gun_budget(mesh, build_topology(mesh), guns.distance_mm, args.plan);  // far guns see everything
    info.guns_input = guns_csv;
    result = sprayplan::evaluate(std::move(mesh), std::move(guns), std::move(strip), args.plan, report);
  }
  progress.done();
  write_outputs(out_dir, result, info);
  print_summary(out_dir, result, args.quiet, log_args.json_progress, progress);
  return 0;
}

}  // namespace
}  // namespace sprayplan::cli

namespace {

// libgomp's default waiting spins a thread for milliseconds after every parallel region. On a
// cell PC that runs other software that spin takes the core a neighbour needs, and the thread
// that lost its core holds up the next barrier: beside one busy process the B-pillar took 65 s
// with 2 threads against 56 s with 1, and 31 s against 29 s with passive waiting; on an idle
// machine the two policies are alike (docs/pair-kernel.md). libgomp reads OMP_WAIT_POLICY once,
// when it loads, so the variable is set and the binary started again, once; a policy the user
// set is kept, and a failed exec leaves the default.
void prefer_passive_waiting(char** argv) {
  if (std::getenv("OMP_WAIT_POLICY") != nullptr) return;
  if (::setenv("OMP_WAIT_POLICY", "passive", 1) != 0) return;
  ::execv("/proc/self/exe", argv);
}

}  // namespace

int main(int argc, char** argv) {
  prefer_passive_waiting(argv);
  try {
    return sprayplan::cli::run(argc, argv);
  } catch (const sprayplan::Error& e) {
    std::fprintf(stderr, "sprayplan: %s\n", e.what());
    return e.exit_status();
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "sprayplan: out of memory\n");
    return static_cast<int>(sprayplan::ErrorKind::kEnvironment);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sprayplan: internal error: %s\n", e.what());
    return 1;
  }
}
