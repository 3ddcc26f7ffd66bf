#pragma once
/// @file reduction_io.hpp
/// reduced.json (`ffr.reduced/1`, docs/reduction.md), the reduction settings file
/// (`ffr.reduction/1`), the per-region table, and the step-response CSV of each region.
#include <string>

#include "io/json_reader.hpp"
#include "reduce/reduced_artifact.hpp"
#include "reduce/reduction.hpp"

namespace ffr::reduce {

/// Reads an `ffr.reduction/1` settings file into `options` (keys absent keep their value).
void load_reduction_settings(const std::string& path, ReductionOptions& options);

/// The artifact reduced.json holds: the assembled model and the design record (write it with
/// reduce::to_json).
ReducedArtifact to_artifact(const ReducedModel& model);

/// Per-region table (orders, leading HSVs, ρ(r_i), bound, actual error, RMSE) and the totals.
std::string format_reduction_table(const ReducedModel& model);

/// CSV with t_s, full_hz and r1_hz .. r<n_min>_hz: the region's step responses (the RMSE
/// comparison's step) for the full model and every truncation order.
std::string step_responses_csv(const RegionReduction& region, const ReductionOptions& options,
                               double f0_hz);

}  // namespace ffr::reduce
