#pragma once
/// @file artifacts.hpp
/// Readers of the design artifacts the controller design and the runner consume: reduced.json
/// (`ffr.reduced/1`) and primary.json (`ffr.primary/1`). Sizes and names are checked; every
/// complaint names the file, the JSON pointer, the value and what was expected.
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "io/json_reader.hpp"
#include "primary/primary_controller.hpp"

namespace ffr::mpc {

/// Where an artifact came from: its own file and hash, and the grid it was made for.
struct Provenance {
  std::string file, hash, grid_name, grid_hash;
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

}  // namespace ffr::mpc
