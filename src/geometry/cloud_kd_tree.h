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

/// The same tree measuring in double: the float columns convert exactly, so the nearest sample
/// to a double query is exact up to double rounding, and no float coordinate overflows it.
struct CloudAdaptorDouble {
  const Eigen::Matrix3Xf* points;
  std::size_t kdtree_get_point_count() const { return static_cast<std::size_t>(points->cols()); }
  double kdtree_get_pt(std::size_t i, std::size_t d) const {
    return (*points)(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(i));
  }
  template <class B>
  bool kdtree_get_bbox(B&) const { return false; }
};
using CloudKdTreeDouble =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, CloudAdaptorDouble>, CloudAdaptorDouble, 3, unsigned>;

}  // namespace craneguard::internal
