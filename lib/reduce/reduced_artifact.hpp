#pragma once
/// @file reduced_artifact.hpp
/// reduced.json (`ffr.reduced/1`, docs/reduction.md): the assembled reduced-order model the
/// controller design and the runner consume,
///
///   x̂' = Â x̂ + B̂_d ΔP + B̂_ibr μ,   y = Ĉ x̂   (Δf of every region in pu, then the tie flows),
///
/// with its provenance and the reduction's design record. This is the one C++ type of the file:
/// reduce-model writes it (reduce::to_artifact, then to_json), design-controller reads it.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "io/provenance.hpp"

namespace ffr::reduce {

inline constexpr const char* kReducedSchema = "ffr.reduced/1";

struct ReducedArtifact : io::Provenance {
  double f0_hz = 60.0;
  Eigen::MatrixXd A;              ///< r x r
  Eigen::MatrixXd B_disturbance;  ///< r x N
  Eigen::MatrixXd B_ibr;          ///< r x N
  Eigen::MatrixXd C;              ///< (N + L) x r
  std::vector<std::string> state_names, output_names, region_names;
  std::vector<double> ibr_share;  ///< λ_i
  /// The reduction's design record (settings, and per region the orders, HSVs, bounds, errors),
  /// kept as written: the file's other keys, and in "regions" every key but name and ibr_share.
  /// Nothing downstream reads it; to_json writes it back unchanged. May be null.
  std::shared_ptr<const nlohmann::json> record;
  int num_regions() const { return static_cast<int>(region_names.size()); }
  int num_tie_lines() const { return static_cast<int>(C.rows()) - num_regions(); }
};

/// Reads reduced.json; every complaint names the file, the JSON pointer, the value and what was
/// expected. The payload hash is checked last (io::check_payload_hash).
ReducedArtifact read_reduced(const std::string& path, const io::ReadOptions& options = {});

/// The file's JSON (record keys and the model's, with the schema and the source), for writing to
/// artifact.file: grid_file is recorded relative to its folder (io::record_path), and
/// payload_hash_sha256 is the hash of the rest (io::payload_hash).
nlohmann::json to_json(const ReducedArtifact& artifact);

}  // namespace ffr::reduce
