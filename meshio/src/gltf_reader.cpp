// glTF 2.0 through tinygltf (Debian's libtinygltf, which parses the JSON with
// nlohmann_json and decodes GLB containers, data URIs and external buffers).
// tinygltf checks the document's shape but not every byte range, so each
// accessor is checked here against its buffer view and buffer before a byte
// of it is read. The bind pose is the default scene's node hierarchy at rest:
// each mesh instance is placed by its node's world transform, except that a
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
      : model_(model), builder_(name, MeshFormat::kGltf) {}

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

  struct ElementView {
    const unsigned char* data = nullptr;  // nullptr: no buffer view, all zeros
    size_t stride = 0;
    size_t count = 0;
    int component_type = 0;
    size_t component_size = 0;
  };

  static size_t component_size(int type) {
    switch (type) {
      case TINYGLTF_COMPONENT_TYPE_BYTE:
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        return 1;
      case TINYGLTF_COMPONENT_TYPE_SHORT:
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
        return 2;
      case TINYGLTF_COMPONENT_TYPE_INT:
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      case TINYGLTF_COMPONENT_TYPE_FLOAT:
        return 4;
      default:
        return 0;
    }
  }

  // `count` elements of `element_size` bytes, `stride` apart, starting at
  // `offset` within buffer view `view_index`: checked against the view and
  // its buffer, then returned as a pointer into the buffer.
  const unsigned char* view_bytes(int view_index, uint64_t offset, uint64_t count,
                                  uint64_t element_size, uint64_t* stride,
                                  const std::string& where) const {
    if (view_index < 0 || view_index >= static_cast<int>(model_.bufferViews.size())) {
      fail(where, "buffer view " + std::to_string(view_index) + " does not exist");
    }
    const tinygltf::BufferView& view = model_.bufferViews[view_index];
    if (view.buffer < 0 || view.buffer >= static_cast<int>(model_.buffers.size())) {
      fail(where, "buffer " + std::to_string(view.buffer) + " does not exist");
    }
    const tinygltf::Buffer& buffer = model_.buffers[view.buffer];
    const uint64_t buffer_size = buffer.data.size();
    if (view.byteOffset > buffer_size || view.byteLength > buffer_size - view.byteOffset) {
      fail(where, "buffer view " + std::to_string(view_index) + " (bytes " +
                      std::to_string(view.byteOffset) + " + " + std::to_string(view.byteLength) +
                      ") exceeds buffer " + std::to_string(view.buffer) + " of " +
                      std::to_string(buffer_size) + " bytes");
    }
    if (*stride == 0) *stride = view.byteStride != 0 ? view.byteStride : element_size;
    if (*stride < element_size) {
      fail(where, "byte stride " + std::to_string(*stride) + " is smaller than an element");
    }
    if (count > 0) {
      // The last element must end inside the view; computed so as not to overflow.
      const uint64_t length = view.byteLength;
      const bool fits = offset <= length && element_size <= length - offset &&
                        (count - 1) <= (length - offset - element_size) / *stride;
      if (!fits) {
        fail(where, std::to_string(count) + " elements at offset " + std::to_string(offset) +
                        " exceed buffer view " + std::to_string(view_index) + " of " +
                        std::to_string(length) + " bytes");
      }
    }
    return buffer.data.data() + view.byteOffset + offset;
  }

  // Accessor `index` checked to be `components` components of one of the
  // allowed component types.
  ElementView accessor_view(int index, int type, std::initializer_list<int> allowed,
                            const std::string& where) const {
    if (index < 0 || index >= static_cast<int>(model_.accessors.size())) {
      fail(where, "accessor " + std::to_string(index) + " does not exist");
    }
    const tinygltf::Accessor& accessor = model_.accessors[index];
    const std::string here = where + ", accessor " + std::to_string(index);
    if (accessor.type != type) fail(here, "has the wrong element type");
    bool ok = false;
    for (int a : allowed) ok = ok || accessor.componentType == a;
    if (!ok) {
      fail(here, "has unsupported component type " + std::to_string(accessor.componentType));
    }
    // Without a buffer view nothing above bounds the count; more elements
    // than uint32 can index is malformed for positions and indices alike.
    if (accessor.count > kMaxIndexableVertices) {
      fail(here, "count " + std::to_string(accessor.count) + " is too large");
    }
    ElementView v;
    v.count = accessor.count;
    v.component_type = accessor.componentType;
    v.component_size = component_size(accessor.componentType);
    const uint64_t components = type == TINYGLTF_TYPE_VEC3 ? 3 : 1;
    if (accessor.bufferView >= 0) {
      uint64_t stride = 0;
      v.data = view_bytes(accessor.bufferView, accessor.byteOffset, accessor.count,
                          components * v.component_size, &stride, here);
      v.stride = stride;
    }
    return v;
  }

  static double load_component(const unsigned char* p, int type) {
    switch (type) {
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        return *p;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        uint16_t v;
        std::memcpy(&v, p, 2);
        return v;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
        uint32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
      case TINYGLTF_COMPONENT_TYPE_FLOAT: {
        float v;
        std::memcpy(&v, p, 4);
        return v;
      }
      default:
        return 0;  // accessor_view admits no other type
    }
  }

  // All elements of an accessor as doubles (exact for float and uint32),
  // `components` per element, with its sparse substitution applied.
  std::vector<double> read_accessor(int index, int type, std::initializer_list<int> allowed,
                                    const std::string& where) const {
    const ElementView v = accessor_view(index, type, allowed, where);
    const size_t components = type == TINYGLTF_TYPE_VEC3 ? 3 : 1;
    std::vector<double> out(v.count * components, 0.0);
    if (v.data) {
      for (size_t i = 0; i < v.count; ++i) {
        for (size_t c = 0; c < components; ++c) {
          out[i * components + c] =
              load_component(v.data + i * v.stride + c * v.component_size, v.component_type);
        }
      }
    }
    const tinygltf::Accessor& accessor = model_.accessors[index];
    if (accessor.sparse.isSparse) {
      const std::string here = where + ", accessor " + std::to_string(index) + " sparse";
      const auto& sparse = accessor.sparse;
      if (sparse.count < 1 || static_cast<size_t>(sparse.count) > v.count) {
        fail(here,
             "count " + std::to_string(sparse.count) + " is not in 1.." + std::to_string(v.count));
      }
      const int index_type = sparse.indices.componentType;
      if (index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
          index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
          index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
        fail(here, "indices have unsupported component type " + std::to_string(index_type));
      }
      const size_t index_size = component_size(index_type);
      if (sparse.indices.byteOffset < 0 || sparse.values.byteOffset < 0) {
        fail(here, "negative byte offset");
      }
      // Sparse indices and values are tightly packed (glTF 2.0, section "Sparse Accessors").
      uint64_t index_stride = index_size;
      const unsigned char* indices =
          view_bytes(sparse.indices.bufferView, sparse.indices.byteOffset, sparse.count, index_size,
                     &index_stride, here + " indices");
      const uint64_t element_size = components * v.component_size;
      uint64_t value_stride = element_size;
      const unsigned char* values =
          view_bytes(sparse.values.bufferView, sparse.values.byteOffset, sparse.count, element_size,
                     &value_stride, here + " values");
      for (int k = 0; k < sparse.count; ++k) {
        const double target = load_component(indices + k * index_size, index_type);
        if (target >= static_cast<double>(v.count)) {
          fail(here, "index " + std::to_string(static_cast<uint64_t>(target)) + " out of range (" +
                         std::to_string(v.count) + " elements)");
        }
        const size_t at = static_cast<size_t>(target);
        for (size_t c = 0; c < components; ++c) {
          out[at * components + c] =
              load_component(values + k * element_size + c * v.component_size, v.component_type);
        }
      }
    }
    return out;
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
      const std::vector<double> local =
          read_accessor(position->second, TINYGLTF_TYPE_VEC3, {TINYGLTF_COMPONENT_TYPE_FLOAT},
                        where + " POSITION");
      const uint64_t vertex_count = local.size() / 3;
      const uint64_t base = builder_.vertex_count();
      if (vertex_count > kMaxIndexableVertices - base) {
        fail(where, "more vertices than uint32 indices can address");
      }
      for (uint64_t i = 0; i < vertex_count; ++i) {
        const double* p3 = &local[i * 3];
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
        const std::vector<double> indices = read_accessor(
            primitive.indices, TINYGLTF_TYPE_SCALAR,
            {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
             TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT},
            where + " indices");
        order.reserve(indices.size());
        for (size_t k = 0; k < indices.size(); ++k) {
          if (indices[k] >= static_cast<double>(vertex_count)) {
            fail(where + " indices", "index " + std::to_string(static_cast<uint64_t>(indices[k])) +
                                         " at " + std::to_string(k) + " out of range (" +
                                         std::to_string(vertex_count) + " vertices)");
          }
          order.push_back(static_cast<uint32_t>(indices[k]));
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
