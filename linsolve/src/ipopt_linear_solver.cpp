#include "wheelleg/linsolve/ipopt_linear_solver.hpp"

#include <HSLLoader.h>
#include <dlfcn.h>
#include <dmumps_c.h>

#include <IpOptionsList.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <mutex>
#include <span>
#include <vector>

#include "mumps_fallback.hpp"
#include "wheelleg/linsolve/sparse_ldl.hpp"

namespace wheelleg::linsolve {

namespace {

using Clock = std::chrono::steady_clock;

constexpr int kMagicKeep = 0x4c444c4b;  // "LDLK": IKEEP written by Analyse
constexpr int kMagicIw = 0x4c444c57;    // "LDLW": IW header written by a successful Factor
constexpr std::size_t kMaxPatterns = 32;
// A pattern whose LDL' failed in both orders this many times in a row goes straight to MUMPS
// (the two unpivoted attempts only cost time: the planner's KKT matrices, whose primal block has
// variables without a Hessian diagonal, fail every time), with an LDL' attempt again after every
// kLdlRetryEvery such direct factorizations (the values may have become factorizable).
constexpr int kMumpsDirectAfter = 2;
constexpr int kLdlRetryEvery = 16;

// One analysed sparsity pattern: its two orderings and the current factor's identity.
struct Entry {
  int n = 0;
  std::vector<int> irn, icn;  // the pattern as given (1-based)
  int generation = 0;
  std::uint64_t last_use = 0;
  SparseLdlSolver camd, amd;
  bool amd_analysed = false;
  std::unique_ptr<internal::MumpsFallback> mumps;  // created on the first fallback
  // Consecutive factorizations whose LDL' failed in both orders, and the factorizations sent
  // straight to MUMPS since the last LDL' attempt (see kMumpsDirectAfter).
  int ldl_failures_in_a_row = 0;
  int direct_since_ldl_try = 0;
  int active = -1;          // solver holding the current factor: 0 camd, 1 amd, 2 mumps, -1 none
  std::uint64_t stamp = 0;  // identity of the current factor (written into IW)
  SparseLdlSolver& solver(int which) { return which == 1 ? amd : camd; }
};

struct Registry {
  std::mutex mutex;
  std::vector<std::unique_ptr<Entry>> entries;
  int next_generation = 1;
  std::uint64_t clock = 0;
  std::uint64_t next_stamp = 1;
  bool force_mumps = false;
  bool force_failure = false;
  // The last successful factorization (GetLastFactor): its entry and the factor's stamp.
  int last_slot = -1, last_generation = 0;
  std::uint64_t last_stamp = 0;
  Ma27Statistics stats;
};

Registry& GetRegistry() {
  static Registry* registry = new Registry();  // never destroyed: usable during static exit
  return *registry;
}

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// Wall time inside linear-solver calls (LinearSolverWallTimeS), nanoseconds.
std::atomic<std::int64_t> g_linear_solver_ns{0};
// > 0 while this thread is inside an MA27 routine: its MUMPS calls are already timed there.
thread_local int t_in_ma27 = 0;

// Times one MA27 routine into g_linear_solver_ns (RAII).
class Ma27Timer {
 public:
  Ma27Timer() : start_(Clock::now()) { ++t_in_ma27; }
  ~Ma27Timer() {
    --t_in_ma27;
    g_linear_solver_ns.fetch_add(
        std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - start_).count(),
        std::memory_order_relaxed);
  }
  Ma27Timer(const Ma27Timer&) = delete;
  Ma27Timer& operator=(const Ma27Timer&) = delete;

