#pragma once
/// @file sparse_ldl.hpp
/// Sparse symmetric indefinite linear solver: P K P' = L D L' with 1x1 pivots (SuiteSparse LDL),
/// fill-reducing ordering by AMD or by CAMD with a constraint set (the leading rows, e.g. the
/// primal variables of a KKT matrix [H A'; A -delta I], are all eliminated before the trailing
/// ones, the constraint rows); or with 2x2 pivot blocks fixed at analysis (AnalyseBlocks: e.g.
/// a zero-diagonal primal row paired with a constraint row). No pivoting at factorization time: the
/// ordering is fixed by the analysis, so a zero pivot is reported as singular rather than worked
/// around. The inertia is the signs of D (Sylvester's law of inertia).
///
/// Life cycle: Analyse(pattern) once per sparsity pattern (allocates: ordering, symbolic
/// factorization, the triplet -> factor-input map), then any number of Factor(values) /
/// Solve(rhs) pairs, which allocate nothing and throw nothing.
///
/// Matrix input: triplets (row, col) of the symmetric matrix K; an entry (i, j) and an entry
/// (j, i) denote the same element {i, j}, and repeated elements are summed (the MA27
/// convention: give each off-diagonal element in one triangle, either one). Indices are
/// 0-based unless index_base = 1 is given to Analyse.
///
/// Not thread-safe: one object per thread (Factor and Solve use the object's workspace).
/// docs/linsolve.md describes the algorithm, the singularity rule and the Ipopt shim.

#include <cstdint>
#include <span>
#include <vector>

namespace wheelleg::linsolve {

enum class LdlStatus {
  kOk,
  kSingular,          ///< a pivot |d| <= singular_pivot_tolerance (default: exactly 0)
  kNonFinite,         ///< a pivot is NaN or infinite (non-finite input, or overflow)
  kNotAnalysed,       ///< Factor before a successful Analyse
  kNotFactored,       ///< Solve before a successful Factor
  kInvalidDimension,  ///< dimension < 1, or num_leading outside [0, dimension]
  kIndexOutOfRange,   ///< a triplet index outside [index_base, index_base + dimension)
  kSizeMismatch,      ///< rows/cols/values/rhs spans of the wrong length
  kOrderingFailed,    ///< AMD/CAMD rejected the pattern or ran out of memory
  kInvalidBlocks,     ///< AnalyseBlocks: a set outside [0, n), a partner not mutual / not in
                      ///< range / in another set
};
const char* ToString(LdlStatus status);

enum class LdlOrdering {
  kConstrainedCamd,  ///< CAMD: rows [0, num_leading) before rows [num_leading, n)
  kAmd,              ///< plain AMD on the whole pattern
  kBlockCamd,        ///< AnalyseBlocks: CAMD over pivot blocks (1x1 and 2x2) with constraint sets
};

struct LdlOptions {
  /// A pivot d with |d| <= this is a zero pivot (kSingular). 0: exact zeros only. A relative
  /// rule is deliberately not used: the barrier terms of an interior-point KKT matrix make
  /// legitimate pivots span 20 orders of magnitude (docs/linsolve.md).
  double singular_pivot_tolerance = 0.0;
};

/// Result of Factor.
struct LdlFactorResult {
  LdlStatus status = LdlStatus::kNotAnalysed;
  int negative_eigenvalues = 0;  ///< number of d_k < 0 (valid if kOk)
  int positive_eigenvalues = 0;  ///< number of d_k > 0 (valid if kOk)
  int zero_pivot = -1;           ///< kSingular / kNonFinite: elimination step of the pivot
  /// min / max |eigenvalue| of the pivot blocks (|d_k| of a 1x1) over the completed steps
  double min_abs_pivot = 0.0;
  double max_abs_pivot = 0.0;
  [[nodiscard]] bool ok() const { return status == LdlStatus::kOk; }
};

class SparseLdlSolver {
 public:
  explicit SparseLdlSolver(const LdlOptions& options = {}) : options_(options) {}

  /// Symbolic analysis of the pattern (rows[k], cols[k]), k < rows.size() == cols.size(), of a
  /// dimension x dimension symmetric matrix; num_leading is used by kConstrainedCamd only.
  /// Invalid input (dimension, sizes, indices) is rejected before anything changes; otherwise
  /// the previous analysis and factorization are replaced. Allocates.
  [[nodiscard]] LdlStatus Analyse(int dimension, std::span<const int> rows,
                                  std::span<const int> cols, LdlOrdering ordering,
                                  int num_leading = 0, int index_base = 0);

