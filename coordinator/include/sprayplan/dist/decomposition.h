#pragma once
// The maths of a distributed job, with no transport: cut the workpiece into patches, grow each
// patch's overlap through the visibility, give every patch the fixed deposit of the guns outside
// it (the background), and stitch the patches' answers back into one cover. The Coordinator
// (coordinator.h) wires this to a scheduler (scheduler.h) and a transport; tests call it directly.

#include <cstdint>
#include <vector>

#include "sprayplan/dist/distribution_report.h"
#include "sprayplan/dist/protocol.h"
#include "sprayplan/partition.h"
#include "sprayplan/planner.h"
#include "sprayplan/visibility.h"

namespace sprayplan::dist {

/// One patch's overlap, grown hop by hop through the finest level's visibility:
/// G_k = G_{k-1} + the guns that see S_{k-1}, S_k = S_{k-1} + the samples G_{k-1} sees, from G_0
/// and S_0 (the patch's own guns and samples). Masks over all samples / all finest guns.
struct Overlap {
  std::vector<std::uint8_t> samples;       // S_hops: the samples in the patch's objective
  std::vector<std::uint8_t> guns;          // G_hops: the finest guns free in its solve
  std::vector<std::uint8_t> core_samples;  // S_{hops-1}: coarser levels take the guns that see these
};
/// `pairs`: gun → samples of the finest level; `seen_by`: its transpose. hops ≥ 1.
Overlap grow_overlap(const PairSet& pairs, const PairsBySample& seen_by, std::vector<std::uint8_t> own_samples,
                     std::vector<std::uint8_t> own_guns, int hops);

/// The visibility settings of a plan (distances and the cone).
VisibilityOptions visibility_options(const PlanOptions& o);

/// What the decomposition hands on: the tasks (job_id empty: the caller names the job) and the
/// per-patch figures for report.json.
struct Decomposition {
  std::vector<PatchTask> tasks;
  std::vector<Index> sample_owner;  // owner patch of every sample
  std::vector<PatchReport> patch;   // area, owned and halo counts
  PartitionSummary partition;
  bool coarse_solved = false;  // the coarsest level was solved here, globally
  LevelReport coarse;
};

/// Visibility of every level at the middle distance (it decides the halos: a fixed radius would
/// miss the pairs across walls and channels), the coarsest level solved globally when there are
/// two levels or more, a METIS cut balancing visible pairs, and one task per patch.
Decomposition decompose(PlanSetup& setup, const SampleIndex& index, const PlanOptions& o, int patches, int overlap,
                        const ProgressFn& progress = {});

/// Every gun takes its owner patch's distance and time, every sample its owner's weight.
struct Stitched {
  Eigen::VectorXd distance_mm, time_s, weight;
  std::vector<Index> gun_owner;                 // the patch whose result gave each gun (-1: none)
  Index guns_missing = 0, samples_missing = 0;  // not covered by any result (NaN there)
};
Stitched stitch(const std::vector<PatchResult>& results, Index guns, Index samples);

/// The final reconciliation's problem for `--reconcile seam` (issue 11, item 5): the seam guns
/// are free — those that see a sample whose deposit comes from guns of two patches or more, and
/// with `hops` > 1 each further ring (the guns that see what the free guns see); the samples they
/// see make its objective; every other gun's deposit there stays as it is, a fixed background.
/// One ring left the band's edge without its fixed neighbours' smoothness: on the B-pillar in 4
/// patches the interior maximum rose from 2.44 % (every gun) to 3.75 %; two rings gave 2.39 %
/// (docs/distribution.md).
struct SeamBand {
  std::vector<Index> guns;     // ascending gun ids
  std::vector<Index> samples;  // ascending sample ids
  PairSet pairs;               // the band's guns over the band's samples, numbered as above
};
/// `pairs`: every gun's samples; `by_sample`: its transpose; `gun_owner`: Stitched::gun_owner.
SeamBand seam_band(const PairSet& pairs, const PairsBySample& by_sample, const std::vector<Index>& gun_owner, int hops);

/// What the final reconciliation did.
struct Reconciliation {
  LevelReport level;                 // its visibility, pairs and solve, as a level of report.json
  WlsOutcome wls;                    // the weighted rounds after it (distribution.global_wls_rounds)
  Index free_guns = 0, samples = 0;  // its variables and its objective's samples
};
/// The descent that reconciles the patch borders (pure: no transport): from the stitched cover
/// `d`, `t` (written back), over every gun or the seam band's (o.distribution.reconcile), with
/// the stitched weights, distribution.global_iterations iterations of the rounds' minimiser and
/// then distribution.global_wls_rounds weighted rounds.
Reconciliation reconcile(PlanSetup& setup, const SampleIndex& index, const Stitched& st, const PlanOptions& o,
                         Eigen::VectorXd& d, Eigen::VectorXd& t, const ProgressFn& progress = {});

/// The identity of a job's content: a 64-bit hash of the workpiece, the settings, the patch
/// count and every task. Two jobs under the same id with other content hash apart, so a worker's
/// cache (keyed by the wire id, which carries this hash) never serves one for the other.
std::uint64_t content_hash(const JobDescription& job, const std::vector<PatchTask>& tasks);
/// "<job_id>~<16 hex digits of content_hash>": the id the job travels under.
std::string wire_job_id(const std::string& job_id, std::uint64_t hash);

}  // namespace sprayplan::dist