 private:
  Clock::time_point start_;
};

Entry* Lookup(Registry& reg, int slot, int generation, int n) {
  if (slot < 0 || static_cast<std::size_t>(slot) >= reg.entries.size()) return nullptr;
  Entry* e = reg.entries[slot].get();
  if (e == nullptr || e->generation != generation || e->n != n) return nullptr;
  e->last_use = ++reg.clock;
  return e;
}

// The entry of pattern (n, irn, icn), analysing it if new. Null (and *status set) on failure.
Entry* FindOrAnalyse(Registry& reg, int n, int nz, const int* irn, const int* icn, int* slot,
                     LdlStatus* status, bool* hit) {
  *hit = false;
  for (std::size_t s = 0; s < reg.entries.size(); ++s) {
    Entry* e = reg.entries[s].get();
    if (e == nullptr || e->n != n || e->irn.size() != static_cast<std::size_t>(nz)) continue;
    if (nz > 0 && (std::memcmp(e->irn.data(), irn, sizeof(int) * nz) != 0 ||
                   std::memcmp(e->icn.data(), icn, sizeof(int) * nz) != 0)) {
      continue;
    }
    *slot = static_cast<int>(s);
    *hit = true;
    e->last_use = ++reg.clock;
    *status = LdlStatus::kOk;
    return e;
  }
  auto entry = std::make_unique<Entry>();
  entry->n = n;
  entry->irn.assign(irn, irn + nz);
  entry->icn.assign(icn, icn + nz);
  const std::span<const int> rows(entry->irn), cols(entry->icn);
  const int leading = TrailingDiagonalBlockStart(n, rows, cols, 1);
  *status = entry->camd.Analyse(n, rows, cols, LdlOrdering::kConstrainedCamd, leading, 1);
  if (*status != LdlStatus::kOk) return nullptr;
  entry->generation = reg.next_generation++;
  entry->last_use = ++reg.clock;
  std::size_t s = reg.entries.size();
  if (s >= kMaxPatterns) {  // replace the least recently used pattern
    s = 0;
    for (std::size_t i = 1; i < reg.entries.size(); ++i) {
      if (reg.entries[i]->last_use < reg.entries[s]->last_use) s = i;
    }
    reg.entries[s] = std::move(entry);
  } else {
    reg.entries.push_back(std::move(entry));
  }
  *slot = static_cast<int>(s);
  return reg.entries[s].get();
}

void WriteIwHeader(int* iw, int slot, const Entry& e, int nz) {
  iw[0] = kMagicIw;
  iw[1] = slot;
  iw[2] = e.generation;
  iw[3] = e.active;
  iw[4] = static_cast<int>(e.stamp & 0x7fffffffu);
  iw[5] = static_cast<int>((e.stamp >> 31) & 0x7fffffffu);
  iw[6] = nz;
  iw[7] = e.n;
}

std::uint64_t IwStamp(const int* iw) {
  return static_cast<std::uint64_t>(iw[4]) | (static_cast<std::uint64_t>(iw[5]) << 31);
}

}  // namespace

