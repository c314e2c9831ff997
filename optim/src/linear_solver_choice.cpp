// THE place where the linear solver inside Ipopt is chosen (`linear_solver: mumps | suitesparse`).
//
// HOOK for linsolve/ (issue 12, helper h11-lsolve): the SuiteSparse solver implements the MA27
// calling contract; wiring it means, in kSuiteSparse below, registering its entry points with
// Debian Ipopt 3.11's loader (LSL_setMA27, HSLLoader.h), setting "linear_solver" to "ma27" (and
// its options), returning true from LinearSolverAvailable(kSuiteSparse), and linking
// wheelleg::linsolve PRIVATE to wheelleg_optim. Nothing else in optim/, mpc/ or planner/ changes.
#include "linear_solver_choice.hpp"

namespace wheelleg::optim {

bool LinearSolverAvailable(LinearSolver solver) {
  switch (solver) {
    case LinearSolver::kMumps:
      return true;
    case LinearSolver::kSuiteSparse:
      return false;  // not wired yet (see the file comment)
  }
  return false;
}

bool ApplyLinearSolver(const IpoptOptions& options, Ipopt::OptionsList* list) {
  switch (options.linear_solver) {
    case LinearSolver::kMumps:
      list->SetStringValue("linear_solver", "mumps");
      list->SetIntegerValue("mumps_mem_percent", options.mumps_mem_percent);
      list->SetIntegerValue("mumps_scaling", 0);
      list->SetIntegerValue("mumps_permuting_scaling", 0);
      return true;
    case LinearSolver::kSuiteSparse:
      return false;  // not wired yet: every Solve() returns kLinearSolverUnavailable
  }
  return false;
}

}  // namespace wheelleg::optim
