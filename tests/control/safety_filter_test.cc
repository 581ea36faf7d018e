// The safety filter: its stop prediction is the simulator's motion, and in closed loop with
// slow, delayed hydraulics it keeps every point out of d_safe.

#include "craneguard/control/safety_filter.h"

#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "craneguard/control/apf_controller.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/kinematics/inverse_kinematics.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/sim/crane_sim.h"
#include "craneguard/sim/judge.h"
#include "test_paths.h"

namespace craneguard {
namespace {

Eigen::VectorXd Start(const RobotModel& crane) {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(crane.num_positions());
  q << 0.0, 0.5, -1.2, 0.3, 0, 0;
  SetPlumbPassiveAngles(crane, &q);
  return q;
}

ActuatorParams Sluggish(bool compensated) {
  ActuatorParams a;
  a.time_constant = 0.35;
  a.deadband = 0.12;
  a.deadband_compensation = compensated;
  a.max_acceleration_factor = 1.0;
  a.command_delay = 0.03;  // three control periods in flight
  a.pendulum_damping = 0.15;
  return a;
}

// What the filter predicts for "send c now, then ramp to zero" is what the simulated crane does.
TEST(SafetyFilter, StopPredictionIsTheSimulatorsMotion) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf(), {.load_geometry = false});
  for (bool compensated : {true, false}) {
    const ActuatorParams a = Sluggish(compensated);
    SafetyFilterParams p;
    SafetyFilter filter(crane, a, p);
    CraneSim sim(crane, Start(crane), a);
    Eigen::VectorXd u(4);
    u << 0.15, -0.1, 0.2, 0.25;  // fast enough to saturate the acceleration limit
    for (int k = 0; k < 40; ++k) {
      filter.Commit(u);
      sim.Advance(u, p.control_period);
    }
    FilterVector c(4);
    c << 0.2, -0.15, 0.25, 0.3;
    const double ramp = 0.2;
    std::array<FilterVector, SafetyFilter::kMaxCheckpoints> stop;
    const int n = filter.PredictStop(c, ramp, &stop);
    ASSERT_GT(n, 2);
    Eigen::VectorXd q_before = sim.q().head(4);
    sim.Advance(c, p.control_period);
    for (int i = 1; i < 400; ++i) {
      const double scale = std::max(0.0, 1.0 - i * p.control_period / ramp);
      sim.Advance(Eigen::VectorXd(c * scale), p.control_period);
    }
    const Eigen::VectorXd moved = sim.q().head(4) - q_before;
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(stop[static_cast<std::size_t>(n - 1)][j], moved[j], 2e-3 + 0.01 * std::abs(moved[j])) << "joint " << j << (compensated ? " compensated" : " uncompensated");
  }
}

// A wall of points in the TCP's way, the goal behind it, hydraulics slow and delayed: the crane
// stops short of d_safe.
TEST(SafetyFilter, ClosedLoopStopsBeforeDSafeWithSlowDelayedHydraulics) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf());
  const Eigen::VectorXd q0 = Start(crane);
  KinematicsData kin(crane);
  ComputeForwardKinematics(crane, q0, &kin);
  const Eigen::Vector3d p_WG = TcpPosition(crane, kin);
  // A 1.6 m × 2 m wall across x, 0.7 m ahead of the TCP, from the floor up past the TCP.
  PointCloud wall;
  std::vector<float> xyz;
  for (double y = -0.8; y <= 0.8; y += 0.03)
    for (double z = 0.0; z <= p_WG.z() + 0.5; z += 0.03) xyz.insert(xyz.end(), {float(p_WG.x() + 0.7), float(p_WG.y() + y), float(z)});
  wall.points = Eigen::Map<Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
  CollisionRules rules;
  rules.self_collision = false;
  rules.points_per_link = 300;
  CollisionWorld world(crane, rules, ObjectGeometry{"wall", wall, nullptr, nullptr},
                       CreateBackend(ParseBackendConfig("distance: {backend: brute, margin: 0.3}", "t")));
  ApfParams params;
  params.d_safe = 0.08;
  params.p_dot_max = 0.35;
  params.k_v = 0.6;
  const ActuatorParams a = Sluggish(true);
  ApfController controller(crane, params, a);
  CraneSim sim(crane, q0, a);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(4);
  double closest = std::numeric_limits<double>::infinity();
  int changed = 0;
  for (int k = 0; k < 800; ++k) {
    ASSERT_EQ(world.Update(sim.q()), WorldStatus::kOk);
    closest = std::min(closest, world.MinDistance());
    ApfStepInfo info;
    controller.Step(world, sim.q(), p_WG + Eigen::Vector3d(1.5, 0, 0), true, u, &info);
    changed += info.filter.changed;
    sim.Advance(u, params.control_period);
  }
  EXPECT_GT(changed, 0) << "the wall must make the filter act";
  // The clouds' own sampling error is d_safe's business; the filter keeps d_safe in their terms
  // up to its first-order geometry (a few mm).
  EXPECT_GT(closest, params.d_safe - 0.01);
  EXPECT_LT(closest, 0.3) << "the crane must have come near the wall";
}

