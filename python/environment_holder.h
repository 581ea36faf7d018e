#pragma once
// The Python `Environment`: one EnvironmentModel and the report of how it was built, as the
// builders return both.

#include "craneguard/distance/distance_backend.h"
#include "craneguard/environment/environment.h"

namespace craneguard::python {

struct Environment {
  EnvironmentModel model;
  EnvironmentReport report;

  /// The object a backend or world takes, as the scenario runner builds it.
  ObjectGeometry Geometry() const { return EnvironmentGeometry(model); }
};

}  // namespace craneguard::python
