#include "craneguard/sim/judge.h"

#include <cmath>

#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/model/surface_sampler.h"

namespace craneguard {
namespace {

// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection, 5.1.5).
Eigen::Vector3d ClosestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

Aabb Transformed(const Aabb& box, const Eigen::Isometry3d& X) {
  Aabb out{Eigen::Vector3d::Constant(1e300), Eigen::Vector3d::Constant(-1e300)};
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d corner((i & 1) ? box.max.x() : box.min.x(), (i & 2) ? box.max.y() : box.min.y(),
                                 (i & 4) ? box.max.z() : box.min.z());
    const Eigen::Vector3d p = X * corner;
    out.min = out.min.cwiseMin(p);
    out.max = out.max.cwiseMax(p);
  }
  return out;
}

double BoxDistance(const Aabb& a, const Aabb& b) {
  const Eigen::Vector3d gap = (a.min - b.max).cwiseMax(b.min - a.max).cwiseMax(0.0);
  return gap.norm();
}

Aabb MeshBox(const TriangleMesh& m) { return {m.BoundsMin(), m.BoundsMax()}; }

}  // namespace

bool Judge::Inside(const TriangleMesh& mesh, const Eigen::Vector3d& p) {
  // Generalised winding number (Jacobson et al. 2013): Σ solid angles / 4π, ≈ 1 inside a closed
  // mesh, ≈ 0 outside, whatever the triangles' orientation consistency at a point on an edge.
  double total = 0;
  for (Eigen::Index t = 0; t < mesh.triangles.cols(); ++t) {
    const Eigen::Vector3d a = mesh.vertices.col(mesh.triangles(0, t)) - p;
    const Eigen::Vector3d b = mesh.vertices.col(mesh.triangles(1, t)) - p;
    const Eigen::Vector3d c = mesh.vertices.col(mesh.triangles(2, t)) - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double num = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    total += 2.0 * std::atan2(num, den);
  }
  return std::abs(total) > 2.0 * M_PI;  // winding number > 1/2
}

double Judge::SignedPointDistance(const TriangleMesh& mesh, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index t = 0; t < mesh.triangles.cols(); ++t) {
    const Eigen::Vector3d q = ClosestOnTriangle(p, mesh.vertices.col(mesh.triangles(0, t)), mesh.vertices.col(mesh.triangles(1, t)),
                                                mesh.vertices.col(mesh.triangles(2, t)));
    best = std::min(best, (q - p).squaredNorm());
  }
  const double d = std::sqrt(best);
  return Inside(mesh, p) ? -d : d;
}

