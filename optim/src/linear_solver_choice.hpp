#pragma once
// The hook for the choice of Ipopt's linear solver (private to optim/).
#include <IpOptionsList.hpp>

#include "wheelleg/optim/ipopt_solver.hpp"

namespace wheelleg::optim {

/// Sets the options of options.linear_solver on Ipopt's option list; false if that solver is not
/// available in this build (IpoptSolver::Solve then returns kLinearSolverUnavailable).
bool ApplyLinearSolver(const IpoptOptions& options, Ipopt::OptionsList* list);

}  // namespace wheelleg::optim
