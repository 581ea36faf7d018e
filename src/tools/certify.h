#pragma once
// craneguard validate --certify and --report: the certified clearance bound checked against the
// true mesh clearance, and the accuracy table per representation (docs/accuracy.md).

#include <cstdint>
#include <limits>
#include <string>

namespace craneguard::tools {

struct CertifyArgs {
  std::string model;
  std::string scene;
  std::string env_file;       ///< a real scan instead of the scene: the truth is its raw returns
  std::string env_cloud = "scan";
  std::string backend = "eobb";
  std::string link = "grabber";
  int poses = 1000;
  uint64_t seed = 1;
  double margin = 0.3;
  double range_noise = std::numeric_limits<double>::quiet_NaN();  ///< m, 1σ, for env_file
  bool json = false;
};

/// Prints the certification; throws (exit 1) when the truth is below the bound in the domain.
void RunCertify(const CertifyArgs& args);

/// Writes the accuracy table (markdown) to `path` ("-": standard output).
void RunAccuracyReport(const CertifyArgs& args, const std::string& path);

}  // namespace craneguard::tools
