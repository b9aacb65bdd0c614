// SPDX-License-Identifier: BSD-3-Clause
// The EA-NDT cell label (ROADVIEW D5.7 §3.2.5: "the average label vector"), quantised into the
// 4-byte label field of a 48-byte cell (ROADVIEW D5.7 Eq. 8).
//
// Quantisation: the two most frequent classes of the cell's label histogram with their shares in
// 1/255 steps: byte 0 class A, byte 1 share of A, byte 2 class B, byte 3 share of B. Classes are
// SemanticKITTI ids below 256 (every static class is; the moving-* ids >= 252 never enter a map),
// 0 means "none". A one-hot vector is exact; a mixed one keeps its two main classes to +-0.2 %.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>

#include "ndtkit/core/error.hpp"
#include "ndtkit/core/semantic_kitti.hpp"

namespace ndtkit::map {

/// What the classes of a map's label vectors mean; stored in the map file (map_file.hpp), so that
/// a reader need not guess it from the labels.
enum class LabelSpace : std::uint32_t {
  unstated = 0,   ///< NDT maps (no labels), and every version-1 map file
  semantic = 1,   ///< SemanticKITTI classes of labelled scans
  geometric = 2,  ///< the geometric labeller's four classes (eandt/geometric_labeller.hpp)
};

/// The four classes of LabelSpace::geometric: ground, planar, scattered and pole structure, named
/// by the SemanticKITTI classes they stand for.
inline constexpr std::uint16_t kGeometricGround = semantic_kitti::road,
                               kGeometricPlanar = semantic_kitti::building,
                               kGeometricScattered = semantic_kitti::vegetation,
                               kGeometricPole = semantic_kitti::pole;
constexpr bool is_geometric_class(std::uint16_t c) {
  return c == kGeometricGround || c == kGeometricPlanar || c == kGeometricScattered ||
         c == kGeometricPole;
}

inline const char* to_string(LabelSpace s) {
  switch (s) {
    case LabelSpace::semantic:
      return "semantic";
    case LabelSpace::geometric:
      return "geometric";
    case LabelSpace::unstated:
      break;
  }
  return "unstated";
}

/// "unstated", "semantic" or "geometric"; InvalidArgument otherwise.
inline LabelSpace parse_label_space(const std::string& s) {
  for (LabelSpace v : {LabelSpace::unstated, LabelSpace::semantic, LabelSpace::geometric}) {
    if (s == to_string(v)) return v;
  }
  throw InvalidArgument("label space must be unstated, semantic or geometric, got '" + s + "'");
}

struct LabelVector {
  std::uint8_t class_a = 0, class_b = 0;
  float share_a = 0.0f, share_b = 0.0f;  ///< in [0, 1], share_a >= share_b

  /// Top class (0 = unlabelled).
  std::uint8_t top() const { return class_a; }

  /// Dot product of the two (sparse) label distributions: 1 for the same one-hot class, 0 for
  /// disjoint classes. Unlabelled vectors (class 0) match everything with similarity 1.
  float similarity(const LabelVector& o) const {
    if (class_a == 0 || o.class_a == 0) return 1.0f;
    float s = 0.0f;
    const auto term = [](std::uint8_t c, float w, const LabelVector& v) {
      return (c == v.class_a ? w * v.share_a : 0.0f) + (c == v.class_b && c ? w * v.share_b : 0.0f);
    };
    s += term(class_a, share_a, o);
    if (class_b != 0) s += term(class_b, share_b, o);
    const float na = share_a * share_a + share_b * share_b;
    const float nb = o.share_a * o.share_a + o.share_b * o.share_b;
    return na > 0.0f && nb > 0.0f ? s / std::sqrt(na * nb) : 0.0f;
  }
};

inline std::uint32_t pack_label_vector(const LabelVector& v) {
  const auto q = [](float s) {
    return static_cast<std::uint32_t>(std::lround(std::clamp(s, 0.0f, 1.0f) * 255.0f));
  };
  return static_cast<std::uint32_t>(v.class_a) | (q(v.share_a) << 8) |
         (static_cast<std::uint32_t>(v.class_b) << 16) | (q(v.share_b) << 24);
}

inline LabelVector unpack_label_vector(std::uint32_t packed) {
  LabelVector v;
  v.class_a = static_cast<std::uint8_t>(packed & 0xFFu);
  v.share_a = static_cast<float>((packed >> 8) & 0xFFu) / 255.0f;
  v.class_b = static_cast<std::uint8_t>((packed >> 16) & 0xFFu);
  v.share_b = static_cast<float>((packed >> 24) & 0xFFu) / 255.0f;
  return v;
}

/// Label vector of a class histogram: the two largest bins (ties to the smaller id).
template <std::size_t N>
LabelVector label_vector_from_histogram(const std::array<std::uint32_t, N>& hist) {
  std::uint32_t total = 0;
  std::size_t a = 0, b = 0;
  for (std::size_t c = 0; c < N; ++c) {
    total += hist[c];
    if (hist[c] > hist[a]) {
      b = a;
      a = c;
    } else if (c != a && (hist[c] > hist[b] || b == a)) {
      b = c;
    }
  }
  LabelVector v;
  if (total == 0 || hist[a] == 0) return v;
  v.class_a = static_cast<std::uint8_t>(a);
  v.share_a = static_cast<float>(hist[a]) / static_cast<float>(total);
  if (b != a && hist[b] > 0) {
    v.class_b = static_cast<std::uint8_t>(b);
    v.share_b = static_cast<float>(hist[b]) / static_cast<float>(total);
  }
  return v;
}

}  // namespace ndtkit::map