// A goal the crane reaches for with its telescope at full retraction speed, the hydraulics slow
// and delayed: the filter brakes the telescope (and every joint) to its end stop within the
// hydraulics' deceleration, so no joint arrives at a limit faster than the cushioning takes. The
// same command unfiltered drives the telescope into its stop (the measurement sees impacts).
TEST(SafetyFilter, JointsBrakeToTheirEndStopsInsteadOfHittingThem) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf());
  const Eigen::VectorXd q0 = Start(crane);
  KinematicsData kin(crane);
  ComputeForwardKinematics(crane, q0, &kin);
  const Eigen::Vector3d p_WG = TcpPosition(crane, kin);
  PointCloud far;  // nothing near the crane
  far.points = Eigen::Vector3f(30, 30, 30);
  CollisionRules rules;
  rules.self_collision = false;
  rules.points_per_link = 300;
  CollisionWorld world(crane, rules, ObjectGeometry{"far", far, nullptr, nullptr},
                       CreateBackend(ParseBackendConfig("distance: {backend: brute, margin: 0.3}", "t")));
  ApfParams params;
  params.d_safe = 0.08;
  params.p_dot_max = 0.6;
  params.k_v = 1.5;
  const ActuatorParams a = Sluggish(true);
  // In towards the column and down: the telescope retracts to its stop on the way.
  const Eigen::Vector3d goal = p_WG + Eigen::Vector3d(-1.6, 0, -0.3);
  ApfController controller(crane, params, a);
  CraneSim sim(crane, q0, a);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(4);
  int at_limit = 0, limits_watched = 0;
  const int telescope = crane.joint(crane.FindJoint("telescope")).q_index;
  for (int k = 0; k < 1000; ++k) {
    ASSERT_EQ(world.Update(sim.q()), WorldStatus::kOk);
    ApfStepInfo info;
    controller.Step(world, sim.q(), goal, true, u, &info);
    limits_watched += info.filter.joint_limits > 0;
    sim.Advance(u, params.control_period);
    at_limit += sim.q()[telescope] < 1e-3;
  }
  EXPECT_GT(limits_watched, 0) << "the telescope's stop must come within reach of its braking";
  EXPECT_GT(at_limit, 0) << "the telescope must have been driven to its limit";
  EXPECT_EQ(sim.end_stop_impacts().count, 0) << "the worst at " << 100 * sim.end_stop_impacts().worst_fraction << " % of top speed";

  // The measurement itself: full retraction, unfiltered, hits the stop at full speed.
  CraneSim raw(crane, q0, a);
  Eigen::VectorXd in = Eigen::VectorXd::Zero(4);
  in[3] = -crane.joint(crane.FindJoint("telescope")).max_velocity;
  for (int k = 0; k < 300; ++k) raw.Advance(in, params.control_period);
  EXPECT_GE(raw.end_stop_impacts().count, 1);
  EXPECT_GT(raw.end_stop_impacts().worst_fraction, 0.5);
}

