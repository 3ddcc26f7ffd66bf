#pragma once
/// @file artifacts.hpp
/// Readers of the design artifacts the controller design and the runner consume: reduced.json
/// (`ffr.reduced/1`) and primary.json (`ffr.primary/1`). Sizes and names are checked; every
/// complaint names the file, the JSON pointer, the value and what was expected.
#include <Eigen/Dense>
#include <map>
#include <string>
#include <vector>

#include "io/json_reader.hpp"
#include "primary/primary_controller.hpp"

namespace ffr::mpc {

/// Where an artifact came from: its own file and hash, and the grid it was made for (the grid
/// file as it was named when the artifact was made, and that file's hash then).
struct Provenance {
  std::string file, hash, grid_name, grid_hash, grid_file;
};

struct ReducedArtifact : Provenance {
  double f0_hz = 60.0;
  Eigen::MatrixXd A, B_disturbance, B_ibr, C;  ///< r x r, r x N, r x N, (N + L) x r
  std::vector<std::string> state_names, output_names, region_names;
  std::vector<double> ibr_share;  ///< λ_i
  int num_regions() const { return static_cast<int>(region_names.size()); }
  int num_tie_lines() const { return static_cast<int>(C.rows()) - num_regions(); }
};

struct PrimaryArtifact : Provenance {
  primary::ConverterSettings converter;
  std::vector<std::string> region_names;
  std::vector<primary::PrimaryParameters> theta;
};

/// The converter constants and one region's θ as primary.json and controller.json hold them.
primary::ConverterSettings read_converter(const io::JsonView& converter);
primary::PrimaryParameters read_theta(const io::JsonView& region);

ReducedArtifact load_reduced(const std::string& path);
PrimaryArtifact load_primary(const std::string& path);

/// The hash of `path`'s bytes now, or an empty string if `path` is empty or names no readable
/// file (a recorded input that was moved or deleted cannot be checked). With `cache`, each path
/// is hashed once.
std::string current_file_hash(const std::string& path,
                              std::map<std::string, std::string>* cache = nullptr);

/// Staleness: throws InputError if the grid file the artifact was made from (source.grid_file)
/// is present and its hash is no longer the recorded one. The message names the artifact, the
/// field, both hashes, the grid file and `rerun`, the command that makes the artifact again.
void check_grid_not_stale(const Provenance& artifact, const std::string& rerun,
                          std::map<std::string, std::string>* cache = nullptr);

/// Staleness of a recorded input: throws InputError if `input_file` is present and its hash is
/// no longer `recorded_hash`. `artifact` and `pointer` name the record ("controller.json",
/// "/source/reduced/hash_fnv1a64"), `what` the kind of input ("reduced model"), `rerun` the
/// command to run again.
void check_input_not_stale(const std::string& artifact, const std::string& pointer,
                           const std::string& what, const std::string& input_file,
                           const std::string& recorded_hash, const std::string& rerun,
                           std::map<std::string, std::string>* cache = nullptr);

}  // namespace ffr::mpc
