#pragma once
/// @file time_grid.hpp
/// The samples of a closed-loop run: the metrics grid (sim::sample_times) with every breakpoint
/// inserted (disturbance changes, setpoint moves), so that the loop is time-invariant with
/// constant forcing between two samples; and the SCADA instants and moves snapped onto it.
#include <vector>

#include "closedloop/disturbance.hpp"
#include "sim/scenario.hpp"

namespace ffr::closedloop {

struct TimeGrid {
  std::vector<double> t;          ///< the samples, increasing, from 0 to the duration
  std::vector<bool> in_output;    ///< on the output grid (output.step_s), an event, or the last
  std::vector<double> scada;      ///< MPC solves or AGC dispatches: first_instant_s + j T
  std::vector<double> moves;      ///< setpoint changes: every Δt (MPC) or the SCADA instants
  double tolerance = 0.0;         ///< two times closer than this are the same instant
};

/// @param scada_period_s  T_s = h Δt for an MPC, the AGC period for a PI-AGC, 0 for neither
/// @param move_period_s   Δt for an MPC (moves every Δt), else 0 (moves at the SCADA instants)
TimeGrid make_time_grid(const sim::Scenario& scenario, const Disturbance& disturbance,
                        double scada_period_s, double move_period_s);

}  // namespace ffr::closedloop
