#include "craneguard/sim/failure_reason.h"

#include <cmath>

#include <gtest/gtest.h>

namespace craneguard {
namespace {

// Ten seconds of cycles from a motion function of time.
template <typename F>
std::vector<MotionSample> Motion(F&& f) {
  std::vector<MotionSample> s;
  for (int k = 0; k < 1000; ++k) s.push_back(f(k * 0.01));
  return s;
}

FailureContext Context() {
  FailureContext c;
  c.goal = Eigen::Vector3d(5, 0, 0);
  return c;
}

TEST(FailureReason, ToldApartFromTheMotion) {
  auto at_rest = [](bool filter, bool deadband, bool filter_stop = false) {
    return Motion([=](double) {
      MotionSample m;
      m.p_WG = Eigen::Vector3d(1, 0, 0);
      m.filter_changed = filter || filter_stop;
      m.filter_stop = filter_stop;
      m.in_deadband = deadband;
      return m;
    });
  };
  EXPECT_EQ(ClassifyFailure(at_rest(false, false), Context()), FailureReason::kLocalMinimum);
  EXPECT_EQ(ClassifyFailure(at_rest(true, false), Context()), FailureReason::kSafetyFilter);
  EXPECT_EQ(ClassifyFailure(at_rest(false, true), Context()), FailureReason::kDeadband);
  // The filter slows the command and the valves swallow the rest: the deadband holds it. A
  // filter that commands a stop holds it whatever the valves do.
  EXPECT_EQ(ClassifyFailure(at_rest(true, true), Context()), FailureReason::kDeadband);
  EXPECT_EQ(ClassifyFailure(at_rest(true, true, true), Context()), FailureReason::kSafetyFilter);
  const auto creeping = Motion([](double t) {
    MotionSample m;
    m.p_WG = Eigen::Vector3d(1 + 0.05 * t, 0, 0);  // 0.25 m in the last 5 s, towards the goal
    return m;
  });
  EXPECT_EQ(ClassifyFailure(creeping, Context()), FailureReason::kTooSlow);
  const auto swinging = Motion([](double t) {
    MotionSample m;
    m.p_WG = Eigen::Vector3d(1 + 0.2 * std::sin(2 * t), 0, 0);
    return m;
  });
  EXPECT_EQ(ClassifyFailure(swinging, Context()), FailureReason::kOscillating);
  FailureContext unreachable = Context();
  unreachable.goal_unreachable = true;
  EXPECT_EQ(ClassifyFailure(creeping, unreachable), FailureReason::kGoalUnreachable);
  auto untrusted = at_rest(false, false);
  for (auto& m : untrusted) m.untrusted = true;
  EXPECT_EQ(ClassifyFailure(untrusted, Context()), FailureReason::kUntrustedData);
  EXPECT_STREQ(ToString(FailureReason::kDeadband), "held by the deadband");
}

}  // namespace
}  // namespace craneguard
