#pragma once
/// @file
/// SimulateScan with a report after every scan line, for a command's progress display. Apart
/// from scanner_simulation.h so that the header most modules include stays free of
/// <functional>.

#include <functional>

#include "craneguard/environment/scanner_simulation.h"

namespace craneguard {

/// Called after each scan line with the lines done and the lines in the sweep.
using ScanLineCallback = std::function<void(int lines_done, int lines_total)>;

/// SimulateScan(world_W, scanner), calling `on_line` (may be empty) after every line. The scan
/// is the same as SimulateScan's. @throws ArgumentError when `world_W` has no triangles.
Scan SimulateScanWithProgress(const TriangleMesh& world_W, const ScannerConfig& scanner, const ScanLineCallback& on_line);

}  // namespace craneguard
