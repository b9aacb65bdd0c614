// SPDX-License-Identifier: BSD-3-Clause
// The static transforms of a recording (its /tf_static topic) as a tree of frames, and the
// transform between any two frames of it.
#pragma once

#include <Eigen/Geometry>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace ndtkit::io {

/// One transform of a tf2_msgs/TFMessage: child frame in its parent's.
struct FrameTransform {
  std::string parent, child;
  Eigen::Isometry3d T_parent_child = Eigen::Isometry3d::Identity();
};

class TfTree {
 public:
  /// A child has one parent: a later transform of the same child replaces the earlier.
  void add(const FrameTransform& t);
  /// T_target_source, when both frames are in one tree (the same frame: identity).
  std::optional<Eigen::Isometry3d> transform(const std::string& target,
                                             const std::string& source) const;
  /// The root of `frame`'s tree and T_root_frame (a frame the tree lacks is its own root).
  std::pair<std::string, Eigen::Isometry3d> root_of(const std::string& frame) const;
  bool empty() const { return parent_.empty(); }

 private:
  std::map<std::string, FrameTransform> parent_;  ///< by child
};

}  // namespace ndtkit::io
