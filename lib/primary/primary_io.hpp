#pragma once
/// @file primary_io.hpp
/// The design settings file (`ffr.primary-design/1`), primary.json (`ffr.primary/1`), the
/// optimum table beside the reference (paper Table III), and the isolated responses CSV
/// (docs/primary.md).
#include <string>

#include "io/json_reader.hpp"
#include "primary/primary_artifact.hpp"
#include "primary/primary_design.hpp"

namespace ffr::primary {

/// Reads a settings file into `settings` (keys absent keep their value).
void load_design_settings(const std::string& path, DesignSettings& settings);

/// The artifact primary.json holds: θ of every region and the design record (write it with
/// primary::to_json).
PrimaryArtifact to_artifact(const PrimaryDesign& design);

std::string format_primary_table(const PrimaryDesign& design);

/// CSV t_s, then per region df_<region>_without_ibr_hz, df_<region>_with_ibr_hz: the isolated
/// responses to the design step (paper Fig. 5).
std::string isolated_responses_csv(const model::Grid& grid, const PrimaryDesign& design);

}  // namespace ffr::primary
