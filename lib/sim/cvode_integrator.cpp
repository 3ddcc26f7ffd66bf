#include "sim/cvode_integrator.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cmath>
#include <cstdlib>
#include <cstring>

#include "io/errors.hpp"

namespace ffr::sim {
namespace {
// CVodeGetReturnFlagName returns a malloc'd string the caller frees (SUNDIALS 6 docs).
std::string return_flag_name(int flag) {
  char* name = CVodeGetReturnFlagName(flag);
  std::string out = name ? name : "unknown flag " + std::to_string(flag);
  std::free(name);
  return out;
}
}  // namespace


void IntegratorOptions::Validate() const {
  if (!(relative_tolerance > 0.0 && relative_tolerance < 1.0)) {
    throw InputError("integrator: relative_tolerance = " + format_number(relative_tolerance) +
                     "; expected a number in (0, 1)");
  }
  if (!(absolute_tolerance > 0.0)) {
    throw InputError("integrator: absolute_tolerance = " + format_number(absolute_tolerance) +
                     "; expected a number > 0");
  }
  if (max_num_steps < 1) {
    throw InputError("integrator: max_num_steps = " + std::to_string(max_num_steps) +
                     "; expected an integer >= 1");
  }
  if (!(max_step_s >= 0.0)) {
    throw InputError("integrator: max_step_s = " + format_number(max_step_s) +
                     "; expected a number >= 0");
  }
}

struct LinearCvode::Impl {
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
  Eigen::VectorXd x;
  SUNContext ctx = nullptr;
  N_Vector y = nullptr;
  SUNMatrix J = nullptr;
  SUNLinearSolver ls = nullptr;
  void* mem = nullptr;
  bool initialised = false;
  long reinits = 0;
  IntegratorStats finished;  // counters of segments before the current one (ReInit zeroes them)
  std::string last_message;

  IntegratorStats current() const {
    IntegratorStats st;
    long v = 0;
    CVodeGetNumSteps(mem, &v);
    st.steps = v;
    CVodeGetNumRhsEvals(mem, &v);
    st.rhs_evaluations = v;
    CVodeGetNumJacEvals(mem, &v);
    st.jacobian_evaluations = v;
    CVodeGetNumErrTestFails(mem, &v);
    st.error_test_failures = v;
    return st;
  }

