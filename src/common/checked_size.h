#pragma once
// Size arithmetic on counts that come from files: a product or sum that would wrap is an error,
// never a smaller number that passes a bounds check.

#include <cstddef>
#include <optional>

namespace craneguard::internal {

/// a·b, or nothing when it does not fit in std::size_t.
inline std::optional<std::size_t> CheckedMul(std::size_t a, std::size_t b) {
  std::size_t r = 0;
  if (__builtin_mul_overflow(a, b, &r)) return std::nullopt;
  return r;
}

/// a + b, or nothing when it does not fit in std::size_t.
inline std::optional<std::size_t> CheckedAdd(std::size_t a, std::size_t b) {
  std::size_t r = 0;
  if (__builtin_add_overflow(a, b, &r)) return std::nullopt;
  return r;
}

/// True when `count` items of `each` bytes fit in `available` bytes (no wrap-around).
inline bool FitsIn(std::size_t count, std::size_t each, std::size_t available) {
  const auto need = CheckedMul(count, each);
  return need && *need <= available;
}

}  // namespace craneguard::internal
