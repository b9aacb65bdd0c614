// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/tf_tree.hpp"

namespace ndtkit::io {

void TfTree::add(const FrameTransform& t) {
  if (t.child.empty() || t.child == t.parent) return;
  parent_[t.child] = t;
}

std::pair<std::string, Eigen::Isometry3d> TfTree::root_of(const std::string& frame) const {
  std::string f = frame;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  // At most one step per transform: a loop of parents (a broken tree) ends there.
  for (std::size_t steps = 0; steps <= parent_.size(); ++steps) {
    const auto it = parent_.find(f);
    if (it == parent_.end()) break;
    T = it->second.T_parent_child * T;
    f = it->second.parent;
  }
  return {f, T};
}

std::optional<Eigen::Isometry3d> TfTree::transform(const std::string& target,
                                                   const std::string& source) const {
  if (target == source) return Eigen::Isometry3d::Identity();
  const auto [root_t, T_root_target] = root_of(target);
  const auto [root_s, T_root_source] = root_of(source);
  if (root_t != root_s) return std::nullopt;
  return T_root_target.inverse() * T_root_source;
}

}  // namespace ndtkit::io
