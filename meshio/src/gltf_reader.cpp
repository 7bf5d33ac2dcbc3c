// glTF 2.0 through tinygltf (Debian's libtinygltf, which parses the JSON with
// nlohmann_json and decodes GLB containers, data URIs and external buffers).
// tinygltf checks the document's shape but not every byte range, so each
// accessor is checked against its buffer view and buffer before a byte of it
// is read (gltf_accessors.cpp, shared with pathkd_anim). The bind pose is the default scene's node
// hierarchy at rest: each mesh instance is placed by its node's world transform, except that a
// skinned mesh ignores its node's transform, as the glTF 2.0 specification
// (section "Skins") requires; morph targets are not applied.
#include <tiny_gltf.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "io_error.hpp"
#include "mesh_builder.hpp"
#include "pathkd/gltf_accessors.hpp"
#include "readers.hpp"

namespace pathkd::io {

namespace {

// Column-major 4x4, as glTF stores node matrices.
using Matrix4 = std::array<double, 16>;

constexpr Matrix4 kIdentity4 = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};

Matrix4 multiply(const Matrix4& a, const Matrix4& b) {
  Matrix4 c{};
  for (int col = 0; col < 4; ++col) {
    for (int row = 0; row < 4; ++row) {
      double sum = 0;
      for (int k = 0; k < 4; ++k) sum += a[k * 4 + row] * b[col * 4 + k];
      c[col * 4 + row] = sum;
    }
  }
  return c;
}

// The tinygltf call answered only in words; a missing file is an I/O error,
// anything else a malformed document.
[[noreturn]] void throw_tinygltf_error(const std::string& name, const std::string& err) {
  std::string what = err;
  while (!what.empty() && (what.back() == '\n' || what.back() == '\r')) what.pop_back();
  if (what.empty()) what = "tinygltf refused the file";
  if (what.find("File not found") != std::string::npos ||
      what.find("File read error") != std::string::npos) {
    throw_io_error(name, what);
  }
  throw_parse_error(name, "", what);
}

class GltfReader {
 public:
  GltfReader(const tinygltf::Model& model, const std::string& name)
      : model_(model), accessors_(model), builder_(name, MeshFormat::kGltf) {}

  LoadedMesh read(MeshFormat format) {
    check_extensions();
    std::vector<int> roots = scene_roots();
    walk(roots);
    LoadedMesh out = builder_.finish();
    out.info.format = format;
    return out;
  }

 private:
  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw_parse_error(builder_.name(), where, what);
  }

  // Extensions that change where positions or indices come from cannot be
  // honoured, so a file that requires one is refused rather than misread.
  void check_extensions() const {
    for (const std::string& ext : model_.extensionsRequired) {
      const bool harmless = ext.rfind("KHR_materials_", 0) == 0 ||
                            ext.rfind("KHR_texture_", 0) == 0 || ext == "KHR_lights_punctual";
      if (!harmless) fail("extensionsRequired", "unsupported required extension '" + ext + "'");
    }
  }

  std::vector<int> scene_roots() const {
    if (model_.defaultScene >= static_cast<int>(model_.scenes.size())) {
      fail("scene", "default scene " + std::to_string(model_.defaultScene) + " does not exist (" +
                        std::to_string(model_.scenes.size()) + " scenes)");
    }
    if (!model_.scenes.empty()) {
      // "scene" is optional; the first scene is then the natural choice.
      return model_.scenes[std::max(model_.defaultScene, 0)].nodes;
    }
    // No scene at all: every node that is nobody's child is a root.
    std::vector<bool> is_child(model_.nodes.size(), false);
    for (const tinygltf::Node& node : model_.nodes) {
      for (int child : node.children) {
        if (child >= 0 && child < static_cast<int>(model_.nodes.size())) is_child[child] = true;
      }
    }
    std::vector<int> roots;
    for (size_t n = 0; n < model_.nodes.size(); ++n) {
      if (!is_child[n]) roots.push_back(static_cast<int>(n));
    }
    return roots;
  }

