#include "sprayplan/partition.h"

#include <metis.h>

#include <chrono>
#include <cmath>
#include <numeric>
#include <sstream>

#include "sprayplan/error.h"

namespace sprayplan {

bool PartitionOptions::validate(std::string* error) const {
  if (parts >= 1 && parts <= 4096) return true;
  if (error) *error = "parts must lie in [1, 4096], got " + std::to_string(parts);
  return false;
}

std::vector<Index> partition_faces(const Mesh& mesh, const MeshTopology& topo, const PartitionOptions& opt,
                                   PartitionSummary* summary) {
  const auto t0 = std::chrono::steady_clock::now();
  const Index nf = mesh.num_faces();
  if (nf < opt.parts)
    throw usage_error("cannot cut " + std::to_string(nf) + " triangles into " + std::to_string(opt.parts) + " patches");
  std::vector<Index> part(static_cast<size_t>(nf), 0);
  const Eigen::VectorXd area = face_areas(mesh);
  if (opt.face_work.size() != 0 && opt.face_work.size() != nf)
    throw usage_error("partition: face_work has " + std::to_string(opt.face_work.size()) + " entries for " +
                      std::to_string(nf) + " faces");
  // A little area everywhere keeps faces without work (no gun on them) from being free.
  const Eigen::VectorXd work =
      opt.face_work.size() ? Eigen::VectorXd(opt.face_work + 1e-3 * opt.face_work.sum() / area.sum() * area) : area;
  if (opt.parts > 1) {
    // CSR adjacency of the dual graph.
    std::vector<idx_t> xadj(static_cast<size_t>(nf) + 1, 0), adjncy;
    adjncy.reserve(static_cast<size_t>(nf) * 3);
    for (Index f = 0; f < nf; ++f) {
      for (int k = 0; k < 3; ++k)
        if (topo.face_neighbors(f, k) >= 0) adjncy.push_back(topo.face_neighbors(f, k));
      xadj[f + 1] = static_cast<idx_t>(adjncy.size());
    }
    // Integer weights: work in units of a millionth of the total, at least 1.
    const double total = work.sum();
    std::vector<idx_t> vwgt(static_cast<size_t>(nf));
    for (Index f = 0; f < nf; ++f)
      vwgt[f] = std::max<idx_t>(1, static_cast<idx_t>(std::llround(1e6 * work[f] / total)));
    idx_t n = nf, ncon = 1, nparts = opt.parts, objval = 0;
    idx_t options[METIS_NOPTIONS];
    METIS_SetDefaultOptions(options);
    options[METIS_OPTION_SEED] = opt.seed;
    options[METIS_OPTION_CONTIG] = 0;  // disconnected workpieces are allowed
    std::vector<idx_t> out(static_cast<size_t>(nf));
    const int status = METIS_PartGraphKway(&n, &ncon, xadj.data(), adjncy.data(), vwgt.data(), nullptr, nullptr,
                                           &nparts, nullptr, nullptr, options, &objval, out.data());
    if (status != METIS_OK)
      throw environment_error("METIS could not partition the workpiece (status " + std::to_string(status) + ")");
    for (Index f = 0; f < nf; ++f) part[f] = static_cast<Index>(out[f]);
    if (summary) summary->edge_cut = static_cast<Index>(objval);
  }
  if (summary) {
    summary->parts = opt.parts;
    summary->area_mm2.assign(static_cast<size_t>(opt.parts), 0.0);
    summary->work.assign(static_cast<size_t>(opt.parts), 0.0);
    for (Index f = 0; f < nf; ++f) {
      summary->area_mm2[part[f]] += area[f];
      summary->work[part[f]] += work[f];
    }
    const double mean = work.sum() / opt.parts;
    summary->imbalance = *std::max_element(summary->work.begin(), summary->work.end()) / mean;
    summary->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return part;
}

}  // namespace sprayplan
