#pragma once
// The report.json sections of the process inputs (issue 14), apart from outputs.cpp: where Q
// came from, the quality sheet (tolerance band, material), masks and keep-out volumes.

#include <nlohmann/json.hpp>

#include "sprayplan/planner.h"

namespace sprayplan {

/// {"source", and for process settings the inputs and the formula}.
nlohmann::ordered_json flow_rate_source_json(const PlanOptions& options, double flow_rate_mm3_per_s);
/// "quality": the tolerance band at the samples and on the dense set, material totals.
nlohmann::ordered_json quality_json(const PlanResult& result);
/// "masks": the masked area's deposit at the samples and on the dense set, guns removed.
nlohmann::ordered_json masks_json(const PlanResult& result);

}  // namespace sprayplan
