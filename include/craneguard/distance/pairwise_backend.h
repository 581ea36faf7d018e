#pragma once
/// @file
/// The object and pair bookkeeping of a distance backend, with one update rule. A backend says
/// how it builds an object from its geometry and how it prepares a pair's workspace for the pair's
/// two objects; this base keeps both tables, checks the ids, and when an object is replaced it
/// prepares every pair that uses the object again, exactly as AddPair prepared it.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "craneguard/common/error.h"
#include "craneguard/distance/distance_backend.h"

namespace craneguard {

/// @tparam Object what the backend builds from an ObjectGeometry (a tree, a BVH, a copy of the
///         points). Held by pointer: its address never changes, so it may point into itself.
/// @tparam Workspace one pair's scratch and state (buffers, the warm start), preallocated by
///         PreparePair so that a query allocates nothing. Default-constructible.
template <class Object, class Workspace>
class PairwiseBackend : public DistanceBackend {
 public:
  /// Builds the object (BuildObject). @throws ArgumentError naming it when it is unusable.
  ObjectId AddObject(const ObjectGeometry& object) final {
    objects_.push_back(BuildObject(object));
    return static_cast<ObjectId>(objects_.size() - 1);
  }

  /// Builds the new object first: an unusable geometry throws and leaves the old object and its
  /// pairs as they were. Then swaps it in and prepares every pair that uses it (either side) again.
  /// @throws ArgumentError for an unknown id or an unusable geometry.
  void UpdateObject(ObjectId id, const ObjectGeometry& object) final {
    CG_THROW_UNLESS(id >= 0 && id < static_cast<ObjectId>(objects_.size()), "unknown object id ", id);
    std::unique_ptr<Object> built = BuildObject(object);
    objects_[static_cast<std::size_t>(id)] = std::move(built);
    for (PairEntry& p : pairs_)
      if (p.a == id || p.b == id) Prepare(&p);
  }

  /// @throws ArgumentError for unknown ids.
  PairId AddPair(ObjectId a, ObjectId b) final {
    CheckPairIds(a, b, objects_.size());
    pairs_.push_back(PairEntry{a, b, Workspace{}});
    Prepare(&pairs_.back());
    return static_cast<PairId>(pairs_.size() - 1);
  }

 protected:
  struct PairEntry {
    ObjectId a, b;
    Workspace ws;
  };

  /// Table I steps 1–3 for one object. Called before anything is changed.
  /// @throws ArgumentError naming the object when it has no usable geometry for this backend.
  virtual std::unique_ptr<Object> BuildObject(const ObjectGeometry& object) const = 0;

  /// Sizes and resets a pair's workspace for its objects A and B: when the pair is added and
  /// whenever either object is replaced. May finish an object's lazily built parts (those only
  /// some pairs need). Not real-time.
  virtual void PreparePair(Object& a, Object& b, Workspace* ws) = 0;

  int32_t num_pairs() const final { return static_cast<int32_t>(pairs_.size()); }

  /// For DoComputeDistance, whose pair id is already checked. RT-safe.
  PairEntry& pair(PairId id) noexcept { return pairs_[static_cast<std::size_t>(id)]; }
  const Object& object(ObjectId id) const noexcept { return *objects_[static_cast<std::size_t>(id)]; }

 private:
  void Prepare(PairEntry* p) {
    PreparePair(*objects_[static_cast<std::size_t>(p->a)], *objects_[static_cast<std::size_t>(p->b)], &p->ws);
  }

  std::vector<std::unique_ptr<Object>> objects_;
  std::vector<PairEntry> pairs_;
};

}  // namespace craneguard
