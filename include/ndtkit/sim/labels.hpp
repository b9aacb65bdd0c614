// SPDX-License-Identifier: BSD-3-Clause
// The simulated world labels its surfaces with SemanticKITTI class ids (core/semantic_kitti.hpp).
#pragma once

#include "ndtkit/core/semantic_kitti.hpp"

namespace ndtkit::sim {

namespace cls = ndtkit::semantic_kitti;

}  // namespace ndtkit::sim
