#pragma once
/// @file mpc_settings.hpp
/// The MPC and observer settings file `ffr.mpc/1` (docs/controller.md): horizon, weights, limits,
/// slack weights, the primary embedding of the prediction model, the observer's noise
/// covariances and the QP solver's limits. Per-region weights are a number (every region) or an
/// object keyed by region name, checked against the reduced model's regions.
#include <string>
#include <vector>

#include "mpc/condensed_qp.hpp"
#include "observer/kalman_bucy.hpp"
#include "qp/qp.hpp"

namespace ffr::mpc {

struct MpcConfig {
  MpcSettings mpc;                     ///< q_diag and r_diag in the reduced model's region order
  observer::ObserverSettings observer;  ///< Q = q_scale I, R = r_scale I
  qp::QpSettings qp;
  std::string file, hash;
};

/// Reads and validates `path` for a model with `region_names` (in the model's order). Every
/// complaint names the file, the JSON pointer, the value and what was expected.
MpcConfig load_mpc_config(const std::string& path, const std::vector<std::string>& region_names);

/// The settings as written into controller.json (the resolved values, region by region).
io::Json mpc_config_to_json(const MpcConfig& config, const std::vector<std::string>& region_names);

}  // namespace ffr::mpc
