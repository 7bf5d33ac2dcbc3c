// Top level of a two-level scene: instance boxes, inverse transforms and the
// host-built binary BVH over them (top_level.hpp).
#include "top_level.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>

namespace pathkd::detail {

void HostBox::grow(const HostBox& b) {
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::min(lo[a], b.lo[a]);
    hi[a] = std::max(hi[a], b.hi[a]);
  }
}

HostBox box_of_positions(const float* xyz, size_t count) {
  HostBox box;
  for (size_t i = 0; i < count; ++i) {
    for (int a = 0; a < 3; ++a) {
      box.lo[a] = std::min(box.lo[a], xyz[3 * i + a]);
      box.hi[a] = std::max(box.hi[a], xyz[3 * i + a]);
    }
  }
  return box;
}

HostBox transformed_box(const HostBox& box, const Transform& m) {
  HostBox out;
  if (box.empty()) return out;
  // In double, then rounded outward to float: the box holds every transformed vertex however
  // the device rounds it.
  for (int a = 0; a < 3; ++a) {
    double lo = m[4 * a + 3], hi = m[4 * a + 3];
    for (int b = 0; b < 3; ++b) {
      const double e0 = double(m[4 * a + b]) * box.lo[b], e1 = double(m[4 * a + b]) * box.hi[b];
      lo += std::min(e0, e1);
      hi += std::max(e0, e1);
    }
    out.lo[a] = std::nextafter(float(lo), -INFINITY);
    out.hi[a] = std::nextafter(float(hi), INFINITY);
  }
  return out;
}

namespace {

// The linear part's cofactors (the adjugate's transpose entries) and determinant, in double.
struct Cofactors {
  double cof[3][3];
  double det;
  double scale;  // largest magnitude of the linear part
};

Cofactors cofactors(const Transform& t) {
  double m[3][3];
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) m[r][k] = t[4 * r + k];
  }
  Cofactors c{{{m[1][1] * m[2][2] - m[1][2] * m[2][1], m[0][2] * m[2][1] - m[0][1] * m[2][2],
                m[0][1] * m[1][2] - m[0][2] * m[1][1]},
               {m[1][2] * m[2][0] - m[1][0] * m[2][2], m[0][0] * m[2][2] - m[0][2] * m[2][0],
                m[0][2] * m[1][0] - m[0][0] * m[1][2]},
               {m[1][0] * m[2][1] - m[1][1] * m[2][0], m[0][1] * m[2][0] - m[0][0] * m[2][1],
                m[0][0] * m[1][1] - m[0][1] * m[1][0]}},
              0.0,
              0.0};
  c.det = m[0][0] * c.cof[0][0] + m[0][1] * c.cof[1][0] + m[0][2] * c.cof[2][0];
  for (const auto& row : m) {
    for (double x : row) c.scale = std::max(c.scale, std::fabs(x));
  }
  return c;
}

// Singular, or so close to it that the inverse's floats would be meaningless.
bool invertible(const Cofactors& c) {
  return std::isfinite(c.det) && std::fabs(c.det) > 1e-30 * c.scale * c.scale * c.scale;
}

}  // namespace

TransformKind classify_transform(const Transform& t) {
  const Cofactors c = cofactors(t);
  if (invertible(c)) return TransformKind::kInvertible;
  // Rank at most 1 exactly when every 2x2 minor vanishes: the image has no area.
  for (const auto& row : c.cof) {
    for (double x : row) {
      if (x != 0.0) return TransformKind::kFlattening;
    }
  }
  return TransformKind::kCollapsed;
}

bool invert_transform(const Transform& t, Transform* inverse) {
  const Cofactors co = cofactors(t);
  if (!invertible(co)) return false;
  double c[3];
  for (int r = 0; r < 3; ++r) c[r] = t[4 * r + 3];
  const auto& cof = co.cof;
  const double det = co.det;
  for (int r = 0; r < 3; ++r) {
    double shift = 0;
    for (int k = 0; k < 3; ++k) {
      const double v = cof[r][k] / det;
      (*inverse)[4 * r + k] = float(v);
      shift -= v * c[k];
    }
    (*inverse)[4 * r + 3] = float(shift);
  }
  for (float x : *inverse) {
    if (!std::isfinite(x)) return false;
  }
  return true;
}

namespace {

struct Builder {
  std::vector<TopInstance>& items;
  TopLevel& out;

  // Builds the subtree over items[begin, end) into node `index`; returns its depth.
  uint32_t build(uint32_t index, uint32_t begin, uint32_t end) {
    HostBox box, centroids;
    for (uint32_t i = begin; i < end; ++i) {
      box.grow(items[i].world_box);
      HostBox c;
      for (int a = 0; a < 3; ++a) {
        c.lo[a] = c.hi[a] = 0.5f * items[i].world_box.lo[a] + 0.5f * items[i].world_box.hi[a];
      }
      centroids.grow(c);
    }
    TopNode node{};
    std::copy(box.lo.begin(), box.lo.end(), node.lo);
    std::copy(box.hi.begin(), box.hi.end(), node.hi);
    if (end - begin <= 2) {
      node.first = out.instance_count();
      node.count = end - begin;
      for (uint32_t i = begin; i < end; ++i) append_instance(items[i]);
      out.nodes[index] = node;
      return 1;
    }
    int axis = 0;
    for (int a = 1; a < 3; ++a) {
      if (centroids.hi[a] - centroids.lo[a] > centroids.hi[axis] - centroids.lo[axis]) axis = a;
    }
    const uint32_t mid = begin + (end - begin) / 2;
    std::nth_element(items.begin() + begin, items.begin() + mid, items.begin() + end,
                     [axis](const TopInstance& a, const TopInstance& b) {
                       return a.world_box.lo[axis] + a.world_box.hi[axis] <
                              b.world_box.lo[axis] + b.world_box.hi[axis];
                     });
    node.first = uint32_t(out.nodes.size());
    node.count = 0;
    out.nodes[index] = node;
    out.nodes.resize(out.nodes.size() + 2);
    const uint32_t left = build(node.first, begin, mid);
    const uint32_t right = build(node.first + 1, mid, end);
    return 1 + std::max(left, right);
  }

  void append_instance(const TopInstance& item) {
    Transform inverse;
    invert_transform(item.to_world, &inverse);  // checked before the build
    uint32_t words[kInstanceWords] = {};
    std::memcpy(words, inverse.data(), sizeof(inverse));
    words[12] = item.mesh;
    words[13] = item.bottom.node_base;
    words[14] = item.bottom.leaf_base;
    words[15] = item.bottom.tri_base;
    words[16] = item.bottom.root;
    out.instance_words.insert(out.instance_words.end(), words, words + kInstanceWords);
  }
};

}  // namespace

TopLevel build_top_level(std::vector<TopInstance> instances) {
  std::erase_if(instances, [](const TopInstance& item) {
    Transform inverse;
    return item.world_box.empty() || !invert_transform(item.to_world, &inverse);
  });
  TopLevel top;
  if (instances.empty()) return top;
  // Equal boxes split by the order given, so a top level is a pure function of its input.
  top.nodes.resize(1);
  Builder builder{instances, top};
  top.depth = builder.build(0, 0, uint32_t(instances.size()));
  return top;
}

}  // namespace pathkd::detail
