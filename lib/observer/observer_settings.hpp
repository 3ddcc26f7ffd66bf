#pragma once
/// @file observer_settings.hpp
/// The Kalman-Bucy observer's noise covariances and detectability tolerance (ffr.mpc/1's
/// "observer" object; the design is observer/kalman_bucy.hpp).
#include <Eigen/Core>

namespace ffr::observer {

struct ObserverSettings {
  Eigen::MatrixXd Q;  ///< (r + N) x (r + N) process noise; empty: q_scale I (case sheet 10 I)
  Eigen::MatrixXd R;  ///< p x p measurement noise; empty: r_scale I (case sheet I)
  double q_scale = 10.0;
  double r_scale = 1.0;
  double hautus_tolerance = 1e-9;  ///< relative σ_min of [A − λI; C] below which λ is undetectable
};

}  // namespace ffr::observer