Judge::Judge(const RobotModel& model, const Scene& scene, const CollisionRules& rules, double exact_within)
    : model_(&model), kin_(model), exact_within_(exact_within) {
  BackendConfig config;
  config.backend = "fcl";
  config.margin = 1e3;
  fcl_ = CreateBackend(config);
  auto add_body = [&](const std::string& name, int link, const TriangleMesh& mesh) {
    Body b;
    b.name = name;
    b.link = link;
    b.mesh = std::make_shared<TriangleMesh>(mesh);
    b.box = MeshBox(mesh);
    b.radius = mesh.vertices.colwise().norm().maxCoeff();
    b.object = fcl_->AddObject({name, {}, b.mesh, nullptr, {}});
    bodies_.push_back(std::move(b));
    return static_cast<int>(bodies_.size()) - 1;
  };
  std::vector<int> link_body(static_cast<std::size_t>(model.num_links()), -1);
  for (int l = 0; l < model.num_links(); ++l)
    if (!model.link(l).collision_mesh.empty()) link_body[static_cast<std::size_t>(l)] = add_body(model.link(l).name, l, model.link(l).collision_mesh);
  std::vector<int> scene_body;
  for (const SceneObject& o : scene.objects)
    if (!o.mesh_W.empty()) scene_body.push_back(add_body(o.name, -1, o.mesh_W));
  movers_ = scene.moving;
  std::vector<int> mover_body;
  for (std::size_t i = 0; i < movers_.size(); ++i) {
    const int b = add_body(movers_[i].name, -1, movers_[i].mesh_B);
    bodies_[static_cast<std::size_t>(b)].mover = static_cast<int>(i);
    bodies_[static_cast<std::size_t>(b)].person = movers_[i].kind == MovingKind::kPerson;
    mover_body.push_back(b);
  }
  auto allowed = [&](int la, int lb) {
    for (const auto& [x, y] : rules.allowed)
      if ((model.link(la).name == x && model.link(lb).name == y) || (model.link(la).name == y && model.link(lb).name == x)) return true;
    return false;
  };
  auto add_pair = [&](int a, int b) {
    Pair p;
    p.a = a;
    p.b = b;
    p.name = bodies_[static_cast<std::size_t>(a)].name + "/" + bodies_[static_cast<std::size_t>(b)].name;
    p.id = fcl_->AddPair(bodies_[static_cast<std::size_t>(a)].object, bodies_[static_cast<std::size_t>(b)].object);
    p.mover = bodies_[static_cast<std::size_t>(b)].mover;
    p.person = bodies_[static_cast<std::size_t>(b)].person;
    pairs_.push_back(p);
  };
  for (int l = 0; l < model.num_links(); ++l) {
    const int a = link_body[static_cast<std::size_t>(l)];
    if (a < 0) continue;
    // The base stands on the floor by design; every other link against every scene object.
    if (l != model.root_link())
      for (int s : scene_body) add_pair(a, s);
    for (int m : mover_body) add_pair(a, m);  // nobody may walk into the base either
    for (int m = l + 1; m < model.num_links(); ++m) {
      const int b = link_body[static_cast<std::size_t>(m)];
      if (b < 0 || AreAdjacent(model, l, m) || allowed(l, m)) continue;
      add_pair(a, b);
    }
  }
  for (const Joint& j : model.joints())
    if (j.passive && j.type != JointType::kPrismatic) {
      swing_joint_ = static_cast<int>(&j - model.joints().data());
      break;
    }
}

Judge::~Judge() = default;

// The samples serve only the penetration depth, which most runs never need: sampled on first use
// (the farthest-point selection of 1500 points per body was most of the judge's construction).
void Judge::EnsureSamples(const Body& b) {
  if (b.samples.cols() > 0) return;
  SamplerOptions o;
  o.num_points = 1500;
  const Eigen::Matrix3Xf sampled = SampleSurface(*b.mesh, o).cloud.points;
  b.samples.resize(3, b.mesh->vertices.cols() + sampled.cols());
  b.samples << b.mesh->vertices, sampled.cast<double>();
}

Eigen::Isometry3d Judge::Pose(const Body& b, const KinematicsData& kin) const {
  if (b.mover >= 0) return movers_[static_cast<std::size_t>(b.mover)].X_WB(now_);
  return b.link < 0 ? Eigen::Isometry3d::Identity() : kin.X_WL[static_cast<std::size_t>(b.link)];
}

bool Judge::Present(const Pair& p) const { return p.mover < 0 || movers_[static_cast<std::size_t>(p.mover)].PresentAt(now_); }

double Judge::PairClearance(const Pair& pair, const KinematicsData& kin) const {
  const Body& A = bodies_[static_cast<std::size_t>(pair.a)];
  const Body& B = bodies_[static_cast<std::size_t>(pair.b)];
  const Eigen::Isometry3d X_WA = Pose(A, kin), X_WB = Pose(B, kin);
  const Aabb box_A = Transformed(A.box, X_WA), box_B = Transformed(B.box, X_WB);
  const double lower = BoxDistance(box_A, box_B);
  if (lower > (pair.person ? std::max(exact_within_, kPersonExactWithin) : exact_within_)) return lower;  // a lower bound; the pair is far from contact
  PairResult r;
  fcl_->ComputeDistance(pair.id, X_WA, X_WB, 1e3, &r);
  if (r.status != DistanceStatus::kWithinMargin) return -std::numeric_limits<double>::infinity();  // the judge failed: count it
  // Wholly inside the other (no crossing surfaces): a vertex of one in the other.
  const Eigen::Isometry3d X_BA = X_WB.inverse() * X_WA;
  bool inside = false;
  if (r.distance > 0 && lower == 0) {
    inside = Judge::Inside(*B.mesh, X_BA * A.mesh->vertices.col(0)) || Judge::Inside(*A.mesh, X_BA.inverse() * B.mesh->vertices.col(0));
  }
  if (r.distance > 0 && !inside) return r.distance;
  // Penetration: the deepest sample point of either body inside the other.
  double depth = 0;
  auto deepest = [&](const Body& P, const Body& Q, const Eigen::Isometry3d& X_QP) {
    EnsureSamples(P);
    const Aabb q_box = Q.box;
    for (Eigen::Index i = 0; i < P.samples.cols(); ++i) {
      const Eigen::Vector3d p_Q = X_QP * P.samples.col(i);
      if (!q_box.Contains(p_Q)) continue;
      const double s = SignedPointDistance(*Q.mesh, p_Q);
      if (s < 0) depth = std::max(depth, -s);
    }
  };
  deepest(A, B, X_BA);
  deepest(B, A, X_BA.inverse());
  return -depth;  // touching (depth 0 within the samples) counts as contact
}