namespace ma27 {

void Initialize(int* icntl, double* cntl) {
  std::fill(icntl, icntl + 30, 0);
  icntl[0] = 6;  // ICNTL(1), ICNTL(2): message streams (unused: this code prints nothing)
  icntl[1] = 6;
  std::fill(cntl, cntl + 5, 0.0);
  cntl[0] = 0.1;  // CNTL(1): pivot threshold (no pivoting here: recorded, not used)
  cntl[1] = 1.0;  // CNTL(2): full-matrix switch (unused)
  cntl[2] = 0.0;  // CNTL(3): |pivot| <= CNTL(3) is a zero pivot
}

void Analyse(int* n, int* nz, const int* irn, const int* icn, int* /*iw*/, int* /*liw*/, int* ikeep,
             int* /*iw1*/, int* nsteps, int* /*iflag*/, int* /*icntl*/, double* /*cntl*/, int* info,
             double* ops) {
  const Ma27Timer timer;
  const Clock::time_point start = Clock::now();
  std::fill(info, info + 20, 0);
  Registry& reg = GetRegistry();
  const std::lock_guard<std::mutex> lock(reg.mutex);
  ++reg.stats.analyses;
  if (*n < 1) {
    info[0] = -1;
    info[1] = *n;
    return;
  }
  if (*nz < 0) {
    info[0] = -2;
    info[1] = *nz;
    return;
  }
  int out_of_range = 0;
  for (int k = 0; k < *nz; ++k) {
    if (irn[k] < 1 || irn[k] > *n || icn[k] < 1 || icn[k] > *n) ++out_of_range;
  }
  if (out_of_range > 0) {  // MA27's warning 1 (Ipopt treats it as fatal); nothing analysed
    info[0] = 1;
    info[1] = out_of_range;
    return;
  }
  int slot = -1;
  bool hit = false;
  LdlStatus status = LdlStatus::kOk;
  Entry* e = FindOrAnalyse(reg, *n, *nz, irn, icn, &slot, &status, &hit);
  if (e == nullptr) {
    info[0] = ma27::kFatalAnalysis;
    ++reg.stats.failures;
    return;
  }
  if (hit) ++reg.stats.analysis_cache_hits;
  ikeep[0] = kMagicKeep;
  ikeep[1] = slot;
  ikeep[2] = e->generation;
  *nsteps = 1;
  *ops = 0.0;
  info[4] = std::max(*nz, 1);  // INFO(5): LA needed (the values only: factors live here)
  info[5] = ma27::kIwHeader;   // INFO(6): LIW needed
  info[8] = e->camd.factor_nonzeros() + *n;  // INFO(9): reals in the factor (L and D)
  reg.stats.analysis_time_s += Seconds(start);
}

void Factor(int* n, int* nz, const int* irn, const int* icn, double* a, int* la, int* iw, int* liw,
            int* ikeep, int* /*nsteps*/, int* maxfrt, int* /*iw1*/, int* /*icntl*/, double* cntl,
            int* info) {
  const Ma27Timer timer;
  const Clock::time_point start = Clock::now();
  std::fill(info, info + 20, 0);
  Registry& reg = GetRegistry();
  const std::lock_guard<std::mutex> lock(reg.mutex);
  if (*n < 1 || *nz < 0) {
    info[0] = *n < 1 ? -1 : -2;
    info[1] = *n < 1 ? *n : *nz;
    return;
  }
  if (*liw < ma27::kIwHeader || *la < std::max(*nz, 1)) {
    const bool iw_short = *liw < ma27::kIwHeader;
    info[0] = iw_short ? -3 : -4;
    info[1] = iw_short ? ma27::kIwHeader : std::max(*nz, 1);
    ++reg.stats.workspace_requests;
    return;
  }
  iw[0] = 0;                // no valid factor in IW until the end
  if (reg.force_failure) {  // tests: the whole chain (CAMD, AMD, MUMPS) failed
    info[0] = ma27::kFatalNonFinite;
    info[1] = 1;
    ++reg.stats.failures;
    reg.stats.factor_time_s += Seconds(start);
    return;
  }
  int slot = ikeep[0] == kMagicKeep ? ikeep[1] : -1;
  Entry* e = slot >= 0 ? Lookup(reg, slot, ikeep[2], *n) : nullptr;
  if (e != nullptr && e->irn.size() != static_cast<std::size_t>(*nz)) e = nullptr;
  if (e == nullptr) {  // IKEEP stale (pattern evicted) or never analysed: analyse now
    bool hit = false;
    LdlStatus status = LdlStatus::kOk;
    e = FindOrAnalyse(reg, *n, *nz, irn, icn, &slot, &status, &hit);
    if (e == nullptr) {
      info[0] = status == LdlStatus::kIndexOutOfRange ? 1 : ma27::kFatalAnalysis;
      ++reg.stats.failures;
      return;
    }
    ikeep[0] = kMagicKeep;
    ikeep[1] = slot;
    ikeep[2] = e->generation;
  }
  ++reg.stats.factorizations;
  LdlOptions options;
  options.singular_pivot_tolerance = std::isfinite(cntl[2]) && cntl[2] > 0.0 ? cntl[2] : 0.0;
  const std::span<const double> values(a, static_cast<std::size_t>(*nz));
  e->camd.set_options(options);
  e->active = -1;
  // Ipopt raises CNTL(1) above its ma27_pivtol default only after a back-solve failed its
  // residual test (IncreaseQuality): from then on, in that solve, MUMPS factorizes.
  const bool quality_request = cntl[0] > 1.5 * ma27::kIpoptDefaultPivtol;
  if (quality_request) ++reg.stats.quality_requests;
  LdlFactorResult r;
  r.status = LdlStatus::kNonFinite;
  const bool direct = !quality_request && !reg.force_mumps &&
                      e->ldl_failures_in_a_row >= kMumpsDirectAfter &&
                      e->direct_since_ldl_try < kLdlRetryEvery;
  if (direct) {
    ++e->direct_since_ldl_try;
    ++reg.stats.mumps_direct;
  }
  const bool try_ldl = !quality_request && !direct;
  if (try_ldl) {
    e->direct_since_ldl_try = 0;
    r = e->camd.Factor(values);
  }
  int which = 0;
  if (try_ldl && (r.status == LdlStatus::kSingular || r.status == LdlStatus::kNonFinite)) {
    ++reg.stats.amd_retries;
    if (!e->amd_analysed) {
      e->amd_analysed =
          e->amd.Analyse(*n, e->irn, e->icn, LdlOrdering::kAmd, 0, 1) == LdlStatus::kOk;
    }
    if (e->amd_analysed) {
      e->amd.set_options(options);
      const LdlFactorResult retry = e->amd.Factor(values);
      if (retry.ok()) ++reg.stats.amd_retry_successes;
      // A non-finite CAMD factor with a singular AMD one: the matrix is singular.
      if (retry.ok() || retry.status == LdlStatus::kSingular) {
        r = retry;
        which = 1;
      }
    }
  }
  if (try_ldl) e->ldl_failures_in_a_row = r.ok() ? 0 : e->ldl_failures_in_a_row + 1;
  if (!r.ok() || reg.force_mumps || quality_request) {
    // Both unpivoted orderings met a zero / non-finite pivot (which does not prove K singular:
    // [0 1; 1 0] has no 1x1 pivot order): MUMPS with pivoting decides.
    ++reg.stats.mumps_fallbacks;
    if (!e->mumps) e->mumps = std::make_unique<internal::MumpsFallback>(*n, e->irn, e->icn);
    int negative = 0;
    const internal::MumpsFallback::Result m = e->mumps->Factor(values, &negative);
    if (m == internal::MumpsFallback::Result::kOk) {
      ++reg.stats.mumps_fallback_successes;
      r = LdlFactorResult{};
      r.status = LdlStatus::kOk;
      r.negative_eigenvalues = negative;
      which = 2;
    } else if (m == internal::MumpsFallback::Result::kSingular) {
      r.status = LdlStatus::kSingular;
    } else {
      r.status = LdlStatus::kNonFinite;
    }
  }
  if (r.ok()) {
    e->active = which;
    e->stamp = reg.next_stamp++;
    WriteIwHeader(iw, slot, *e, *nz);
    reg.last_slot = slot;
    reg.last_generation = e->generation;
    reg.last_stamp = e->stamp;
    info[8] = (which == 2 ? e->camd : e->solver(which)).factor_nonzeros() + *n;  // INFO(9)
    info[14] = r.negative_eigenvalues;                                           // INFO(15)
    *maxfrt = 1;
    reg.stats.last_negative_eigenvalues = r.negative_eigenvalues;
  } else if (r.status == LdlStatus::kSingular) {
    info[0] = -5;
    info[1] = std::max(r.zero_pivot, 0) + 1;  // INFO(2): the step of the zero pivot
    ++reg.stats.singular;
  } else {
    info[0] = ma27::kFatalNonFinite;
    info[1] = std::max(r.zero_pivot, 0) + 1;
    ++reg.stats.failures;
  }
  reg.stats.factor_time_s += Seconds(start);
}

void Solve(int* n, double* a, int* la, int* iw, int* liw, double* /*w*/, int* /*maxfrt*/,
           double* rhs, int* /*iw1*/, int* /*nsteps*/, int* /*icntl*/, double* /*cntl*/) {
  const Ma27Timer timer;
  const Clock::time_point start = Clock::now();
  Registry& reg = GetRegistry();
  const std::lock_guard<std::mutex> lock(reg.mutex);
  ++reg.stats.solves;
  const std::size_t count = *n > 0 ? static_cast<std::size_t>(*n) : 0;
  auto fail = [&] {  // MA27CD has no status argument: a NaN solution is Ipopt's signal
    std::fill(rhs, rhs + count, std::numeric_limits<double>::quiet_NaN());
    ++reg.stats.solve_failures;
    reg.stats.solve_time_s += Seconds(start);
  };
  if (*liw < ma27::kIwHeader || iw[0] != kMagicIw || iw[3] < 0 || iw[3] > 2) return fail();
  Entry* e = Lookup(reg, iw[1], iw[2], *n);
  const int nz = iw[6];
  if (e == nullptr || nz < 0 || nz > *la || e->irn.size() != static_cast<std::size_t>(nz)) {
    return fail();
  }
  const int which = iw[3];
  const std::span<const double> values(a, static_cast<std::size_t>(nz));
  const std::span<double> x(rhs, count);
  if (e->active != which || e->stamp != IwStamp(iw)) {
    // Another Ipopt interface with the same pattern factorized since: this interface's values
    // are still in A(1..NZ) (Factor does not overwrite them).
    ++reg.stats.solve_refactorizations;
    e->active = -1;
    bool ok = false;
    if (which == 2) {
      int negative = 0;
      ok = e->mumps && e->mumps->Factor(values, &negative) == internal::MumpsFallback::Result::kOk;
    } else if (which == 0 || e->amd_analysed) {
      ok = e->solver(which).Factor(values).ok();
    }
    if (!ok) return fail();
    e->active = which;
    e->stamp = IwStamp(iw);
  }
  const bool solved = which == 2 ? e->mumps->Solve(x) : e->solver(which).Solve(x) == LdlStatus::kOk;
  if (!solved) return fail();
  reg.stats.solve_time_s += Seconds(start);
}

void ForceFailureForTesting(bool force) {
  Registry& reg = GetRegistry();
  const std::lock_guard<std::mutex> lock(reg.mutex);
  reg.force_failure = force;
}

void ForceMumpsFallbackForTesting(bool force) {
  Registry& reg = GetRegistry();
  const std::lock_guard<std::mutex> lock(reg.mutex);
  reg.force_mumps = force;
}

}  // namespace ma27