  Matrix4 local_transform(const tinygltf::Node& node, const std::string& where) const {
    for (double v : node.matrix) {
      if (!std::isfinite(v)) fail(where, "matrix has a non-finite entry");
    }
    if (!node.matrix.empty()) {
      if (node.matrix.size() != 16) fail(where, "matrix must have 16 entries");
      Matrix4 m;
      std::copy(node.matrix.begin(), node.matrix.end(), m.begin());
      return m;
    }
    const auto check = [&](const std::vector<double>& v, size_t size, const char* what) {
      if (!v.empty() && v.size() != size) {
        fail(where, std::string(what) + " must have " + std::to_string(size) + " entries");
      }
      for (double x : v) {
        if (!std::isfinite(x)) fail(where, std::string(what) + " has a non-finite entry");
      }
    };
    check(node.translation, 3, "translation");
    check(node.rotation, 4, "rotation");
    check(node.scale, 3, "scale");
    double t[3] = {0, 0, 0}, s[3] = {1, 1, 1}, q[4] = {0, 0, 0, 1};
    std::copy(node.translation.begin(), node.translation.end(), t);
    std::copy(node.scale.begin(), node.scale.end(), s);
    std::copy(node.rotation.begin(), node.rotation.end(), q);
    // Exporters write unit quaternions to float precision; normalizing keeps
    // the rotation a rotation.
    const double len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (len == 0) fail(where, "rotation is the zero quaternion");
    const double x = q[0] / len, y = q[1] / len, z = q[2] / len, w = q[3] / len;
    const double r[9] = {1 - 2 * (y * y + z * z), 2 * (x * y + z * w),     2 * (x * z - y * w),
                         2 * (x * y - z * w),     1 - 2 * (x * x + z * z), 2 * (y * z + x * w),
                         2 * (x * z + y * w),     2 * (y * z - x * w),     1 - 2 * (x * x + y * y)};
    // M = T * R * S, column-major: column c of R scaled by s[c].
    Matrix4 m{};
    for (int c = 0; c < 3; ++c) {
      for (int row = 0; row < 3; ++row) m[c * 4 + row] = r[c * 3 + row] * s[c];
    }
    m[12] = t[0];
    m[13] = t[1];
    m[14] = t[2];
    m[15] = 1;
    return m;
  }

  // Depth-first, pre-order, children in listed order; an explicit stack so
  // that a deep chain of nodes cannot overflow the call stack.
  void walk(const std::vector<int>& roots) {
    std::vector<bool> seen(model_.nodes.size(), false);
    struct Pending {
      int node;
      Matrix4 parent;
    };
    std::vector<Pending> stack;
    for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.push_back({*it, kIdentity4});
    while (!stack.empty()) {
      const Pending top = stack.back();
      stack.pop_back();
      const std::string where = "node " + std::to_string(top.node);
      if (top.node < 0 || top.node >= static_cast<int>(model_.nodes.size())) {
        fail(where, "does not exist (" + std::to_string(model_.nodes.size()) + " nodes)");
      }
      // glTF nodes form disjoint trees; a second visit means a cycle or a
      // node with two parents, either of which would repeat geometry forever
      // or exponentially.
      if (seen[top.node]) fail(where, "is reached twice: the node hierarchy is not a tree");
      seen[top.node] = true;
      const tinygltf::Node& node = model_.nodes[top.node];
      const Matrix4 world = multiply(top.parent, local_transform(node, where));
      if (node.mesh >= 0) {
        if (node.mesh >= static_cast<int>(model_.meshes.size())) {
          fail(where, "mesh " + std::to_string(node.mesh) + " does not exist");
        }
        add_mesh(node.mesh, node.skin >= 0 ? kIdentity4 : world, where);
      }
      for (auto it = node.children.rbegin(); it != node.children.rend(); ++it) {
        stack.push_back({*it, world});
      }
    }
  }

  // An accessor through the shared reader (pathkd/gltf_accessors.hpp), its
  // errors restated as this file's ("NAME: WHERE: WHAT").
  template <class Read>
  auto read_accessor(Read&& read) const {
    try {
      return read(accessors_);
    } catch (const Error& e) {
      throw_parse_error(builder_.name(), "", e.what());
    }
  }