// The grabber swings over the ground while the TCP is driven down into it. Its claw tips stand
// 0.31 m beside the swing hinge's plumb line, so as it tilts they drop towards the ground: a
// swing allowance of horizontal motion alone reads nothing there (the ground's normal is
// vertical). Every link's true clearance from the ground, judged at every 1 ms step against the
// true meshes, stays at or above d_safe, whichever way the swing was set going.
TEST(SafetyFilter, ASwingingGrabbersDropAsItTiltsIsAllowedFor) {
  const RobotModel crane = LoadUrdf(test::CraneUrdf());
  const Eigen::VectorXd q0 = Start(crane);
  KinematicsData kin(crane);
  ComputeForwardKinematics(crane, q0, &kin);
  const Eigen::Vector3d p_WG = TcpPosition(crane, kin);
  const int grabber = crane.FindLink("grabber");
  const TriangleMesh& g = crane.link(grabber).collision_mesh;
  double lowest = std::numeric_limits<double>::infinity();
  for (Eigen::Index v = 0; v < g.vertices.cols(); ++v)
    lowest = std::min(lowest, (kin.X_WL[static_cast<std::size_t>(grabber)] * Eigen::Vector3d(g.vertices.col(v))).z());
  // The ground 0.16 m below the hanging claws: a slab in the judge's scene, its top face sampled
  // every 2 cm for the distance backend.
  const double ground = lowest - 0.16;
  Scene scene;
  SceneObject slab;
  slab.name = "ground";
  slab.type = "box";
  slab.mesh_W = MakeBoxMesh({5.0, 5.0, 0.2});
  slab.mesh_W.vertices.colwise() += Eigen::Vector3d(p_WG.x(), p_WG.y(), ground - 0.1);
  scene.objects.push_back(slab);
  std::vector<float> xyz;
  for (double x = -1.6; x <= 1.6; x += 0.02)
    for (double y = -1.6; y <= 1.6; y += 0.02) xyz.insert(xyz.end(), {float(p_WG.x() + x), float(p_WG.y() + y), float(ground)});
  PointCloud top;
  top.points = Eigen::Map<Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
  CollisionRules rules;
  rules.self_collision = false;
  rules.points_per_link = 6000;  // a covering radius well under the swing's drop
  rules.allowed = {{"rotator", "extension"}};  // the rotator hangs 5 cm under the extension's lug by design
  CollisionWorld world(crane, rules, ObjectGeometry{"ground", top, nullptr, nullptr},
                       CreateBackend(ParseBackendConfig("distance: {backend: dualtree, margin: 0.3}", "t")));
  ApfParams params;
  params.d_safe = 0.08;
  params.p_dot_max = 0.35;
  params.k_v = 0.6;
  params.mu = 1e-6;  // next to no repulsion: the filter alone holds the crane off the ground
  ActuatorParams a = Sluggish(true);
  a.pendulum_damping = 0.02;
  // The swing set going by a jerk of one joint at full speed, stopped dead: slew either way
  // (a roll swing across the boom), the jib folding out (pitch, along it).
  for (const auto& [name, sign] : std::vector<std::pair<std::string, double>>{{"slew", 1}, {"slew", -1}, {"fold", 1}}) {
    const Joint& joint = crane.joint(crane.FindJoint(name));
    ApfController controller(crane, params, a);
    CraneSim sim(crane, q0, a);
    Judge judge(crane, scene, rules, 0.4);
    judge.MeasureBelow(params.d_safe);
    judge.Evaluate(sim.q(), sim.time());
    Eigen::VectorXd jerk = Eigen::VectorXd::Zero(4);
    jerk[joint.actuated_index] = sign * joint.max_velocity;
    for (int k = 0; k < 60; ++k) sim.Advance(jerk, params.control_period, &judge);
    for (int k = 0; k < 20; ++k) sim.Advance(Eigen::VectorXd::Zero(4), params.control_period, &judge);
    const double swing = std::hypot(sim.swing_pitch(), sim.swing_roll());
    ComputeForwardKinematics(crane, sim.q(), &kin);
    const Eigen::Vector3d goal = TcpPosition(crane, kin) - Eigen::Vector3d(0, 0, 0.7);  // into the ground
    Eigen::VectorXd u = Eigen::VectorXd::Zero(4);
    int filtered = 0;
    for (int k = 0; k < 1000; ++k) {
      ASSERT_EQ(world.Update(sim.q()), WorldStatus::kOk);
      ApfStepInfo info;
      controller.Step(world, sim.q(), goal, true, u, &info);
      filtered += info.filter.changed;
      sim.Advance(u, params.control_period, &judge);
    }
    const std::string what = name + (sign > 0 ? " +" : " -") + ", swing " +
                             std::to_string(swing) + " rad when the descent began";
    EXPECT_GT(swing, 0.05) << what << ": the jerk must set the grabber swinging";
    EXPECT_GT(filtered, 0) << what << ": the ground must make the filter act";
    EXPECT_LT(judge.stats().min_clearance, params.d_safe + 0.08) << what << ": the claws must have come down near d_safe";
    EXPECT_GE(judge.stats().min_clearance, params.d_safe - 0.004)
        << what << ": " << judge.stats().min_clearance_pair << " at " << judge.stats().min_clearance_time << " s";
  }
}

