#pragma once
/// @file condense.hpp
/// Condensing (design time): the MPC problem of condensed_qp.hpp built from the prediction
/// model, the weights and the limits, by eliminating the predicted states.
#include <vector>

#include "mpc/condensed_qp.hpp"
#include "mpc/prediction_model.hpp"

namespace ffr::mpc {

/// Throws InputError if the dense QP would exceed kMaxDenseQpEntries (naming its size and what
/// would fix it), so that a large grid fails at once rather than running out of memory.
CondensedQp condense(const PredictionModel& model, const MpcSettings& settings,
                     const std::vector<double>& ibr_share, double f0_hz);

}  // namespace ffr::mpc
