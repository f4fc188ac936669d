#pragma once
// Cutting a workpiece into patches of balanced work (ARCHITECTURE: partition with overlap).
//
// METIS k-way partitioning of the dual graph (faces joined across shared edges) with each face
// weighted by its area: samples, guns and visible pairs all grow with area, so equal areas give
// equal work, and the small edge cut keeps the patches compact, which keeps their halos (a
// footprint wide) small. Disconnected pieces are fine: METIS spreads them over the parts.

#include <string>
#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan {

struct PartitionOptions {
  int parts = 1;
  int seed = 1;  // METIS's random seed: the same cut for the same mesh and seed

  bool validate(std::string* error) const;
};

struct PartitionSummary {
  int parts = 0;
  std::vector<double> area_mm2;  // per part
  double imbalance = 1;          // largest part area / mean part area
  Index edge_cut = 0;            // dual edges between parts
  double seconds = 0;
};

/// The part (0..parts-1) of every face. Error(kUsage) when there are fewer faces than parts.
std::vector<Index> partition_faces(const Mesh& mesh, const MeshTopology& topology, const PartitionOptions& options,
                                   PartitionSummary* summary = nullptr);

}  // namespace sprayplan