// A plant that differs from the filter's model. The TCP is driven down at the ground with next
// to no repulsion, so the filter alone holds the grabber off it, as in the swing test; the ground
// sits 0.6 m below the hanging claws, so the crane reaches its full speed (0.35 m/s) before it
// must brake. One world, scene and judge setup for every plant.
class PlantOffModel : public ::testing::Test {
 protected:
  void SetUp() override {
    crane_ = std::make_unique<RobotModel>(LoadUrdf(test::CraneUrdf()));
    q0_ = Start(*crane_);
    KinematicsData kin(*crane_);
    ComputeForwardKinematics(*crane_, q0_, &kin);
    p_WG_ = TcpPosition(*crane_, kin);
    const int grabber = crane_->FindLink("grabber");
    const TriangleMesh& g = crane_->link(grabber).collision_mesh;
    double lowest = std::numeric_limits<double>::infinity();
    for (Eigen::Index v = 0; v < g.vertices.cols(); ++v)
      lowest = std::min(lowest, (kin.X_WL[static_cast<std::size_t>(grabber)] * Eigen::Vector3d(g.vertices.col(v))).z());
    const double ground = lowest - 0.6;
    SceneObject slab;
    slab.name = "ground";
    slab.type = "box";
    slab.mesh_W = MakeBoxMesh({3.0, 3.0, 0.2});
    slab.mesh_W.vertices.colwise() += Eigen::Vector3d(p_WG_.x(), p_WG_.y(), ground - 0.1);
    scene_.objects.push_back(slab);
    std::vector<float> xyz;
    for (double x = -1.0; x <= 1.0; x += 0.02)
      for (double y = -1.0; y <= 1.0; y += 0.02) xyz.insert(xyz.end(), {float(p_WG_.x() + x), float(p_WG_.y() + y), float(ground)});
    PointCloud top;
    top.points = Eigen::Map<Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
    rules_.self_collision = false;
    rules_.environment_links = {"grabber", "rotator", "swing_link", "extension"};
    rules_.points_per_link = 6000;  // a covering radius well under what a slower plant overshoots
    rules_.allowed = {{"rotator", "extension"}};
    world_ = std::make_unique<CollisionWorld>(*crane_, rules_, ObjectGeometry{"ground", top, nullptr, nullptr},
                                              CreateBackend(ParseBackendConfig("distance: {backend: dualtree, margin: 0.3}", "t")));
    params_.d_safe = 0.08;
    params_.p_dot_max = 0.35;
    params_.k_v = 0.6;
    params_.mu = 1e-6;  // next to no repulsion: the filter alone holds the crane off the ground
  }

  // The judge's smallest true clearance over a descent of the crane `plant` commanded by a
  // filter with actuator model `model` told `uncertainty`; `filtered` counts the cycles it acted.
  double Descend(const ActuatorParams& plant, const ActuatorParams& model, const ActuatorUncertainty& uncertainty, int* filtered,
                 std::vector<Eigen::VectorXd>* commands = nullptr) {
    ApfController controller(*crane_, params_, model, uncertainty);
    CraneSim sim(*crane_, q0_, plant);
    Judge judge(*crane_, scene_, rules_, 0.4);
    judge.MeasureBelow(params_.d_safe);
    judge.Evaluate(sim.q(), sim.time());
    const Eigen::Vector3d goal = p_WG_ - Eigen::Vector3d(0, 0, 1.2);  // into the ground
    Eigen::VectorXd u = Eigen::VectorXd::Zero(4);
    *filtered = 0;
    for (int k = 0; k < 600; ++k) {
      EXPECT_EQ(world_->Update(sim.q()), WorldStatus::kOk);
      ApfStepInfo info;
      controller.Step(*world_, sim.q(), goal, true, u, &info);
      *filtered += info.filter.changed;
      if (commands) commands->push_back(u);
      sim.Advance(u, params_.control_period, &judge);
    }
    return judge.stats().min_clearance;
  }

  // The model the filter is built with, and the box it is told the crane's hydraulics lie in.
  static ActuatorParams Model() {
    ActuatorParams a;
    a.time_constant = 0.12;
    a.command_delay = 0.01;
    a.deadband = 0.05;
    a.max_acceleration_factor = 2.0;
    a.pendulum_damping = 0.15;
    return a;
  }
  static ActuatorUncertainty Box() {
    ActuatorUncertainty u;
    u.time_constant = {0.08, 0.3};
    u.command_delay = {0.0, 0.06};
    u.deadband = {0.02, 0.1};
    u.max_acceleration_factor = {1.0, 3.0};
    u.pendulum_damping = {0.02, 0.5};
    return u;
  }

  std::unique_ptr<RobotModel> crane_;
  Eigen::VectorXd q0_;
  Eigen::Vector3d p_WG_;
  Scene scene_;
  CollisionRules rules_;
  std::unique_ptr<CollisionWorld> world_;
  ApfParams params_;
};

