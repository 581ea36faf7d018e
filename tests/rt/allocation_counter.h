#pragma once
// Counts heap allocations in this test program: operator new always, and malloc/calloc/realloc
// (which Eigen uses) when the build is not sanitized (the sanitizers own malloc there).

#include <cstddef>

namespace craneguard::test {

/// Allocations since the program started.
std::size_t AllocationCount();
/// True when malloc itself is counted, not only operator new.
bool CountsMalloc();

}  // namespace craneguard::test
