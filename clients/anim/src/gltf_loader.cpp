#include "pathkd/anim/gltf_loader.hpp"

#include <tiny_gltf.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string_view>

#include "pathkd/gltf_accessors.hpp"
#include "topology.hpp"

namespace pathkd::anim {

using gltf::AccessorReader;

namespace {

[[noreturn]] void fail(const std::string& message, int64_t element = -1) {
  throw pathkd::Error(pathkd::ErrorCode::kParseError, message, element);
}

// Accessors can be referenced any number of times, so the file's size does
// not bound what morph targets expand to: bound it here.
constexpr int64_t kMaxMorphTargets = 1024;
constexpr uint64_t kMaxMorphFloats = 1ull << 28;

// Textures play no part in ray queries: keep their URIs, decode nothing.
bool skip_image(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                const unsigned char*, int, void*) {
  return true;
}

// glTF 2.0 requires a loader to refuse a file whose extensionsRequired names
// an extension it does not implement. These affect only appearance (ignored
// here, as textures are) or are implemented (KHR_mesh_quantization: integer
// attributes); every other required extension is refused, Draco and meshopt
// compression among them.
bool supported_extension(const std::string& name) {
  for (const char* prefix : {"KHR_materials_", "KHR_texture_", "EXT_texture_", "KHR_lights_",
                             "EXT_lights_", "MSFT_texture_"}) {
    if (name.rfind(prefix, 0) == 0) return true;
  }
  return name == "KHR_mesh_quantization" || name == "KHR_techniques_webgl" ||
         name == "KHR_technique_webgl" || name == "KHR_xmp" || name == "KHR_xmp_json_ld";
}

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

template <typename T>
void check_finite(const std::vector<T>& v, const std::string& what) {
  for (size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) fail(what + " component " + std::to_string(i) + " is not finite");
  }
}

Node convert_node(const tinygltf::Model& gm, size_t i) {
  const tinygltf::Node& gn = gm.nodes[i];
  const std::string what = "node " + std::to_string(i);
  Node node;
  node.name = gn.name;
  for (int c : gn.children) {
    if (c < 0) fail(what + " has a negative child index", i);
    node.children.push_back(static_cast<uint32_t>(c));
  }
  node.mesh = gn.mesh;
  node.skin = gn.skin;
  // A present TRS or matrix property: `count` finite numbers.
  const auto check_numbers = [&](const std::vector<double>& v, size_t count, const char* name) {
    if (v.size() != count) {
      fail(what + ": " + name + " must have " + std::to_string(count) + " numbers", i);
    }
    check_finite(v, what + " " + name);
  };
  if (!gn.translation.empty()) {
    check_numbers(gn.translation, 3, "translation");
    node.translation = {gn.translation[0], gn.translation[1], gn.translation[2]};
  }
  if (!gn.rotation.empty()) {
    check_numbers(gn.rotation, 4, "rotation");
    node.rotation = normalize({gn.rotation[0], gn.rotation[1], gn.rotation[2], gn.rotation[3]});
  }
  if (!gn.scale.empty()) {
    check_numbers(gn.scale, 3, "scale");
    node.scale = {gn.scale[0], gn.scale[1], gn.scale[2]};
  }
  if (!gn.matrix.empty()) {
    check_numbers(gn.matrix, 16, "matrix");
    Mat4 m;
    std::copy(gn.matrix.begin(), gn.matrix.end(), m.m.begin());
    node.matrix = m;
  }
  check_finite(gn.weights, what + " weights");
  node.weights.assign(gn.weights.begin(), gn.weights.end());
  return node;
}

int attribute(const tinygltf::Primitive& p, const std::string& name) {
  const auto it = p.attributes.find(name);
  return it == p.attributes.end() ? -1 : it->second;
}

uint32_t skin_sets(const tinygltf::Primitive& p) {
  uint32_t sets = 0;
  while (attribute(p, "JOINTS_" + std::to_string(sets)) >= 0 &&
         attribute(p, "WEIGHTS_" + std::to_string(sets)) >= 0) {
    ++sets;
  }
  return sets;
}

bool is_triangles(int mode) {
  return mode == -1 || mode == kModeTriangles || mode == kModeTriangleStrip ||
         mode == kModeTriangleFan;
}

Mesh convert_mesh(const tinygltf::Model& gm, const AccessorReader& reader, size_t mi,
                  std::vector<std::string>& warnings) {
  const tinygltf::Mesh& gmesh = gm.meshes[mi];
  Mesh mesh;
  mesh.name = gmesh.name;
  const std::string mw = "mesh " + std::to_string(mi);
  // First pass: which primitives count, their most skin sets, their targets.
  uint32_t sets = 0;
  int64_t target_count = -1;
  for (size_t pi = 0; pi < gmesh.primitives.size(); ++pi) {
    const tinygltf::Primitive& p = gmesh.primitives[pi];
    const std::string what = mw + " primitive " + std::to_string(pi);
    if (!is_triangles(p.mode)) {
      if (p.mode < 0 || p.mode > kModeTriangleFan) {
        fail(what + ": mode " + std::to_string(p.mode) + " is not a glTF topology", pi);
      }
      warnings.push_back(what + ": points or lines (mode " + std::to_string(p.mode) + ") skipped");
      continue;
    }
    if (attribute(p, "POSITION") < 0) {
      warnings.push_back(what + ": no POSITION attribute, skipped");
      continue;
    }
    sets = std::max(sets, skin_sets(p));
    if (target_count < 0) {
      target_count = static_cast<int64_t>(p.targets.size());
    } else if (target_count != static_cast<int64_t>(p.targets.size())) {
      fail(what + " has " + std::to_string(p.targets.size()) +
               " morph targets but an earlier "
               "primitive has " +
               std::to_string(target_count) + " (glTF requires the same number in every primitive)",
           pi);
    }
  }
  if (target_count < 0) target_count = 0;
  if (target_count > kMaxMorphTargets) {
    fail(mw + " has " + std::to_string(target_count) + " morph targets, over the limit of " +
             std::to_string(kMaxMorphTargets),
         mi);
  }
  mesh.influences = 4 * sets;
  mesh.targets.resize(static_cast<size_t>(target_count));
  if (!gmesh.weights.empty() && gmesh.weights.size() != mesh.targets.size()) {
    fail(mw + " has " + std::to_string(gmesh.weights.size()) + " weights for " +
             std::to_string(mesh.targets.size()) + " morph targets",
         mi);
  }
  check_finite(gmesh.weights, mw + " weights");
  mesh.default_weights.assign(mesh.targets.size(), 0.0f);
  for (size_t k = 0; k < gmesh.weights.size(); ++k)
    mesh.default_weights[k] = static_cast<float>(gmesh.weights[k]);

  uint64_t morph_floats = 0;
  for (size_t pi = 0; pi < gmesh.primitives.size(); ++pi) {
    const tinygltf::Primitive& p = gmesh.primitives[pi];
    if (!is_triangles(p.mode) || attribute(p, "POSITION") < 0) continue;
    const std::string what = mw + " primitive " + std::to_string(pi);
    const std::vector<float> positions = reader.read_floats(
        attribute(p, "POSITION"), TINYGLTF_TYPE_VEC3, what + " POSITION", gltf::Components::kAny);
    const size_t n = positions.size() / 3;
    const uint64_t base = mesh.vertex_count();
    if (base + n > pathkd::kMaxVertices) fail(mw + ": more than the limit of vertices", mi);
    std::vector<uint32_t> order;
    if (p.indices >= 0) {
      order = reader.read_uints(p.indices, TINYGLTF_TYPE_SCALAR, what + " indices");
      for (size_t k = 0; k < order.size(); ++k) {
        if (order[k] >= n) {
          fail(what + ": index " + std::to_string(k) + " = " + std::to_string(order[k]) +
                   " is out of range (" + std::to_string(n) + " vertices)",
               k);
        }
      }
    } else {
      order.resize(n);
      for (size_t k = 0; k < n; ++k) order[k] = static_cast<uint32_t>(k);
    }
    const int mode = p.mode == -1 ? kModeTriangles : p.mode;
    if (!append_triangles(mode, order, static_cast<uint32_t>(base), mesh.indices)) {
      fail(what + ": TRIANGLES with " + std::to_string(order.size()) +
               " vertices, not a multiple of 3",
           pi);
    }
    mesh.positions.insert(mesh.positions.end(), positions.begin(), positions.end());
    // Skin influences: this primitive's sets, zero weights for the rest.
    const uint32_t my_sets = skin_sets(p);
    const size_t inf_base = mesh.joints.size();
    mesh.joints.resize(inf_base + n * mesh.influences, 0);
    mesh.weights.resize(inf_base + n * mesh.influences, 0.0f);
    for (uint32_t s = 0; s < my_sets; ++s) {
      const std::string sj = "JOINTS_" + std::to_string(s);
      const std::string sw = "WEIGHTS_" + std::to_string(s);
      const std::vector<uint32_t> joints =
          reader.read_uints(attribute(p, sj), TINYGLTF_TYPE_VEC4, what + " " + sj);
      const std::vector<float> weights =
          reader.read_floats(attribute(p, sw), TINYGLTF_TYPE_VEC4, what + " " + sw);
      if (joints.size() != 4 * n || weights.size() != 4 * n) {
        fail(what + ": " + sj + " or " + sw + " count differs from POSITION's " + std::to_string(n),
             pi);
      }
      for (size_t v = 0; v < n; ++v) {
        for (uint32_t c = 0; c < 4; ++c) {
          const size_t dst = inf_base + v * mesh.influences + s * 4 + c;
          if (joints[v * 4 + c] > 0xFFFF) fail(what + ": joint index over 65535", v);
          // A zero weight may name any joint; keep it harmless.
          mesh.joints[dst] = weights[v * 4 + c] != 0 ? static_cast<uint16_t>(joints[v * 4 + c]) : 0;
          mesh.weights[dst] = weights[v * 4 + c];
        }
      }
    }
    for (size_t t = 0; t < p.targets.size(); ++t) {
      std::vector<float>& target = mesh.targets[t];
      const auto it = p.targets[t].find("POSITION");
      if (it == p.targets[t].end()) {
        morph_floats += 3 * n;
        if (morph_floats > kMaxMorphFloats) fail(mw + ": morph targets exceed the limit", mi);
        target.resize(target.size() + 3 * n, 0.0f);
        continue;
      }
      const std::vector<float> d = reader.read_floats(
          it->second, TINYGLTF_TYPE_VEC3, what + " target " + std::to_string(t) + " POSITION",
          gltf::Components::kAny);
      if (d.size() != 3 * n) {
        fail(what + ": morph target " + std::to_string(t) + " has " + std::to_string(d.size() / 3) +
                 " displacements for " + std::to_string(n) + " vertices",
             t);
      }
      target.insert(target.end(), d.begin(), d.end());
      morph_floats += d.size();
      if (morph_floats > kMaxMorphFloats) {
        fail(mw + ": morph targets exceed the limit of " + std::to_string(kMaxMorphFloats) +
                 " displacement values",
             mi);
      }
    }
  }
  return mesh;
}

Skin convert_skin(const tinygltf::Model& gm, const AccessorReader& reader, size_t si) {
  const tinygltf::Skin& gs = gm.skins[si];
  Skin skin;
  skin.name = gs.name;
  for (int j : gs.joints) {
    if (j < 0) fail("skin " + std::to_string(si) + " has a negative joint index", si);
    skin.joints.push_back(static_cast<uint32_t>(j));
  }
  skin.inverse_bind.resize(skin.joints.size());
  if (gs.inverseBindMatrices >= 0) {
    const std::vector<float> m =
        reader.read_floats(gs.inverseBindMatrices, TINYGLTF_TYPE_MAT4,
                           "skin " + std::to_string(si) + " inverseBindMatrices");
    if (m.size() / 16 < skin.joints.size()) {
      fail("skin " + std::to_string(si) + " has " + std::to_string(m.size() / 16) +
               " inverse bind matrices for " + std::to_string(skin.joints.size()) + " joints",
           si);
    }
    for (size_t j = 0; j < skin.joints.size(); ++j) {
      std::copy(m.begin() + 16 * j, m.begin() + 16 * (j + 1), skin.inverse_bind[j].m.begin());
    }
  }
  return skin;
}

Animation convert_animation(const tinygltf::Model& gm, const AccessorReader& reader, size_t ai,
                            std::vector<std::string>& warnings) {
  const tinygltf::Animation& ga = gm.animations[ai];
  const std::string aw = "animation " + std::to_string(ai);
  Animation anim;
  anim.name = ga.name.empty() ? std::to_string(ai) : ga.name;
  std::map<int, uint32_t> converted;  // glTF sampler -> our sampler
  for (size_t ci = 0; ci < ga.channels.size(); ++ci) {
    const tinygltf::AnimationChannel& gc = ga.channels[ci];
    const std::string cw = aw + " channel " + std::to_string(ci);
    if (gc.target_node < 0) {
      warnings.push_back(cw + " has no target node, ignored");
      continue;
    }
    Channel ch;
    ch.node = static_cast<uint32_t>(gc.target_node);
    if (gc.target_path == "translation")
      ch.path = ChannelPath::kTranslation;
    else if (gc.target_path == "rotation")
      ch.path = ChannelPath::kRotation;
    else if (gc.target_path == "scale")
      ch.path = ChannelPath::kScale;
    else if (gc.target_path == "weights")
      ch.path = ChannelPath::kWeights;
    else {
      warnings.push_back(cw + ": path \"" + gc.target_path + "\" ignored");
      continue;
    }
    if (gc.sampler < 0 || static_cast<size_t>(gc.sampler) >= ga.samplers.size()) {
      fail(cw + " names sampler " + std::to_string(gc.sampler) + ", which does not exist", ci);
    }
    auto found = converted.find(gc.sampler);
    if (found == converted.end()) {
      const tinygltf::AnimationSampler& gs = ga.samplers[static_cast<size_t>(gc.sampler)];
      const std::string sw = aw + " sampler " + std::to_string(gc.sampler);
      Sampler s;
      if (gs.interpolation == "STEP")
        s.interpolation = Interpolation::kStep;
      else if (gs.interpolation == "LINEAR" || gs.interpolation.empty())
        s.interpolation = Interpolation::kLinear;
      else if (gs.interpolation == "CUBICSPLINE")
        s.interpolation = Interpolation::kCubicSpline;
      else
        fail(sw + ": interpolation \"" + gs.interpolation + "\" is not STEP, LINEAR or CUBICSPLINE",
             gc.sampler);
      s.input = reader.read_floats(gs.input, TINYGLTF_TYPE_SCALAR, sw + " input");
      const int type = ch.path == ChannelPath::kRotation  ? TINYGLTF_TYPE_VEC4
                       : ch.path == ChannelPath::kWeights ? TINYGLTF_TYPE_SCALAR
                                                          : TINYGLTF_TYPE_VEC3;
      s.output = reader.read_floats(gs.output, type, sw + " output");
      const size_t per_key =
          (s.interpolation == Interpolation::kCubicSpline ? 3 : 1) * s.input.size();
      if (type == TINYGLTF_TYPE_SCALAR) {
        if (s.output.size() % per_key != 0) {
          fail(sw + ": " + std::to_string(s.output.size()) + " weights do not divide into " +
                   std::to_string(per_key) + " values",
               gc.sampler);
        }
        s.components = static_cast<uint32_t>(s.output.size() / per_key);
      } else {
        s.components = AccessorReader::components_of(type);
      }
      found = converted.emplace(gc.sampler, static_cast<uint32_t>(anim.samplers.size())).first;
      anim.samplers.push_back(std::move(s));
    }
    ch.sampler = found->second;
    anim.channels.push_back(ch);
  }
  return anim;
}

std::vector<unsigned char> read_file(const std::string& path, uint64_t max_bytes) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw pathkd::Error(pathkd::ErrorCode::kIoError,
                        "cannot read " + path + ": not a regular file");
  }
  const uint64_t size = std::filesystem::file_size(path, ec);
  if (ec)
    throw pathkd::Error(pathkd::ErrorCode::kIoError, "cannot read " + path + ": " + ec.message());
  if (size > max_bytes) {
    throw pathkd::Error(pathkd::ErrorCode::kLimitExceeded, path + ": " + std::to_string(size) +
                                                               " bytes exceed the limit of " +
                                                               std::to_string(max_bytes));
  }
  std::vector<unsigned char> bytes(size);
  std::ifstream in(path, std::ios::binary);
  if (!in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size))) {
    throw pathkd::Error(pathkd::ErrorCode::kIoError, "cannot read " + path);
  }
  return bytes;
}

