#pragma once
/// @file alloc_counter.hpp
/// Counts heap allocations made by the current thread, in any build type: global operator new /
/// delete are replaced, and (outside sanitizer builds) malloc/calloc/realloc too, so Eigen's
/// allocations are seen as well. Use:
///
///     wheelleg::testing::AllocationScope scope;
///     RealTimeStep(...);
///     EXPECT_EQ(scope.count(), 0);

#include <cstddef>

namespace wheelleg::testing {

/// Allocations by this thread since construction.
class AllocationScope {
 public:
  AllocationScope();
  [[nodiscard]] std::size_t count() const;

 private:
  std::size_t start_;
};

/// Total allocations by this thread so far.
std::size_t ThreadAllocationCount();
/// True when malloc itself is counted (false under ASan, which owns malloc).
bool MallocIsCounted();

}  // namespace wheelleg::testing