bool RegisterSuiteSparseMa27() {
  static const bool registered = [] {
    LSL_setMA27(&ma27::Analyse, &ma27::Factor, &ma27::Solve, &ma27::Initialize);
    return LSL_isMA27available() != 0;
  }();
  return registered;
}

bool ConfigureSuiteSparseMa27(Ipopt::OptionsList* options) {
  if (options == nullptr || !RegisterSuiteSparseMa27()) return false;
  return options->SetStringValue("linear_solver", "ma27") &&
         options->SetStringValue("linear_system_scaling", "none");
}

LastFactor GetLastFactor() {
  Registry& reg = GetRegistry();
  const std::lock_guard<std::mutex> lock(reg.mutex);
  LastFactor f;
  const Entry* e =
      reg.last_slot >= 0 && static_cast<std::size_t>(reg.last_slot) < reg.entries.size()
          ? reg.entries[reg.last_slot].get()
          : nullptr;
  if (e == nullptr || e->generation != reg.last_generation || e->stamp != reg.last_stamp ||
      e->active < 0) {
    return f;
  }
  f.valid = true;
  f.dimension = e->n;
  f.id = reg.last_stamp;
  f.pivoted = e->active == 2;
  return f;
}

bool SolveWithLastFactor(std::uint64_t id, std::span<double> rhs) {
  const Ma27Timer timer;
  Registry& reg = GetRegistry();
  const std::lock_guard<std::mutex> lock(reg.mutex);
  if (reg.last_slot < 0 || static_cast<std::size_t>(reg.last_slot) >= reg.entries.size()) {
    return false;
  }
  Entry* e = reg.entries[reg.last_slot].get();
  if (e == nullptr || e->generation != reg.last_generation || e->stamp != id || e->active < 0 ||
      rhs.size() != static_cast<std::size_t>(e->n)) {
    return false;
  }
  if (e->active == 2) return e->mumps && e->mumps->Solve(rhs);
  return e->solver(e->active).Solve(rhs) == LdlStatus::kOk;
}

