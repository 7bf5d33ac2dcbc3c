#include "pathkd/anim/model.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iterator>

namespace pathkd::anim {
namespace {

// Bounds on memory that the file's size does not bound (accessors may be
// referenced many times): vertices over all instances, morph displacements.
constexpr uint64_t kMaxSceneVertices = 1ull << 27;
constexpr uint64_t kMaxMorphFloats = 1ull << 28;

[[noreturn]] void fail(const std::string& message, int64_t element = -1) {
  throw pathkd::Error(pathkd::ErrorCode::kParseError, message, element);
}

std::string node_name(const Model& m, size_t i) {
  const std::string& n = m.nodes[i].name;
  return "node " + std::to_string(i) + (n.empty() ? "" : " \"" + n + "\"");
}

const char* path_name(ChannelPath p) {
  // In ChannelPath's order.
  static constexpr const char* kNames[] = {"translation", "rotation", "scale", "weights"};
  static_assert(std::size(kNames) == size_t(ChannelPath::kWeights) + 1);
  return kNames[std::min(size_t(p), std::size(kNames) - 1)];
}

void check_hierarchy(Model& m) {
  const size_t n = m.nodes.size();
  for (auto& node : m.nodes) node.parent = -1;
  for (size_t i = 0; i < n; ++i) {
    for (uint32_t c : m.nodes[i].children) {
      if (c >= n)
        fail(node_name(m, i) + " has child " + std::to_string(c) + ", which does not exist", i);
      if (c == i) fail(node_name(m, i) + " is its own child", i);
      if (m.nodes[c].parent >= 0) {
        fail(node_name(m, c) + " has two parents (nodes " + std::to_string(m.nodes[c].parent) +
                 " and " + std::to_string(i) + "): the hierarchy must be a forest",
             c);
      }
      m.nodes[c].parent = static_cast<int32_t>(i);
    }
  }
  // With one parent per node, the nodes that no walk down from a parentless
  // node reaches are exactly those in (or hanging below) a cycle. O(nodes).
  std::vector<uint32_t> queue;
  for (size_t i = 0; i < n; ++i) {
    if (m.nodes[i].parent < 0) queue.push_back(static_cast<uint32_t>(i));
  }
  for (size_t k = 0; k < queue.size(); ++k) {
    for (uint32_t c : m.nodes[queue[k]].children) queue.push_back(c);
  }
  if (queue.size() < n) {
    std::vector<bool> reached(n, false);
    for (uint32_t i : queue) reached[i] = true;
    size_t i = 0;
    while (reached[i]) ++i;
    // Walk up to a node on the cycle itself, for the message.
    std::vector<bool> seen(n, false);
    size_t c = i;
    while (!seen[c]) {
      seen[c] = true;
      c = static_cast<size_t>(m.nodes[c].parent);
    }
    fail(node_name(m, c) + " is in a cycle of the node hierarchy", c);
  }
}

void check_meshes(const Model& m) {
  uint64_t morph_floats = 0;
  for (size_t i = 0; i < m.meshes.size(); ++i) {
    const Mesh& mesh = m.meshes[i];
    const std::string what = "mesh " + std::to_string(i);
    if (mesh.positions.size() % 3 != 0) fail(what + ": positions are not xyz triples", i);
    const uint64_t v = mesh.vertex_count();
    if (v > pathkd::kMaxVertices)
      fail(what + ": " + std::to_string(v) + " vertices exceed the limit", i);
    if (mesh.indices.size() % 3 != 0) fail(what + ": index count is not a multiple of 3", i);
    for (size_t k = 0; k < mesh.indices.size(); ++k) {
      if (mesh.indices[k] >= v) {
        fail(what + ": index " + std::to_string(k) + " = " + std::to_string(mesh.indices[k]) +
                 " is out of range (" + std::to_string(v) + " vertices)",
             k);
      }
    }
    for (size_t t = 0; t < mesh.targets.size(); ++t) {
      if (mesh.targets[t].size() != mesh.positions.size()) {
        fail(what + ": morph target " + std::to_string(t) + " has " +
                 std::to_string(mesh.targets[t].size() / 3) + " displacements for " +
                 std::to_string(v) + " vertices",
             t);
      }
    }
    morph_floats += mesh.targets.size() * mesh.positions.size();
    if (morph_floats > kMaxMorphFloats)
      fail(what + ": morph targets exceed the limit of " + std::to_string(kMaxMorphFloats) +
               " displacement values",
           i);
    if (mesh.default_weights.size() != mesh.targets.size()) {
      fail(what + ": " + std::to_string(mesh.default_weights.size()) + " default weights for " +
               std::to_string(mesh.targets.size()) + " morph targets",
           i);
    }
    const uint64_t inf = uint64_t{mesh.influences} * v;
    if (mesh.joints.size() != inf || mesh.weights.size() != inf) {
      fail(what + ": skin influence arrays do not match " + std::to_string(mesh.influences) +
               " influences per vertex",
           i);
    }
    for (float p : mesh.positions) {
      if (!std::isfinite(p)) fail(what + ": a position is not finite", i);
    }
  }
}

void check_skins(const Model& m) {
  for (size_t s = 0; s < m.skins.size(); ++s) {
    const Skin& skin = m.skins[s];
    if (skin.joints.empty()) fail("skin " + std::to_string(s) + " has no joints", s);
    if (skin.inverse_bind.size() != skin.joints.size()) {
      fail("skin " + std::to_string(s) + " has " + std::to_string(skin.inverse_bind.size()) +
               " inverse bind matrices for " + std::to_string(skin.joints.size()) + " joints",
           s);
    }
    for (uint32_t j : skin.joints) {
      if (j >= m.nodes.size()) {
        fail("skin " + std::to_string(s) + " names joint node " + std::to_string(j) +
                 ", which does not exist",
             s);
      }
    }
  }
}

void check_nodes(const Model& m) {
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    const Node& node = m.nodes[i];
    if (node.mesh >= static_cast<int32_t>(m.meshes.size())) {
      fail(node_name(m, i) + " names mesh " + std::to_string(node.mesh) + ", which does not exist",
           i);
    }
    if (node.skin >= static_cast<int32_t>(m.skins.size())) {
      fail(node_name(m, i) + " names skin " + std::to_string(node.skin) + ", which does not exist",
           i);
    }
    if (node.mesh >= 0 && !node.weights.empty() &&
        node.weights.size() != m.meshes[node.mesh].targets.size()) {
      fail(node_name(m, i) + " has " + std::to_string(node.weights.size()) +
               " morph weights but its mesh has " +
               std::to_string(m.meshes[node.mesh].targets.size()) + " targets",
           i);
    }
    if (node.mesh >= 0 && node.skin >= 0) {
      // Every influence that counts must name a joint of the skin.
      const Mesh& mesh = m.meshes[node.mesh];
      const size_t joints = m.skins[node.skin].joints.size();
      for (size_t k = 0; k < mesh.joints.size(); ++k) {
        if (mesh.weights[k] != 0 && mesh.joints[k] >= joints) {
          fail(node_name(m, i) + ": mesh " + std::to_string(node.mesh) + " vertex " +
                   std::to_string(k / mesh.influences) + " names joint " +
                   std::to_string(mesh.joints[k]) + " but skin " + std::to_string(node.skin) +
                   " has " + std::to_string(joints),
               k / mesh.influences);
        }
      }
    }
  }
}

void check_animations(Model& m) {
  for (size_t a = 0; a < m.animations.size(); ++a) {
    Animation& anim = m.animations[a];
    const std::string what = "animation " + std::to_string(a);
    anim.duration = 0;
    for (size_t s = 0; s < anim.samplers.size(); ++s) {
      const Sampler& sm = anim.samplers[s];
      const std::string sw = what + " sampler " + std::to_string(s);
      if (sm.input.empty()) fail(sw + " has no keyframes", s);
      for (size_t k = 0; k < sm.input.size(); ++k) {
        if (!std::isfinite(sm.input[k]))
          fail(sw + ": keyframe time " + std::to_string(k) + " is not finite", k);
        if (k > 0 && sm.input[k] < sm.input[k - 1]) {
          fail(sw + ": keyframe times decrease at keyframe " + std::to_string(k), k);
        }
      }
      const size_t per_key =
          (sm.interpolation == Interpolation::kCubicSpline ? 3 : 1) * size_t{sm.components};
      if (sm.components == 0 || sm.output.size() != per_key * sm.input.size()) {
        fail(sw + ": " + std::to_string(sm.output.size()) + " output values do not fit " +
                 std::to_string(sm.input.size()) + " keyframes",
             s);
      }
      anim.duration = std::max(anim.duration, double{sm.input.back()});
    }
    for (size_t c = 0; c < anim.channels.size(); ++c) {
      const Channel& ch = anim.channels[c];
      const std::string cw = what + " channel " + std::to_string(c);
      if (ch.sampler >= anim.samplers.size()) fail(cw + " names a missing sampler", c);
      if (ch.node >= m.nodes.size())
        fail(cw + " targets node " + std::to_string(ch.node) + ", which does not exist", c);
      const Node& node = m.nodes[ch.node];
      if (node.matrix) {
        fail(cw + " animates " + node_name(m, ch.node) +
                 ", which has a matrix (glTF allows only TRS on animated nodes)",
             c);
      }
      const uint32_t comps = anim.samplers[ch.sampler].components;
      uint32_t expected = 0;
      switch (ch.path) {
        case ChannelPath::kTranslation:
        case ChannelPath::kScale:
          expected = 3;
          break;
        case ChannelPath::kRotation:
          expected = 4;
          break;
        case ChannelPath::kWeights:
          if (node.mesh < 0 || m.meshes[node.mesh].targets.empty()) {
            fail(cw + " animates weights of " + node_name(m, ch.node) +
                     ", which has no morph targets",
                 c);
          }
          expected = static_cast<uint32_t>(m.meshes[node.mesh].targets.size());
          break;
      }
      if (comps != expected) {
        fail(cw + " (" + path_name(ch.path) + ") has " + std::to_string(comps) +
                 " components per value, expected " + std::to_string(expected),
             c);
      }
    }
  }
}

void collect_instances(Model& m) {
  m.instances.clear();
  std::vector<uint32_t> stack;
  for (auto it = m.roots.rbegin(); it != m.roots.rend(); ++it) {
    if (*it >= m.nodes.size())
      fail("the scene names node " + std::to_string(*it) + ", which does not exist", *it);
    if (m.nodes[*it].parent >= 0)
      fail("the scene lists " + node_name(m, *it) + ", which is not a root node", *it);
    stack.push_back(*it);
  }
  std::vector<bool> seen(m.nodes.size(), false);
  uint64_t triangles = 0, vertices = 0;
  while (!stack.empty()) {
    const uint32_t i = stack.back();
    stack.pop_back();
    if (seen[i]) continue;  // a root listed twice
    seen[i] = true;
    const Node& node = m.nodes[i];
    if (node.mesh >= 0 && m.meshes[node.mesh].triangle_count() > 0) {
      m.instances.push_back({i, static_cast<uint32_t>(node.mesh)});
      triangles += m.meshes[node.mesh].triangle_count();
      vertices += m.meshes[node.mesh].vertex_count();
    }
    for (auto c = node.children.rbegin(); c != node.children.rend(); ++c) stack.push_back(*c);
  }
  if (vertices > kMaxSceneVertices) {
    fail("the scene's mesh instances have " + std::to_string(vertices) +
         " vertices, over the limit of " + std::to_string(kMaxSceneVertices));
  }
  if (triangles > pathkd::kMaxTriangles) {
    fail("the scene has " + std::to_string(triangles) + " triangles, over the limit of " +
         std::to_string(pathkd::kMaxTriangles));
  }
}

}  // namespace

uint64_t Model::triangle_count() const {
  uint64_t n = 0;
  for (const Instance& inst : instances) n += meshes[inst.mesh].triangle_count();
  return n;
}

uint32_t find_animation(const Model& model, const std::string& name) {
  for (size_t i = 0; i < model.animations.size(); ++i) {
    if (model.animations[i].name == name) return static_cast<uint32_t>(i);
  }
  char* end = nullptr;
  const unsigned long index = std::strtoul(name.c_str(), &end, 10);
  if (!name.empty() && end && *end == '\0' && index < model.animations.size()) {
    return static_cast<uint32_t>(index);
  }
  std::string list;
  for (size_t i = 0; i < model.animations.size(); ++i) {
    list += (i ? ", " : "") + std::to_string(i) + " \"" + model.animations[i].name + "\"";
  }
  throw pathkd::Error(pathkd::ErrorCode::kInvalidArgument,
                      "no animation \"" + name + "\"; the model has " +
                          (list.empty() ? std::string("none") : list));
}

void finalize_model(Model& model) {
  check_hierarchy(model);
  check_meshes(model);
  check_skins(model);
  check_nodes(model);
  check_animations(model);
  collect_instances(model);
}

}  // namespace pathkd::anim
