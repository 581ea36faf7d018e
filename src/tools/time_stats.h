#pragma once
// Median, p99, max and mean of measured durations (or errors), for the tools' reports.

#include <vector>

namespace craneguard::tools {

struct TimeStats {
  double median = 0, p99 = 0, max = 0, mean = 0;
};

/// All zero for an empty list.
TimeStats Summarize(std::vector<double> values);

}  // namespace craneguard::tools
