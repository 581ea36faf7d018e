// The per-cycle path allocates nothing: forward kinematics and Jacobians here; the distance
// queries and the controller step join as they are built.

#include <gtest/gtest.h>

#include "craneguard/kinematics/kinematics.h"
#include "craneguard/model/urdf_loader.h"
#include "rt/allocation_counter.h"
#include "test_paths.h"

namespace craneguard {
namespace {

TEST(NoAllocation, CounterSeesAnAllocation) {
  const std::size_t before = test::AllocationCount();
  auto* p = new std::vector<int>(100);
  delete p;
  EXPECT_GT(test::AllocationCount(), before);  // the counter itself works
  if (test::CountsMalloc()) {
    const std::size_t b = test::AllocationCount();
    Eigen::VectorXd v(1000);
    v.setZero();
    EXPECT_GT(test::AllocationCount(), b) << "Eigen's heap use must be counted";
  }
}

TEST(NoAllocation, KinematicsCycle) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf(), {.load_geometry = false});
  KinematicsData data(crane);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(crane.num_positions());
  Eigen::Matrix3Xd J_G(3, crane.num_actuated());
  Eigen::Matrix3Xd J_O(3, crane.num_actuated());
  const int grabber = crane.FindLink("grabber");
  const std::size_t before = test::AllocationCount();
  for (int cycle = 0; cycle < 1000; ++cycle) {
    q[0] = 0.001 * cycle;
    ComputeForwardKinematics(crane, q, &data);
    ComputeTcpJacobian(crane, data, J_G);
    const Eigen::Vector3d p_WO = data.X_WL[static_cast<std::size_t>(grabber)] * Eigen::Vector3d(0.3, 0, -0.8);
    ComputePointJacobian(crane, data, grabber, p_WO, JacobianColumns::kActuated, J_O);
  }
  EXPECT_EQ(test::AllocationCount(), before);
}

}  // namespace
}  // namespace craneguard
