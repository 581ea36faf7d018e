#pragma once
// The message a LoadError carries, for tests that check what an error names.

#include <functional>
#include <string>

#include "craneguard/common/error.h"

namespace craneguard::test {

/// What `f` threw as a LoadError, or "no error".
inline std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const LoadError& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace craneguard::test
