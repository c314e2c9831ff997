#include "mumps_fallback.hpp"

#include <dmumps_c.h>

#include <vector>

namespace wheelleg::linsolve::internal {
namespace {
constexpr int kUseCommWorld =
    -987654;  // MUMPS's USE_COMM_WORLD (its examples; sequential MPI stub)
constexpr double kPivotTolerance = 1e-6;
}  // namespace

struct MumpsFallback::Impl {
  DMUMPS_STRUC_C id{};
  std::vector<int> irn, icn;
  std::vector<double> a;
  bool initialized = false, analysed = false, factored = false;
};

MumpsFallback::MumpsFallback(int n, std::span<const int> irn, std::span<const int> icn)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.irn.assign(irn.begin(), irn.end());
  m.icn.assign(icn.begin(), icn.end());
  m.a.assign(irn.size(), 0.0);
  m.id.job = -1;  // initialize
  m.id.par = 1;   // the host works (sequential MUMPS)
  m.id.sym = 2;   // general symmetric: LDL' with 1x1 and 2x2 pivots
  m.id.comm_fortran = kUseCommWorld;
  dmumps_c(&m.id);
  m.initialized = m.id.info[0] >= 0;
  m.id.icntl[0] = -1;  // no output of any kind
  m.id.icntl[1] = -1;
  m.id.icntl[2] = -1;
  m.id.icntl[3] = 0;
  m.id.n = n;
  m.id.nz = static_cast<int>(m.irn.size());
  m.id.nnz = static_cast<MUMPS_INT8>(m.irn.size());
  m.id.irn = m.irn.data();
  m.id.jcn = m.icn.data();
  m.id.a = m.a.data();
}

MumpsFallback::~MumpsFallback() {
  if (impl_ && impl_->initialized) {
    impl_->id.job = -2;  // terminate
    dmumps_c(&impl_->id);
  }
}

MumpsFallback::Result MumpsFallback::Factor(std::span<const double> values,
                                            int* negative_eigenvalues) {
  Impl& m = *impl_;
  m.factored = false;
  if (!m.initialized || values.size() != m.a.size()) return Result::kError;
  std::copy(values.begin(), values.end(), m.a.begin());
  m.id.icntl[5] = 0;    // ICNTL(6): no permutation / scaling to a zero-free diagonal
  m.id.icntl[7] = 0;    // ICNTL(8): no scaling
  m.id.icntl[9] = 0;    // ICNTL(10): no iterative refinement
  m.id.icntl[12] = 1;   // ICNTL(13): as Ipopt, for a reliable inertia
  m.id.icntl[13] = 50;  // ICNTL(14): workspace margin, percent
  // CNTL(1): relative pivot threshold, Ipopt's mumps_pivtol default 1e-6 (MUMPS's own 0.01 for a
  // symmetric matrix delays many more pivots: the planner's factorizations took 2x Ipopt's).
  m.id.cntl[0] = kPivotTolerance;
  if (!m.analysed) {
    m.id.job = 1;
    dmumps_c(&m.id);
    if (m.id.info[0] < 0) return Result::kError;
    m.analysed = true;
  }
  for (int attempt = 0; attempt < 8; ++attempt) {
    m.id.job = 2;
    dmumps_c(&m.id);
    if (m.id.info[0] != -8 && m.id.info[0] != -9) break;
    m.id.icntl[13] *= 2;  // not enough workspace: as Ipopt does
  }
  if (m.id.info[0] == -10) return Result::kSingular;
  if (m.id.info[0] < 0) return Result::kError;
  *negative_eigenvalues = m.id.infog[11];  // INFOG(12)
  m.factored = true;
  return Result::kOk;
}

bool MumpsFallback::Solve(std::span<double> rhs) {
  Impl& m = *impl_;
  if (!m.factored || rhs.size() != static_cast<std::size_t>(m.id.n)) return false;
  m.id.rhs = rhs.data();
  m.id.nrhs = 1;
  m.id.lrhs = m.id.n;
  m.id.job = 3;
  dmumps_c(&m.id);
  return m.id.info[0] >= 0;
}

}  // namespace wheelleg::linsolve::internal