double LinearSolverWallTimeS() {
  return 1e-9 * static_cast<double>(g_linear_solver_ns.load(std::memory_order_relaxed));
}

Ma27Statistics GetMa27Statistics() {
  Registry& reg = GetRegistry();
  const std::lock_guard<std::mutex> lock(reg.mutex);
  return reg.stats;
}

void ResetMa27Statistics() {
  Registry& reg = GetRegistry();
  const std::lock_guard<std::mutex> lock(reg.mutex);
  reg.stats = Ma27Statistics{};
}

}  // namespace wheelleg::linsolve

// The timing wrapper of MUMPS's C entry point (LinearSolverWallTimeS): the process's calls of
// dmumps_c (Ipopt's MUMPS interface, the fallback above) come here and go on to libdmumps.
extern "C" void dmumps_c(DMUMPS_STRUC_C* id) {
  using Fn = void (*)(DMUMPS_STRUC_C*);
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): dlsym returns void*
  static const Fn real = reinterpret_cast<Fn>(dlsym(RTLD_NEXT, "dmumps_c"));
  if (real == nullptr) {
    std::fputs("wheelleg linsolve: dmumps_c not found after the timing wrapper\n", stderr);
    std::abort();
  }
  if (wheelleg::linsolve::t_in_ma27 > 0) {
    real(id);
    return;
  }
  const auto start = std::chrono::steady_clock::now();
  real(id);
  wheelleg::linsolve::g_linear_solver_ns.fetch_add(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start)
          .count(),
      std::memory_order_relaxed);
}