  /// Symbolic analysis with 2x2 pivot blocks (docs/linsolve.md section 1): partner[i] = j and
  /// partner[j] = i (i != j) make rows i and j one 2x2 pivot block of D, eliminated as one step
  /// (consecutive in perm(), whatever their values: [0 a; a 0] is a valid pivot); partner[i] = -1
  /// a 1x1 pivot. set[i] in [0, dimension): CAMD eliminates every block of set s before any
  /// block of set s + 1 (both rows of a pair in one set). Indices of partner are 0-based
  /// whatever index_base. Bad rows/cols as Analyse; bad set/partner: kInvalidBlocks (nothing
  /// changes). Allocates.
  [[nodiscard]] LdlStatus AnalyseBlocks(int dimension, std::span<const int> rows,
                                        std::span<const int> cols, std::span<const int> set,
                                        std::span<const int> partner, int index_base = 0);

  /// Numeric factorization of the analysed pattern with values[k] for triplet k. A wrong
  /// values length changes nothing; a numeric failure (singular, non-finite) loses the previous
  /// factor (Solve then returns kNotFactored). Allocation-free.
  [[nodiscard]] LdlFactorResult Factor(std::span<const double> values);

  /// Solves K x = b in place (rhs: b in, x out, length dimension). Allocation-free.
  [[nodiscard]] LdlStatus Solve(std::span<double> rhs);

  [[nodiscard]] int dimension() const { return n_; }
  [[nodiscard]] int num_triplets() const { return static_cast<int>(map_.size()); }
  [[nodiscard]] bool analysed() const { return analysed_; }
  [[nodiscard]] bool factored() const { return factored_; }
  [[nodiscard]] LdlOrdering ordering() const { return ordering_; }
  /// Strictly-lower nonzeros of L (valid after Analyse).
  [[nodiscard]] int factor_nonzeros() const { return lp_.empty() ? 0 : lp_[n_]; }
  /// Number of 2x2 pivot blocks of the analysis (0 unless AnalyseBlocks with partners).
  [[nodiscard]] int two_by_two_blocks() const { return num_blocks2_; }
  /// Number of successful and failed Factor calls since the last Analyse.
  [[nodiscard]] std::uint64_t factorizations() const { return factorizations_; }
  /// The permutation: elimination step k eliminates row perm()[k].
  [[nodiscard]] const std::vector<int>& perm() const { return perm_; }
  [[nodiscard]] const LdlOptions& options() const { return options_; }
  void set_options(const LdlOptions& options) { options_ = options; }

 private:
  LdlOptions options_;
  LdlOrdering ordering_ = LdlOrdering::kAmd;
  int n_ = 0;
  bool analysed_ = false;
  bool factored_ = false;
  std::uint64_t factorizations_ = 0;
  // Permuted upper triangle (with diagonal) in CSC: ap_, ai_, ax_; map_[k]: triplet k -> ax_.
  std::vector<int> ap_, ai_, map_;
  std::vector<double> ax_;
  std::vector<int> perm_, pinv_;
  // LDL: column pointers, elimination tree, column counts, row indices; values and workspace.
  std::vector<int> lp_, parent_, lnz_, li_, flag_, pattern_;
  std::vector<double> lx_, d_, y_;
  // 2x2 blocks (permuted order): kind_[k] 0 a 1x1 pivot, 1 the first row of a block, 2 its
  // second; e_[k] the block's off-diagonal (at its first row); w_ the first rows' pending
  // values of the current row during Factor. Empty kind_: no blocks (SuiteSparse ldl_numeric).
  std::vector<signed char> kind_;
  std::vector<double> e_, w_;
  int num_blocks2_ = 0;

  // Shared tail of the analyses: the permuted upper triangle, the map, the symbolic factor.
  // forced: (first, second) permuted slots a 2x2 block needs even without a triplet.
  void BuildFactorPattern(std::span<const int> rows, std::span<const int> cols, int index_base,
                          std::vector<int> perm, std::vector<int> pinv);
  [[nodiscard]] LdlFactorResult FactorBlocks();
};

/// The start s of the trailing block of a KKT pattern: the smallest s such that no triplet
/// joins two different rows of [s, dimension), i.e. 1 + the largest min(i, j) over the
/// off-diagonal triplets (0 if there are none). For Ipopt's [W + D, J'; J, -delta I] with the
/// primal variables first, s <= the number of primal rows (trailing primal rows without
/// off-diagonal entries to later rows join the block, which is harmless for the ordering).
/// Indices as in SparseLdlSolver::Analyse; out-of-range triplets are ignored.
[[nodiscard]] int TrailingDiagonalBlockStart(int dimension, std::span<const int> rows,
                                             std::span<const int> cols, int index_base = 0);

}  // namespace wheelleg::linsolve
