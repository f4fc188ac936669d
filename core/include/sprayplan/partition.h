#pragma once
// Cutting a workpiece into patches of balanced work (ARCHITECTURE: partition with overlap).
//
// METIS k-way partitioning of the dual graph (faces joined across shared edges) with each face
// weighted by its work: by default its area (samples, guns and visible pairs all grow with
// area), or the caller's estimate. The small edge cut keeps the patches compact, which keeps
// their overlaps small. Disconnected pieces are fine: METIS spreads them over the parts.

#include <string>
#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan {

struct PartitionOptions {
  int parts = 1;
  int seed = 1;  // METIS's random seed: the same cut for the same mesh and seed
  /// Work per face (e.g. the visible pairs of the guns standing on it); empty: face areas.
  /// Area balances samples and guns, but walls and the boundary strip cost more per mm².
  Eigen::VectorXd face_work;

  bool validate(std::string* error) const;
};

struct PartitionSummary {
  int parts = 0;
  std::vector<double> area_mm2;  // per part
  std::vector<double> work;      // per part, in the units of face_work (area when none)
  double imbalance = 1;          // largest part work / mean part work
  Index edge_cut = 0;            // dual edges between parts
  double seconds = 0;
};

/// The part (0..parts-1) of every face. Error(kUsage) when there are fewer faces than parts.
std::vector<Index> partition_faces(const Mesh& mesh, const MeshTopology& topology, const PartitionOptions& options,
                                   PartitionSummary* summary = nullptr);

}  // namespace sprayplan
