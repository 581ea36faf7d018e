#pragma once
// A nanoflann k-d tree over a PointCloud's float columns (private to the library).

#include <nanoflann.hpp>

#include "craneguard/geometry/point_cloud.h"

namespace craneguard::internal {

struct CloudAdaptor {
  const Eigen::Matrix3Xf* points;
  std::size_t kdtree_get_point_count() const { return static_cast<std::size_t>(points->cols()); }
  float kdtree_get_pt(std::size_t i, std::size_t d) const {
    return (*points)(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(i));
  }
  template <class B>
  bool kdtree_get_bbox(B&) const { return false; }
};

/// Squared L2 distances (nanoflann's convention), unsigned indices.
using CloudKdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, CloudAdaptor>, CloudAdaptor, 3, unsigned>;

}  // namespace craneguard::internal