Model load_unguarded(const std::string& path, const GltfLoadConfig& config) {
  const std::vector<unsigned char> bytes = read_file(path, config.max_file_bytes);
  if (bytes.empty()) fail(path + ": the file is empty");
  const std::string base_dir = std::filesystem::path(path).parent_path().string();
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(skip_image, nullptr);
  tinygltf::Model gm;
  std::string err, warn;
  const bool binary = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
  bool ok = false;
  if (binary) {
    ok = loader.LoadBinaryFromMemory(&gm, &err, &warn, bytes.data(),
                                     static_cast<unsigned int>(bytes.size()), base_dir);
  } else {
    ok = loader.LoadASCIIFromString(&gm, &err, &warn, reinterpret_cast<const char*>(bytes.data()),
                                    static_cast<unsigned int>(bytes.size()), base_dir);
  }
  if (!ok) {
    // tinygltf fails on compressed accessors before reporting the extension;
    // name it when the file mentions one.
    std::string note;
    const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    for (const char* ext : {"KHR_draco_mesh_compression", "EXT_meshopt_compression"}) {
      if (text.find(ext) != std::string_view::npos) {
        note = std::string(" (the file uses ") + ext + ", which this loader does not support)";
      }
    }
    fail(path + ": not a valid glTF 2.0 " + (binary ? "binary (.glb)" : "JSON (.gltf)") +
         " file: " + trim(err.empty() ? warn : err) + note);
  }
  for (const std::string& ext : gm.extensionsRequired) {
    if (!supported_extension(ext)) {
      fail(path + ": requires extension " + ext + ", which this loader does not support");
    }
  }
  try {
    Model model;
    if (!warn.empty()) model.warnings.push_back(trim(warn));
    const AccessorReader reader(gm);
    for (size_t i = 0; i < gm.nodes.size(); ++i) model.nodes.push_back(convert_node(gm, i));
    for (size_t i = 0; i < gm.meshes.size(); ++i)
      model.meshes.push_back(convert_mesh(gm, reader, i, model.warnings));
    for (size_t i = 0; i < gm.skins.size(); ++i) model.skins.push_back(convert_skin(gm, reader, i));
    for (size_t i = 0; i < gm.animations.size(); ++i) {
      model.animations.push_back(convert_animation(gm, reader, i, model.warnings));
    }
    if (gm.scenes.empty()) {
      // No scene: show every root node (glTF leaves this to the application).
      if (!gm.nodes.empty()) model.warnings.push_back("no scene: showing every root node");
      std::vector<bool> child(gm.nodes.size(), false);
      for (const auto& n : model.nodes) {
        for (uint32_t c : n.children)
          if (c < child.size()) child[c] = true;
      }
      for (size_t i = 0; i < child.size(); ++i)
        if (!child[i]) model.roots.push_back(static_cast<uint32_t>(i));
    } else {
      const int scene = gm.defaultScene >= 0 ? gm.defaultScene : 0;
      if (static_cast<size_t>(scene) >= gm.scenes.size()) {
        fail("the default scene " + std::to_string(scene) + " does not exist", scene);
      }
      for (int n : gm.scenes[static_cast<size_t>(scene)].nodes) {
        if (n < 0) fail("scene " + std::to_string(scene) + " names a negative node index", scene);
        model.roots.push_back(static_cast<uint32_t>(n));
      }
    }
    finalize_model(model);
    return model;
  } catch (const pathkd::Error& e) {
    throw pathkd::Error(e.code(), path + ": " + e.what(), e.element());
  } catch (const std::bad_alloc&) {
    throw pathkd::Error(pathkd::ErrorCode::kLimitExceeded, path + ": out of memory while loading");
  }
}

}  // namespace

Model load_gltf(const std::string& path, const GltfLoadConfig& config) {
  // Every failure leaves as a pathkd::Error, whatever raised it.
  try {
    return load_unguarded(path, config);
  } catch (const pathkd::Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw pathkd::Error(pathkd::ErrorCode::kLimitExceeded, path + ": out of memory while loading");
  } catch (const std::exception& e) {
    throw pathkd::Error(pathkd::ErrorCode::kParseError, path + ": " + e.what());
  }
}

}  // namespace pathkd::anim
