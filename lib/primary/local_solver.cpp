#include "primary/local_solver.hpp"

namespace ffr::primary {

LocalResult solve_local(Backend backend, const LocalProblem& problem,
                        const std::array<double, 4>& start, const LocalOptions& options) {
  return backend == Backend::kNlopt ? internal::solve_nlopt(problem, start, options)
                                    : internal::solve_ipopt(problem, start, options);
}

}  // namespace ffr::primary
