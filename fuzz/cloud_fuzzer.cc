// libFuzzer target for the PLY and PCD readers (src/io/cloud_io.cc). The input is the file's
// bytes: one that starts with "ply" goes to the PLY parser, any other to the PCD parser (one
// binary for both keeps CI's build short; each reader has its own seeds). A LoadError is the right
// answer to a bad file; anything else (a crash, a sanitizer report, another exception, a point
// that is not finite, more points than the file declared) is a finding.

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "craneguard/common/error.h"
#include "io/cloud_parse.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  const std::vector<char> bytes(reinterpret_cast<const char*>(data), reinterpret_cast<const char*>(data) + size);
  try {
    craneguard::CloudReadReport report;
    const bool ply = size >= 3 && data[0] == 'p' && data[1] == 'l' && data[2] == 'y';
    const craneguard::PointCloud cloud = ply ? craneguard::internal::ParsePly(bytes, "fuzz.ply", &report)
                                             : craneguard::internal::ParsePcd(bytes, "fuzz.pcd", &report);
    if (!cloud.points.allFinite()) {
      std::fprintf(stderr, "cloud_fuzzer: a non-finite point was kept\n");
      std::abort();
    }
    if (cloud.size() + report.dropped_non_finite > report.points_in_file) {
      std::fprintf(stderr, "cloud_fuzzer: more points than the header declared\n");
      std::abort();
    }
  } catch (const craneguard::LoadError&) {
  }
  return 0;
}