double Judge::MovedSince(const Eigen::Isometry3d& X0, const Eigen::Isometry3d& X1, double radius) {
  // |X1 p − X0 p| ≤ |t1 − t0| + ‖R1 − R0‖₂ |p|, and the Frobenius norm bounds the spectral one.
  return (X1.translation() - X0.translation()).norm() + (X1.linear() - X0.linear()).norm() * radius;
}

void Judge::MeasureSeparation(double separation) {
  CG_THROW_UNLESS(separation >= 0 && separation < kPersonExactWithin, "the people separation must be in [0, ", kPersonExactWithin, ") m, got ", separation);
  stats_.separation = separation;
}

void Judge::MeasureBelow(double d_safe) {
  CG_THROW_UNLESS(d_safe >= 0 && d_safe < exact_within_, "d_safe must be in [0, ", exact_within_, ") m, got ", d_safe);
  stats_.d_safe = d_safe;
}

double Judge::Evaluate(const Eigen::Ref<const Eigen::VectorXd>& q, double t) {
  if (ComputeForwardKinematics(*model_, q, &kin_) != KinematicsStatus::kOk) return -std::numeric_limits<double>::infinity();
  now_ = t;
  // A pair is skipped when its lower bound (its last clearance less how far its bodies moved
  // since) is above a clearance this step already has: then it can be neither this step's
  // smallest (so nor the cycle's or the run's) nor in contact, and every result is the one a full
  // evaluation gives. The pair with the smallest bound is computed first to set that threshold.
  bound_.resize(pairs_.size());
  std::size_t first = 0;
  for (std::size_t i = 0; i < pairs_.size(); ++i) {
    Pair& p = pairs_[i];
    if (!Present(p)) {
      // Not there: nothing to judge, and computed afresh when it comes (not bounded from before).
      p.last = -std::numeric_limits<double>::infinity();
      bound_[i] = std::numeric_limits<double>::infinity();
      continue;
    }
    const Body& A = bodies_[static_cast<std::size_t>(p.a)];
    const Body& B = bodies_[static_cast<std::size_t>(p.b)];
    double moved = 0;
    if (A.link >= 0 || A.mover >= 0) moved += MovedSince(p.X_WA_last, Pose(A, kin_), A.radius);
    if (B.link >= 0 || B.mover >= 0) moved += MovedSince(p.X_WB_last, Pose(B, kin_), B.radius);
    bound_[i] = p.last - moved;
    if (bound_[i] < bound_[first]) first = i;
  }
  auto compute = [&](std::size_t i) {
    Pair& p = pairs_[i];
    p.last = PairClearance(p, kin_);
    p.X_WA_last = Pose(bodies_[static_cast<std::size_t>(p.a)], kin_);
    p.X_WB_last = Pose(bodies_[static_cast<std::size_t>(p.b)], kin_);
    return p.last;
  };
  const bool any_present = !pairs_.empty() && Present(pairs_[first]);
  const double first_clearance = any_present ? compute(first) : std::numeric_limits<double>::infinity();
  // Reported values below exact_within_ are exact (≥ the bound), above it box bounds (> exact_within_).
  const double threshold = first_clearance + 1e-9;
  const bool may_skip = threshold < exact_within_;
  double smallest = std::numeric_limits<double>::infinity();
  int smallest_pair = -1;
  double deepest = 0;
  int deepest_pair = -1;
  // A step's duration: the time since the previous one (the first step counts as none).
  const double dt = std::isfinite(last_t_) && t > last_t_ ? t - last_t_ : 0.0;
  last_t_ = t;
  bool below = false;
  double nearest_person = std::numeric_limits<double>::infinity();
  int nearest_person_pair = -1;
  for (std::size_t i = 0; i < pairs_.size(); ++i) {
    if (!Present(pairs_[i])) continue;
    // Skipped only when it can be neither this step's smallest nor below d_safe (its bound says
    // so); a person's pairs never, since the separation from people is measured too.
    if (i != first && may_skip && !pairs_[i].person && bound_[i] > threshold && bound_[i] > 0 && bound_[i] >= stats_.d_safe) continue;
    const double c = i == first ? first_clearance : compute(i);
    if (pairs_[i].person && c < nearest_person) {
      nearest_person = c;
      nearest_person_pair = static_cast<int>(i);
    }
    if (stats_.d_safe > 0 && c < stats_.d_safe) {
      below = true;
      Pair& p = pairs_[i];
      if (p.breach < 0) {
        p.breach = static_cast<int>(stats_.below_d_safe.size());
        stats_.below_d_safe.push_back({p.name, 0, 0.0, c, t});
      }
      JudgeStats::PairBreach& b = stats_.below_d_safe[static_cast<std::size_t>(p.breach)];
      ++b.steps;
      b.time_s += dt;
      if (c < b.min_clearance) {
        b.min_clearance = c;
        b.min_clearance_time = t;
      }
    }
    if (c < smallest) {
      smallest = c;
      smallest_pair = static_cast<int>(i);
    }
    if (c <= 0 && -c >= deepest) {
      deepest = -c;
      deepest_pair = static_cast<int>(i);
    }
  }
  ++stats_.steps;
  if (smallest <= 0) ++stats_.steps_in_contact;
  if (nearest_person_pair >= 0) {
    if (nearest_person < stats_.min_person_separation) {
      stats_.min_person_separation = nearest_person;
      stats_.min_person_separation_time = t;
      stats_.min_person_separation_pair = pairs_[static_cast<std::size_t>(nearest_person_pair)].name;
    }
    if (nearest_person < stats_.separation && crane_moving_) {
      ++stats_.steps_within_separation;
      stats_.time_within_separation += dt;
    }
  }
  if (below) {
    ++stats_.steps_below_d_safe;
    stats_.time_below_d_safe += dt;
  }
  if (smallest < stats_.min_clearance && smallest_pair >= 0) {
    stats_.min_clearance = smallest;
    stats_.min_clearance_time = t;
    stats_.min_clearance_pair = pairs_[static_cast<std::size_t>(smallest_pair)].name;
  }
  if (deepest_pair >= 0 && (stats_.deepest_penetration_pair.empty() || deepest > stats_.deepest_penetration)) {
    stats_.deepest_penetration = deepest;
    stats_.deepest_penetration_time = t;
    stats_.deepest_penetration_pair = pairs_[static_cast<std::size_t>(deepest_pair)].name;
  }
  cycle_min_ = std::min(cycle_min_, smallest);
  return smallest;
}

void Judge::OnStep(const CraneSim& sim) {
  crane_moving_ = false;
  for (const Joint& j : model_->joints())
    if (j.actuated_index >= 0 && std::abs(sim.q_dot()[j.q_index]) > kMovingSpeed) crane_moving_ = true;
  Evaluate(sim.q(), sim.time());
  stats_.peak_tcp_acceleration = std::max(stats_.peak_tcp_acceleration, sim.tcp_acceleration().norm());
  stats_.peak_swing = std::max(stats_.peak_swing, std::hypot(sim.swing_pitch(), sim.swing_roll()));
}

}  // namespace craneguard
