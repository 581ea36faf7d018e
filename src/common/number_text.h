#pragma once
// Numbers in error messages as people write them (1000, 0.25, 1e+39), not std::to_string's
// "1000.000000" or "0.000000" for 1e-30.

#include <sstream>
#include <string>

namespace craneguard::internal {

inline std::string NumberText(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

}  // namespace craneguard::internal