  void add_mesh(int mesh_index, const Matrix4& world, const std::string& node_where) {
    const tinygltf::Mesh& mesh = model_.meshes[mesh_index];
    // Required and non-empty (glTF 2.0 schema); tinygltf leaves a mistyped
    // "primitives" empty rather than refusing it.
    if (mesh.primitives.empty()) {
      fail(node_where + ", mesh " + std::to_string(mesh_index), "has no primitives");
    }
    ++builder_.info().mesh_instances;
    for (size_t p = 0; p < mesh.primitives.size(); ++p) {
      const tinygltf::Primitive& primitive = mesh.primitives[p];
      const std::string where =
          node_where + ", mesh " + std::to_string(mesh_index) + " primitive " + std::to_string(p);
      const int mode = primitive.mode < 0 ? TINYGLTF_MODE_TRIANGLES : primitive.mode;
      if (mode == TINYGLTF_MODE_POINTS || mode == TINYGLTF_MODE_LINE ||
          mode == TINYGLTF_MODE_LINE_LOOP || mode == TINYGLTF_MODE_LINE_STRIP) {
        ++builder_.info().skipped_primitives;
        continue;
      }
      if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
          mode != TINYGLTF_MODE_TRIANGLE_FAN) {
        fail(where, "unknown mode " + std::to_string(mode));
      }
      if (primitive.extensions.count("KHR_draco_mesh_compression")) {
        fail(where, "Draco-compressed primitives are not supported");
      }
      const auto position = primitive.attributes.find("POSITION");
      if (position == primitive.attributes.end()) fail(where, "has no POSITION attribute");
      const std::vector<float> local = read_accessor([&](const gltf::AccessorReader& r) {
        return r.read_floats(position->second, TINYGLTF_TYPE_VEC3, where + " POSITION",
                             gltf::Components::kFloat);
      });
      const uint64_t vertex_count = local.size() / 3;
      const uint64_t base = builder_.vertex_count();
      if (vertex_count > kMaxIndexableVertices - base) {
        fail(where, "more vertices than uint32 indices can address");
      }
      for (uint64_t i = 0; i < vertex_count; ++i) {
        const float* p3 = &local[i * 3];
        double out[3];
        for (int row = 0; row < 3; ++row) {
          out[row] = world[row] * p3[0] + world[4 + row] * p3[1] + world[8 + row] * p3[2] +
                     world[12 + row];
        }
        builder_.add_vertex(out[0], out[1], out[2],
                            [&] { return where + " POSITION " + std::to_string(i); });
      }

      std::vector<uint32_t> order;  // the primitive's vertex sequence
      if (primitive.indices >= 0) {
        order = read_accessor([&](const gltf::AccessorReader& r) {
          return r.read_uints(primitive.indices, TINYGLTF_TYPE_SCALAR, where + " indices");
        });
        for (size_t k = 0; k < order.size(); ++k) {
          if (order[k] >= vertex_count) {
            fail(where + " indices", "index " + std::to_string(order[k]) + " at " +
                                         std::to_string(k) + " out of range (" +
                                         std::to_string(vertex_count) + " vertices)");
          }
        }
      } else {
        order.resize(vertex_count);
        for (uint64_t i = 0; i < vertex_count; ++i) order[i] = static_cast<uint32_t>(i);
      }
      const uint32_t b = static_cast<uint32_t>(base);
      const size_t n = order.size();
      if (mode == TINYGLTF_MODE_TRIANGLES) {
        if (n % 3 != 0) fail(where, std::to_string(n) + " vertices is not a multiple of 3");
        for (size_t k = 0; k < n; k += 3) {
          builder_.add_triangle(b + order[k], b + order[k + 1], b + order[k + 2]);
        }
      } else {
        if (n < 3)
          fail(where, "a strip or fan needs at least 3 vertices, has " + std::to_string(n));
        for (size_t k = 0; k + 2 < n; ++k) {
          if (mode == TINYGLTF_MODE_TRIANGLE_FAN) {
            // Same winding as the specification's (v(k+1), v(k+2), v0), with v0 first
            // like every polygon fan of this loader.
            builder_.add_triangle(b + order[0], b + order[k + 1], b + order[k + 2]);
          } else if (k % 2 == 0) {
            builder_.add_triangle(b + order[k], b + order[k + 1], b + order[k + 2]);
          } else {
            // Odd strip triangles swap their first two vertices to keep the winding.
            builder_.add_triangle(b + order[k + 1], b + order[k], b + order[k + 2]);
          }
        }
      }
      ++builder_.info().faces;
    }
  }

  const tinygltf::Model& model_;
  const gltf::AccessorReader accessors_;
  MeshBuilder builder_;
};

// Images are irrelevant to ray queries: skip decoding them (faster, and a
// broken texture does not make the geometry unreadable).
bool skip_image(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                const unsigned char*, int, void*) {
  return true;
}

}  // namespace

LoadedMesh read_gltf(std::span<const std::byte> bytes, bool binary, const std::string& name,
                     const std::string& base_dir) {
  if (bytes.size() > std::numeric_limits<unsigned int>::max()) {
    throw_parse_error(name, "", "larger than the 4 GiB tinygltf can read");
  }
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(skip_image, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  bool ok = false;
  try {
    const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
    const auto size = static_cast<unsigned int>(bytes.size());
    ok = binary ? loader.LoadBinaryFromMemory(&model, &err, &warn, data, size, base_dir)
                : loader.LoadASCIIFromString(&model, &err, &warn,
                                             reinterpret_cast<const char*>(data), size, base_dir);
  } catch (const std::exception& e) {
    // nlohmann_json inside tinygltf may throw on values of unexpected types.
    throw_parse_error(name, "", std::string("tinygltf: ") + e.what());
  }
  if (!ok) throw_tinygltf_error(name, err);
  GltfReader reader(model, name);
  return reader.read(binary ? MeshFormat::kGlb : MeshFormat::kGltf);
}

}  // namespace pathkd::io
