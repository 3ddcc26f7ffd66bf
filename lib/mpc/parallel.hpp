#pragma once
/// @file parallel.hpp
/// The MPC stage's one way to spread independent work over threads (internal to lib/mpc).
#include <algorithm>
#include <exception>
#include <thread>
#include <vector>

namespace ffr::mpc::detail {

/// The worker threads for `threads` (0 or less: the machine's cores, at least one).
inline int worker_threads(int threads) {
  return threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

/// fn(i) for i = 0..n−1 on up to `threads` threads (i on thread i mod T); an exception in a
/// worker (a local QP refused) is rethrown here, not left to end the process.
template <class Fn>
void parallel_for(int n, int threads, Fn&& fn) {
  const int T = std::min(threads, n);
  if (T <= 1) {
    for (int i = 0; i < n; ++i) fn(i);
    return;
  }
  std::vector<std::thread> pool;
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(T));
  try {
    for (int t = 0; t < T; ++t)
      pool.emplace_back([&, t] {
        try {
          for (int i = t; i < n; i += T) fn(i);
        } catch (...) {
          errors[static_cast<std::size_t>(t)] = std::current_exception();
        }
      });
  } catch (...) {  // a thread that could not start: the started ones finish first
    for (auto& worker : pool) worker.join();
    throw;
  }
  for (auto& worker : pool) worker.join();
  for (const auto& error : errors)
    if (error) std::rethrow_exception(error);
}

}  // namespace ffr::mpc::detail
