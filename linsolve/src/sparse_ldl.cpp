#include "wheelleg/linsolve/sparse_ldl.hpp"

#include <algorithm>
#include <cmath>
#include <tuple>

extern "C" {
#include <amd.h>
#include <camd.h>
#include <ldl.h>
}

namespace wheelleg::linsolve {

const char* ToString(LdlStatus status) {
  switch (status) {
    case LdlStatus::kOk:
      return "ok";
    case LdlStatus::kSingular:
      return "singular";
    case LdlStatus::kNonFinite:
      return "non_finite";
    case LdlStatus::kNotAnalysed:
      return "not_analysed";
    case LdlStatus::kNotFactored:
      return "not_factored";
    case LdlStatus::kInvalidDimension:
      return "invalid_dimension";
    case LdlStatus::kIndexOutOfRange:
      return "index_out_of_range";
    case LdlStatus::kSizeMismatch:
      return "size_mismatch";
    case LdlStatus::kOrderingFailed:
      return "ordering_failed";
  }
  return "unknown";
}

LdlStatus SparseLdlSolver::Analyse(int dimension, std::span<const int> rows,
                                   std::span<const int> cols, LdlOrdering ordering, int num_leading,
                                   int index_base) {
  if (dimension < 1 || num_leading < 0 || num_leading > dimension) {
    return LdlStatus::kInvalidDimension;
  }
  if (rows.size() != cols.size()) return LdlStatus::kSizeMismatch;
  const int n = dimension;
  const std::size_t nz = rows.size();
  for (std::size_t k = 0; k < nz; ++k) {
    const int i = rows[k] - index_base, j = cols[k] - index_base;
    if (i < 0 || i >= n || j < 0 || j >= n) return LdlStatus::kIndexOutOfRange;
  }
  // Valid input: from here the previous analysis and factor are replaced.
  analysed_ = false;
  factored_ = false;
  factorizations_ = 0;
  // Pattern of K + K' without the diagonal (duplicates allowed: AMD/CAMD accept them), CSC.
  std::vector<int> count(n + 1, 0);
  for (std::size_t k = 0; k < nz; ++k) {
    const int i = rows[k] - index_base, j = cols[k] - index_base;
    if (i == j) continue;
    ++count[i + 1];
    ++count[j + 1];
  }
  for (int c = 0; c < n; ++c) count[c + 1] += count[c];
  std::vector<int> sym_p(count), sym_i(count[n] > 0 ? count[n] : 1);
  {
    std::vector<int> next(count.begin(), count.end() - 1);
    for (std::size_t k = 0; k < nz; ++k) {
      const int i = rows[k] - index_base, j = cols[k] - index_base;
      if (i == j) continue;
      sym_i[next[j]++] = i;
      sym_i[next[i]++] = j;
    }
  }
  std::vector<int> perm(n);
  int order_status = 0;
  if (ordering == LdlOrdering::kConstrainedCamd) {
    double control[CAMD_CONTROL], info[CAMD_INFO];
    camd_defaults(control);
    std::vector<int> set(n);
    for (int i = 0; i < n; ++i) set[i] = i < num_leading ? 0 : 1;
    order_status =
        camd_order(n, sym_p.data(), sym_i.data(), perm.data(), control, info, set.data());
    if (order_status != CAMD_OK && order_status != CAMD_OK_BUT_JUMBLED) {
      return LdlStatus::kOrderingFailed;
    }
  } else {
    double control[AMD_CONTROL], info[AMD_INFO];
    amd_defaults(control);
    order_status = amd_order(n, sym_p.data(), sym_i.data(), perm.data(), control, info);
    if (order_status != AMD_OK && order_status != AMD_OK_BUT_JUMBLED) {
      return LdlStatus::kOrderingFailed;
    }
  }
  std::vector<int> pinv(n, -1);
  for (int k = 0; k < n; ++k) {
    if (perm[k] < 0 || perm[k] >= n || pinv[perm[k]] != -1) return LdlStatus::kOrderingFailed;
    pinv[perm[k]] = k;
  }
  // The permuted upper triangle: triplet k lands in column max(pi, pj), row min(pi, pj);
  // repeated elements share one slot.
  std::vector<std::tuple<int, int, int>> entries;  // (column, row, triplet)
  entries.reserve(nz + n);
  for (std::size_t k = 0; k < nz; ++k) {
    const int pi = pinv[rows[k] - index_base], pj = pinv[cols[k] - index_base];
    entries.emplace_back(std::max(pi, pj), std::min(pi, pj), static_cast<int>(k));
  }
  std::sort(entries.begin(), entries.end());
  ap_.assign(n + 1, 0);
  ai_.clear();
  map_.assign(nz, -1);
  for (std::size_t e = 0; e < entries.size(); ++e) {
    const auto [c, r, k] = entries[e];
    const bool repeated =
        e > 0 && std::get<0>(entries[e - 1]) == c && std::get<1>(entries[e - 1]) == r;
    if (!repeated) {
      ai_.push_back(r);
      ++ap_[c + 1];
    }
    map_[k] = static_cast<int>(ai_.size()) - 1;
  }
  for (int c = 0; c < n; ++c) ap_[c + 1] += ap_[c];
  if (ai_.empty()) ai_.push_back(0);  // data() of an empty matrix must still be valid
  ax_.assign(ai_.size(), 0.0);
  lp_.assign(n + 1, 0);
  parent_.assign(n, 0);
  lnz_.assign(n, 0);
  flag_.assign(n, 0);
  pattern_.assign(n, 0);
  ldl_symbolic(n, ap_.data(), ai_.data(), lp_.data(), parent_.data(), lnz_.data(), flag_.data(),
               nullptr, nullptr);
  const int lnz = std::max(lp_[n], 1);
  li_.assign(lnz, 0);
  lx_.assign(lnz, 0.0);
  d_.assign(n, 0.0);
  y_.assign(n, 0.0);
  perm_ = std::move(perm);
  pinv_ = std::move(pinv);
  n_ = n;
  ordering_ = ordering;
  analysed_ = true;
  return LdlStatus::kOk;
}

LdlFactorResult SparseLdlSolver::Factor(std::span<const double> values) {
  LdlFactorResult r;
  if (!analysed_) {
    r.status = LdlStatus::kNotAnalysed;
    return r;
  }
  if (values.size() != map_.size()) {
    r.status = LdlStatus::kSizeMismatch;
    return r;
  }
  factored_ = false;
  ++factorizations_;
  std::fill(ax_.begin(), ax_.end(), 0.0);
  for (std::size_t k = 0; k < map_.size(); ++k) ax_[map_[k]] += values[k];
  const int n = n_;
  const int done = ldl_numeric(n, ap_.data(), ai_.data(), ax_.data(), lp_.data(), parent_.data(),
                               lnz_.data(), li_.data(), lx_.data(), d_.data(), y_.data(),
                               pattern_.data(), flag_.data(), nullptr, nullptr);
  // ldl_numeric stops at an exact zero pivot (returns its step); it does not stop on NaN.
  const int steps = std::min(done + 1, n);
  r.min_abs_pivot = steps > 0 ? std::abs(d_[0]) : 0.0;
  for (int k = 0; k < steps; ++k) {
    const double d = d_[k];
    if (!std::isfinite(d)) {
      r.status = LdlStatus::kNonFinite;
      r.zero_pivot = k;
      return r;
    }
    const double a = std::abs(d);
    r.min_abs_pivot = std::min(r.min_abs_pivot, a);
    r.max_abs_pivot = std::max(r.max_abs_pivot, a);
    if (a <= options_.singular_pivot_tolerance) {
      r.status = LdlStatus::kSingular;
      r.zero_pivot = k;
      return r;
    }
    if (d < 0.0) {
      ++r.negative_eigenvalues;
    } else {
      ++r.positive_eigenvalues;
    }
  }
  if (done < n) {  // exact zero, already caught above unless the tolerance is negative
    r.status = LdlStatus::kSingular;
    r.zero_pivot = done;
    return r;
  }
  factored_ = true;
  r.status = LdlStatus::kOk;
  return r;
}

LdlStatus SparseLdlSolver::Solve(std::span<double> rhs) {
  if (!factored_) return LdlStatus::kNotFactored;
  if (rhs.size() != static_cast<std::size_t>(n_)) return LdlStatus::kSizeMismatch;
  const int n = n_;
  ldl_perm(n, y_.data(), rhs.data(), perm_.data());
  ldl_lsolve(n, y_.data(), lp_.data(), li_.data(), lx_.data());
  ldl_dsolve(n, y_.data(), d_.data());
  ldl_ltsolve(n, y_.data(), lp_.data(), li_.data(), lx_.data());
  ldl_permt(n, rhs.data(), y_.data(), perm_.data());
  return LdlStatus::kOk;
}

int TrailingDiagonalBlockStart(int dimension, std::span<const int> rows, std::span<const int> cols,
                               int index_base) {
  int start = 0;
  const std::size_t nz = std::min(rows.size(), cols.size());
  for (std::size_t k = 0; k < nz; ++k) {
    const int i = rows[k] - index_base, j = cols[k] - index_base;
    if (i == j || i < 0 || j < 0 || i >= dimension || j >= dimension) continue;
    start = std::max(start, std::min(i, j) + 1);
  }
  return start;
}

}  // namespace wheelleg::linsolve