// Every plant at a corner of the stated box (lag, delay, deadband and acceleration at either end,
// the swing damping alternating) and a few inside it: the judge's true clearance never falls
// below d_safe, and the slowest plant comes down near it (the test is of a tight stop).
TEST_F(PlantOffModel, KeepsDSafeForEveryPlantInsideTheStatedUncertainty) {
  const ActuatorParams model = Model();
  const ActuatorUncertainty box = Box();
  std::vector<std::pair<std::string, ActuatorParams>> plants;
  for (unsigned corner = 0; corner < 16; ++corner)
    plants.emplace_back("corner " + std::to_string(corner), box.Corner(model, corner | ((corner & 1u) ^ ((corner >> 1) & 1u)) << 4));
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(0, 1);
  for (int i = 0; i < 2; ++i) {
    ActuatorParams p = box.Corner(model, 0);
    p.time_constant = box.time_constant.lo + unit(rng) * (box.time_constant.hi - box.time_constant.lo);
    p.command_delay = box.command_delay.lo + unit(rng) * (box.command_delay.hi - box.command_delay.lo);
    p.deadband = box.deadband.lo + unit(rng) * (box.deadband.hi - box.deadband.lo);
    p.max_acceleration_factor = box.max_acceleration_factor.lo + unit(rng) * (box.max_acceleration_factor.hi - box.max_acceleration_factor.lo);
    plants.emplace_back("inside " + std::to_string(i), p);
  }
  double slowest = std::numeric_limits<double>::infinity();
  for (const auto& [name, plant] : plants) {
    ASSERT_TRUE(box.Contains(model, plant)) << name;
    int filtered = 0;
    const double closest = Descend(plant, model, box, &filtered);
    const std::string what = name + ": lag " + std::to_string(plant.time_constant) + " s, delay " + std::to_string(plant.command_delay) +
                             " s, deadband " + std::to_string(plant.deadband) + ", accel x" + std::to_string(plant.max_acceleration_factor);
    EXPECT_GT(filtered, 0) << what << ": the ground must make the filter act";
    EXPECT_GE(closest, params_.d_safe - 0.004) << what;
    if (plant.time_constant == box.time_constant.hi && plant.command_delay == box.command_delay.hi) slowest = std::min(slowest, closest);
  }
  EXPECT_LT(slowest, params_.d_safe + 0.06) << "the slowest plants must come down near d_safe";
}

// A plant slower than the box above (a lag of 0.5 s, 0.2 s of delay, 0.6 × v_max of
// acceleration): a filter that takes the crane to be its model (no uncertainty stated) lets it
// below d_safe, the same filter told a box that holds it keeps d_safe: the conservatism is what
// keeps the crane out. And a box of single values (each range the model's own) is the model: the
// commands are the same bit for bit.
TEST_F(PlantOffModel, APlantOutsideTheFiltersUncertaintyGoesBelowDSafe) {
  const ActuatorParams model = Model();
  ActuatorParams slow = model;
  slow.time_constant = 0.5;
  slow.command_delay = 0.2;
  slow.max_acceleration_factor = 0.6;
  slow.deadband = 0.02;
  slow.driver_deadband = model.deadband;  // the driver is set up for the model's deadband
  ActuatorUncertainty wide = Box();
  wide.time_constant.hi = 0.5;
  wide.command_delay.hi = 0.2;
  wide.max_acceleration_factor.lo = 0.6;
  ASSERT_FALSE(Box().Contains(model, slow));
  ASSERT_TRUE(wide.Contains(model, slow));
  int filtered = 0;
  const double untold = Descend(slow, model, ActuatorUncertainty{}, &filtered);
  EXPECT_GT(filtered, 0);
  EXPECT_LT(untold, params_.d_safe - 0.01) << "a filter that takes the crane to be its model must be seen to fail";
  const double told = Descend(slow, model, wide, &filtered);
  EXPECT_GE(told, params_.d_safe - 0.004) << "collided: " << (told <= 0);
  EXPECT_LT(told, params_.d_safe + 0.08) << "the crane must have come down near d_safe";

  ActuatorUncertainty point;
  point.time_constant = {model.time_constant, model.time_constant};
  point.command_delay = {model.command_delay, model.command_delay};
  point.deadband = {model.deadband, model.deadband};
  point.max_acceleration_factor = {model.max_acceleration_factor, model.max_acceleration_factor};
  std::vector<Eigen::VectorXd> plain, boxed;
  Descend(model, model, ActuatorUncertainty{}, &filtered, &plain);
  Descend(model, model, point, &filtered, &boxed);
  ASSERT_EQ(plain.size(), boxed.size());
  for (std::size_t k = 0; k < plain.size(); ++k) ASSERT_EQ(plain[k], boxed[k]) << "cycle " << k;
}

}  // namespace
}  // namespace craneguard
