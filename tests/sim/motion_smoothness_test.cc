#include "craneguard/sim/motion_smoothness.h"

#include <gtest/gtest.h>

#include <cmath>

namespace craneguard {
namespace {

constexpr double kDt = 0.01;

// Drives a meter with joint speeds and clearances given as functions of time.
template <class Speed, class Tcp, class Clearance>
GoalSmoothness Drive(SmoothnessMeter* meter, double seconds, Speed speed, Tcp tcp, Clearance clearance) {
  for (int k = 1; k * kDt <= seconds + 1e-9; ++k) {
    const double t = k * kDt;
    meter->Observe(t, speed(t), tcp(t), clearance(t));
  }
  return meter->goal();
}

TEST(MotionSmoothness, StraightSteadyMotionHasNoReversalsNoOvershootAndRatioOne) {
  SmoothnessMeter meter({1.0, 0.5}, 0.3);
  const Eigen::Vector3d a(0, 0, 1), b(2, 0, 1);
  meter.Start(a, b);
  const GoalSmoothness m = Drive(
      &meter, 2.0, [](double) { return Eigen::Vector2d(0.4, -0.2); },
      [&](double t) -> Eigen::Vector3d { return a + (b - a) * (t / 2.0); }, [](double) { return 1.0; });
  EXPECT_EQ(m.total_joint_speed_reversals(), 0);
  EXPECT_NEAR(m.path_ratio, 1.0, 1e-9);
  EXPECT_NEAR(m.path_length, 2.0, 1e-9);
  EXPECT_EQ(m.height_overshoot, 0.0);
  EXPECT_EQ(m.approach_retreat_cycles, 0);
  EXPECT_EQ(m.peak_joint_acceleration[0], 0.0);
}

TEST(MotionSmoothness, ReversalsCountOnlyBeyondTheSpeedThresholdAndAccelerationIsTheLargestStep) {
  SmoothnessMeter meter({1.0}, 0.3);
  const auto tcp = [](double t) { return Eigen::Vector3d(t / 2, 0, 0); };
  const auto far = [](double) { return 1.0; };
  // A 0.5 Hz swing of ±0.3 rad/s for 2 s: + then −, one reversal; peak acceleration 0.3·π rad/s².
  meter.Start(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX());
  GoalSmoothness m = Drive(
      &meter, 2.0, [](double t) { return Eigen::Matrix<double, 1, 1>(0.3 * std::sin(M_PI * t)); }, tcp, far);
  EXPECT_EQ(m.joint_speed_reversals[0], 1);
  EXPECT_NEAR(m.peak_joint_acceleration[0], 0.3 * M_PI, 0.01);

  // The same swing with a ±0.04 rad/s chatter (below 5 % of 1 rad/s) wherever it is slow: the
  // chatter is no reversal, though its 0.08 rad/s steps make the peak acceleration 8 rad/s².
  meter.Start(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX());
  m = Drive(
      &meter, 2.0,
      [](double t) {
        const double v = 0.3 * std::sin(M_PI * t);
        const double chatter = (std::lround(t / kDt) % 2) ? 0.04 : -0.04;
        return Eigen::Matrix<double, 1, 1>(std::abs(v) < 0.05 ? chatter : v);
      },
      tcp, far);
  EXPECT_EQ(m.joint_speed_reversals[0], 1);
  EXPECT_GE(m.peak_joint_acceleration[0], 0.08 / kDt - 1e-9);
}

TEST(MotionSmoothness, SnakingAlongAFaceIsCountedAsApproachRetreatCycles) {
  // The bundled run's goal 0 before the fix: clearance 0.051 → 0.25 → 0.058 → 0.24 → 0.065 m.
  const double dips[] = {0.051, 0.25, 0.058, 0.24, 0.065, 0.5};
  SmoothnessMeter meter({1.0}, 0.3);
  meter.Start(Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, 0));
  GoalSmoothness m;
  const auto clearance = [&](double t) {
    const int i = std::min(5, static_cast<int>(t / 1.0));
    const double f = t - i;  // linear between the extremes, one second apart
    return i == 5 ? dips[5] : dips[i] + (dips[i + 1] - dips[i]) * f;
  };
  m = Drive(
      &meter, 6.0, [](double) { return Eigen::Matrix<double, 1, 1>(0.5); },
      [](double t) { return Eigen::Vector3d(t / 6, 0, 0); }, clearance);
  EXPECT_EQ(m.approach_retreat_cycles, 2);

  // A dip to 0.05 m with a 2 cm wobble there (below the 3 cm hysteresis) is not snaking.
  meter.Start(Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, 0));
  m = Drive(
      &meter, 4.0, [](double) { return Eigen::Matrix<double, 1, 1>(0.5); }, [](double t) { return Eigen::Vector3d(t / 4, 0, 0); },
      [](double t) { return t < 1 ? 0.5 - 0.45 * t : 0.05 + 0.01 * (1 - std::cos(2 * M_PI * t)); });
  EXPECT_EQ(m.approach_retreat_cycles, 0);
}

TEST(MotionSmoothness, HeightOvershootIsAboveBothStartAndGoalAndRatioCountsTheDetour) {
  SmoothnessMeter meter({1.0}, 0.3);
  const Eigen::Vector3d a(0, 0, 1), b(2, 0, 1.2);
  meter.Start(a, b);
  // Up 0.5 m over an obstacle and down again: a 3-leg path (0.7 + 2 + 0.5 m = 3.2 m; the line is ~2.01 m).
  const auto tcp = [&](double t) -> Eigen::Vector3d {
    if (t <= 1) return a + Eigen::Vector3d(0, 0, 0.7 * t);
    if (t <= 2) return Eigen::Vector3d(2 * (t - 1), 0, 1.7);
    return Eigen::Vector3d(2, 0, 1.7 - 0.5 * (t - 2));
  };
  const GoalSmoothness m = Drive(
      &meter, 3.0, [](double) { return Eigen::Matrix<double, 1, 1>(0.5); }, tcp, [](double) { return 1.0; });
  EXPECT_NEAR(m.height_overshoot, 0.5, 1e-9);
  EXPECT_NEAR(m.path_ratio, 3.2 / (b - a).norm(), 1e-6);

  GoalSmoothness other = m;
  other.approach_retreat_cycles = 3;
  other.path_ratio = 1.1;
  const GoalSmoothness all = CombineSmoothness({m, other});
  EXPECT_EQ(all.approach_retreat_cycles, 3);
  EXPECT_NEAR(all.path_ratio, m.path_ratio, 0);
  EXPECT_NEAR(all.path_length, 2 * m.path_length, 1e-12);
}

}  // namespace
}  // namespace craneguard
