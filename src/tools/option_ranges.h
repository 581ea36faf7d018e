#pragma once
// Valid ranges of numeric command-line options. CLI11's own Range lets NaN through (every
// comparison with NaN is false); this one does not, and its message names the option and range.

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>

#include <CLI/CLI.hpp>

namespace craneguard::tools {

/// Accepts a finite number in [lo, hi] (each value of a multi-value option is checked).
inline CLI::Validator Within(double lo, double hi) {
  std::ostringstream range;
  range << "[" << lo << ", " << hi << "]";
  const std::string text = range.str();
  return CLI::Validator(
      [lo, hi, text](std::string& value) -> std::string {
        char* end = nullptr;
        errno = 0;
        const double v = std::strtod(value.c_str(), &end);
        if (end == value.c_str() || *end != '\0') return "'" + value + "' is not a number";
        if (!std::isfinite(v) || v < lo || v > hi) return "'" + value + "' is outside the valid range " + text;
        return std::string();
      },
      "in " + text);
}

}  // namespace craneguard::tools
