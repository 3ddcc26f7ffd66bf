#pragma once
/// @file cvode_integrator.hpp
/// CVODE (SUNDIALS 6.x, BDF, dense direct linear solver with the exact Jacobian) for the
/// piecewise-forced linear system x' = A x + b, with b constant between discontinuities. The
/// caller re-initialises at every discontinuity (event, setpoint update, noise sample), as
/// docs/conventions.md requires; CVODE never steps across one.
#include <Eigen/Dense>
#include <memory>
#include <string>

namespace ffr::sim {

struct IntegratorOptions {
  double relative_tolerance = 1e-8;
  double absolute_tolerance = 1e-10;  ///< on every state, in its own units (pu)
  long max_num_steps = 100000;        ///< per advance() call
  double max_step_s = 0.0;            ///< 0: no limit

  /// Throws InputError naming the field if an option is out of range.
  void Validate() const;
};

struct IntegratorStats {
  long steps = 0;
  long rhs_evaluations = 0;
  long jacobian_evaluations = 0;
  long error_test_failures = 0;
  long reinitialisations = 0;
};

class LinearCvode {
 public:
  /// @param A  num_states x num_states system matrix (copied).
  LinearCvode(const Eigen::MatrixXd& A, const IntegratorOptions& options);
  ~LinearCvode();
  LinearCvode(const LinearCvode&) = delete;
  LinearCvode& operator=(const LinearCvode&) = delete;

  /// Starts a new smooth segment at t0 from x0 with forcing b, ending no later than t_stop.
  void reset(double t0, const Eigen::VectorXd& x0, const Eigen::VectorXd& forcing, double t_stop);
  /// Advances to t_out (<= t_stop of the segment) and returns the state there. Throws
  /// NumericalError with CVODE's flag name and message, the time reached and the state with the
  /// largest weighted local error, if CVODE fails or the state is not finite.
  const Eigen::VectorXd& advance(double t_out);
  /// After advance() threw: the index of the state it blamed (largest weighted local error
  /// estimate, or the first non-finite entry), -1 if none.
  long failed_state() const { return failed_state_; }

  double time() const { return t_; }
  IntegratorStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  double t_ = 0.0;
  long failed_state_ = -1;
};

}  // namespace ffr::sim
