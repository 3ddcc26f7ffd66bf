#pragma once
/// @file primary_artifact.hpp
/// primary.json (`ffr.primary/1`, docs/primary.md): θ = (H_c, D_c, K̄_d, γ) of every region and
/// the converter constants, i.e. the primary filters F_i(s) of primary_controller.hpp, with the
/// provenance and the design's record. This is the one C++ type of the file: design-primary
/// writes it (primary::to_artifact, then to_json); design-controller and the runner read it.
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "io/provenance.hpp"
#include "primary/primary_controller.hpp"

namespace ffr::io {
class JsonView;
}

namespace ffr::primary {

inline constexpr const char* kPrimarySchema = "ffr.primary/1";

struct PrimaryArtifact : io::Provenance {
  ConverterSettings converter;
  std::vector<std::string> region_names;
  std::vector<PrimaryParameters> theta;  ///< one per region, in region order
  /// The design's record (settings, bounds, cost, every start, nadirs), kept as written: the
  /// file's other keys, and in "regions" every key but name and θ. Nothing downstream reads it;
  /// to_json writes it back unchanged. May be null.
  std::shared_ptr<const nlohmann::json> record;
};

/// Reads primary.json; every complaint names the file, the JSON pointer, the value and what was
/// expected. The payload hash is checked last (io::check_payload_hash).
PrimaryArtifact read_primary(const std::string& path, const io::ReadOptions& options = {});

/// The file's JSON, for writing to artifact.file: grid_file is recorded relative to its folder
/// (io::record_path), and payload_hash_sha256 is the hash of the rest, every start's time_s
/// (a wall-clock time) aside (primary_payload_content).
nlohmann::json to_json(const PrimaryArtifact& artifact);

/// `doc` without its volatile fields (every /regions/*/starts/*/time_s), which the payload hash is
/// taken of.
nlohmann::json primary_payload_content(nlohmann::json doc);

/// The converter constants and one region's θ as primary.json and controller.json hold them.
ConverterSettings read_converter(const io::JsonView& converter);
PrimaryParameters read_theta(const io::JsonView& region);
nlohmann::json converter_to_json(const ConverterSettings& converter);
/// {h_c, d_c, kbar_d, k_d, gamma}: θ, with K_d = K̄_d R_d for the reader.
nlohmann::json theta_to_json(const PrimaryParameters& theta, double r_d_pu);

}  // namespace ffr::primary
