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

/// The largest coordinate (m) a position option takes: the bound the cloud readers put on a
/// measured coordinate (io/local_origin.h), so every pose that can place a georeferenced cloud
/// (UTM eastings ~10^5-10^6 m, northings up to 10^7 m) is accepted, and nothing sillier.
inline constexpr double kMaxWorldCoordinate_m = 1e8;

/// The largest angle (rad) a pose option takes: many turns, still exact to far below a microradian.
inline constexpr double kMaxPoseAngle_rad = 1e6;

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