  static int rhs(realtype /*t*/, N_Vector yv, N_Vector ydot, void* user) {
    auto* self = static_cast<Impl*>(user);
    const Eigen::Index n = self->A.rows();
    Eigen::Map<const Eigen::VectorXd> y(N_VGetArrayPointer(yv), n);
    Eigen::Map<Eigen::VectorXd> dy(N_VGetArrayPointer(ydot), n);
    dy.noalias() = self->A * y;
    dy += self->b;
    return 0;
  }
  static int jac(realtype /*t*/, N_Vector /*y*/, N_Vector /*fy*/, SUNMatrix Jm, void* user,
                 N_Vector, N_Vector, N_Vector) {
    auto* self = static_cast<Impl*>(user);
    // SUNDenseMatrix and Eigen::MatrixXd are both column-major with leading dimension n.
    std::memcpy(SM_DATA_D(Jm), self->A.data(), sizeof(double) * self->A.size());
    return 0;
  }
  static void on_error(int /*code*/, const char* module, const char* function, char* msg,
                       void* user) {
    auto* self = static_cast<Impl*>(user);
    self->last_message = std::string(module) + "/" + function + ": " + msg;
  }
  void check(int flag, const char* function) const {
    if (flag < 0) {
      throw NumericalError(std::string("CVODE ") + function +
                           " failed: " + return_flag_name(flag) +
                           (last_message.empty() ? "" : " (" + last_message + ")"));
    }
  }
  ~Impl() {
    if (mem) CVodeFree(&mem);
    if (ls) SUNLinSolFree(ls);
    if (J) SUNMatDestroy(J);
    if (y) N_VDestroy(y);
    if (ctx) SUNContext_Free(&ctx);
  }
};

LinearCvode::LinearCvode(const Eigen::MatrixXd& A, const IntegratorOptions& options)
    : impl_(std::make_unique<Impl>()) {
  options.Validate();
  if (A.rows() != A.cols() || A.rows() == 0) {
    throw InputError("LinearCvode: A is " + std::to_string(A.rows()) + " x " +
                     std::to_string(A.cols()) + "; expected a non-empty square matrix");
  }
  Impl& s = *impl_;
  s.A = A;
  const sunindextype n = static_cast<sunindextype>(A.rows());
  s.b = Eigen::VectorXd::Zero(A.rows());
  s.x = Eigen::VectorXd::Zero(A.rows());
  if (SUNContext_Create(nullptr, &s.ctx) != 0) throw NumericalError("SUNContext_Create failed");
  s.y = N_VNew_Serial(n, s.ctx);
  s.J = SUNDenseMatrix(n, n, s.ctx);
  s.ls = SUNLinSol_Dense(s.y, s.J, s.ctx);
  s.mem = CVodeCreate(CV_BDF, s.ctx);
  if (!s.y || !s.J || !s.ls || !s.mem) throw NumericalError("CVODE: allocation failed");
  N_VConst(0.0, s.y);
  s.check(CVodeSetErrHandlerFn(s.mem, &Impl::on_error, &s), "CVodeSetErrHandlerFn");
  s.check(CVodeInit(s.mem, &Impl::rhs, 0.0, s.y), "CVodeInit");
  s.check(CVodeSetUserData(s.mem, &s), "CVodeSetUserData");
  s.check(CVodeSStolerances(s.mem, options.relative_tolerance, options.absolute_tolerance),
          "CVodeSStolerances");
  s.check(CVodeSetLinearSolver(s.mem, s.ls, s.J), "CVodeSetLinearSolver");
  s.check(CVodeSetJacFn(s.mem, &Impl::jac), "CVodeSetJacFn");
  s.check(CVodeSetMaxNumSteps(s.mem, options.max_num_steps), "CVodeSetMaxNumSteps");
  if (options.max_step_s > 0.0)
    s.check(CVodeSetMaxStep(s.mem, options.max_step_s), "CVodeSetMaxStep");
}

LinearCvode::~LinearCvode() = default;

void LinearCvode::reset(double t0, const Eigen::VectorXd& x0, const Eigen::VectorXd& forcing,
                        double t_stop) {
  Impl& s = *impl_;
  if (x0.size() != s.A.rows() || forcing.size() != s.A.rows()) {
    throw InputError("LinearCvode::reset: state or forcing has the wrong size");
  }
  if (!x0.allFinite() || !forcing.allFinite()) {
    throw NumericalError("LinearCvode::reset at t = " + format_number(t0) +
                         " s: state or forcing is not finite");
  }
  s.b = forcing;
  std::memcpy(N_VGetArrayPointer(s.y), x0.data(), sizeof(double) * x0.size());
  const IntegratorStats done = s.current();
  s.finished.steps += done.steps;
  s.finished.rhs_evaluations += done.rhs_evaluations;
  s.finished.jacobian_evaluations += done.jacobian_evaluations;
  s.finished.error_test_failures += done.error_test_failures;
  s.check(CVodeReInit(s.mem, t0, s.y), "CVodeReInit");
  ++s.reinits;
  s.check(CVodeSetStopTime(s.mem, t_stop), "CVodeSetStopTime");
  s.x = x0;
  t_ = t0;
}

const Eigen::VectorXd& LinearCvode::advance(double t_out) {
  Impl& s = *impl_;
  if (t_out > t_) {
    realtype t_reached = t_;
    s.last_message.clear();
    int flag = CVode(s.mem, t_out, s.y, &t_reached, CV_NORMAL);
    if (flag < 0) {
      // The component CVODE's error test weighs most (SUNDIALS' advice for locating a failure).
      N_Vector ele = N_VClone(s.y), ewt = N_VClone(s.y);
      failed_state_ = -1;
      if (ele && ewt && CVodeGetEstLocalErrors(s.mem, ele) == CV_SUCCESS &&
          CVodeGetErrWeights(s.mem, ewt) == CV_SUCCESS) {
        const double* e = N_VGetArrayPointer(ele);
        const double* w = N_VGetArrayPointer(ewt);
        double worst = -1.0;
        for (Eigen::Index i = 0; i < s.x.size(); ++i) {
          const double v = std::abs(e[i] * w[i]);
          if (!(v <= worst)) {  // NaN wins
            worst = v;
            failed_state_ = static_cast<long>(i);
          }
        }
      }
      if (ele) N_VDestroy(ele);
      if (ewt) N_VDestroy(ewt);
      throw NumericalError("CVODE stopped at t = " + format_number(t_reached) + " s (target " +
                           format_number(t_out) + " s): " + return_flag_name(flag) +
                           (s.last_message.empty() ? "" : " (" + s.last_message + ")") +
                           (failed_state_ >= 0
                                ? "; largest weighted local error in state " +
                                      std::to_string(failed_state_)
                                : std::string()));
    }
    t_ = t_reached;
    std::memcpy(s.x.data(), N_VGetArrayPointer(s.y), sizeof(double) * s.x.size());
    if (!s.x.allFinite()) {
      failed_state_ = 0;
      while (std::isfinite(s.x(failed_state_))) ++failed_state_;
      throw NumericalError("CVODE: state " + std::to_string(failed_state_) + " is " +
                           format_number(s.x(failed_state_)) + " at t = " + format_number(t_) +
                           " s");
    }
  }
  return s.x;
}

IntegratorStats LinearCvode::stats() const {
  IntegratorStats st = impl_->current();
  st.steps += impl_->finished.steps;
  st.rhs_evaluations += impl_->finished.rhs_evaluations;
  st.jacobian_evaluations += impl_->finished.jacobian_evaluations;
  st.error_test_failures += impl_->finished.error_test_failures;
  st.reinitialisations = impl_->reinits;
  return st;
}

}  // namespace ffr::sim
