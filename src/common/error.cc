#include "craneguard/common/error.h"

#include <cstdio>
#include <cstdlib>

namespace craneguard::internal {

void AbortOnFailedDemand(const char* condition, const char* file, int line) noexcept {
  std::fprintf(stderr, "craneguard: internal invariant failed: %s at %s:%d\n", condition, file, line);
  std::abort();
}

}  // namespace craneguard::internal
