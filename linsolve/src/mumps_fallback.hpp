#pragma once
// Private to wheelleg::linsolve: a sequential MUMPS LDL' (SYM = 2, with pivoting) of one
// triplet pattern, the last resort of the MA27-contract routines when the unpivoted LDL' meets a
// zero or non-finite pivot under both orderings (ipopt_linear_solver.hpp). MUMPS allocates
// internally; it runs only on that fallback path. Same settings as Ipopt 3.11's MUMPS interface
// (silent, ICNTL(13) = 1 for a reliable inertia, no scaling). Not thread-safe (MUMPS is not).
#include <memory>
#include <span>

namespace wheelleg::linsolve::internal {

class MumpsFallback {
 public:
  enum class Result { kOk, kSingular, kError };
  /// The pattern, 1-based (i, j) triplets as given to MA27 (copied).
  MumpsFallback(int n, std::span<const int> irn, std::span<const int> icn);
  ~MumpsFallback();
  MumpsFallback(const MumpsFallback&) = delete;
  MumpsFallback& operator=(const MumpsFallback&) = delete;
  /// Analysis (first call) and numeric factorization; the values are copied.
  Result Factor(std::span<const double> values, int* negative_eigenvalues);
  /// In place; false if there is no factor or MUMPS fails.
  bool Solve(std::span<double> rhs);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace wheelleg::linsolve::internal
