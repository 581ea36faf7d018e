#pragma once
// A bench-only reference method, not a backend users configure: Debian's nanoflann k-d tree over
// the larger cloud of a pair, searched once per point of the smaller cloud with a radius bound
// (the margin, tightened by the previous cycle's closest pair: a warm start). `craneguard bench`
// and bench/distance_bench register it as "nanoflann" next to the real backends, so the same
// clouds and poses go through the same interface.

#include "craneguard/distance/backend_registry.h"

namespace craneguard::tools {

/// Registers "nanoflann" with the global registry (idempotent).
void RegisterNanoflannBaseline();

}  // namespace craneguard::tools
