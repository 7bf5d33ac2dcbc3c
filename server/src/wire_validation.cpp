#include "wire_validation.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <unordered_set>

#include <fmt/format.h>

#include "pathkd/wire/envelope.hpp"

namespace pathkd::server {

namespace {

using wire::ErrorCode;

Failure invalid(std::string message, int64_t element) {
  return {ErrorCode::InvalidArgument, std::move(message), element};
}

// Index of the first non-finite float, or -1.
int64_t first_non_finite(std::span<const float> v) {
  for (size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) return int64_t(i);
  }
  return -1;
}

int64_t first_out_of_range(std::span<const float> v) {
  for (size_t i = 0; i < v.size(); ++i) {
    if (std::fabs(v[i]) > kMaxCoordinate) return int64_t(i);
  }
  return -1;
}

// Mesh i's instance_of: -1, or an earlier mesh, with no geometry of its own and within the
// instance limit (`instances` counts them so far).
std::optional<Failure> check_instance(
    const flatbuffers::Vector<flatbuffers::Offset<wire::Mesh>>& meshes, uint32_t i,
    const ServiceLimits& limits, uint32_t& instances) {
  const wire::Mesh& mesh = *meshes.Get(i);
  const int32_t of = mesh.instance_of();
  if (of == kNotInstance) return std::nullopt;
  if (of < 0 || uint32_t(of) >= i) {
    return invalid(fmt::format("mesh {}: instance_of {} is not an earlier mesh of the scene "
                               "(-1, or 0 to {})",
                               i, of, int64_t(i) - 1),
                   i);
  }
  const uint64_t indices = mesh.indices() ? mesh.indices()->size() : 0;
  const uint64_t positions = mesh.positions() ? mesh.positions()->size() : 0;
  if (indices != 0 || positions != 0) {
    return invalid(fmt::format("mesh {}: an instance (of mesh {}) has no geometry of its own, "
                               "but it has {} indices and {} position floats",
                               i, of, indices, positions),
                   i);
  }
  if (++instances > limits.max_instances_per_scene) {
    return Failure{ErrorCode::LimitExceeded,
                   fmt::format("mesh {}: the scene's instances exceed the limit of {}", i,
                               limits.max_instances_per_scene),
                   int64_t(limits.max_instances_per_scene)};
  }
  return std::nullopt;
}

}  // namespace

std::span<const float> as_span(const flatbuffers::Vector<float>* v) {
  if (!v) return {};
  return {v->data(), v->size()};
}

std::optional<Failure> mesh_views(const wire::CreateScene& m, const ServiceLimits& limits,
                                  std::vector<MeshView>& out) {
  const auto* meshes = m.meshes();
  if (!meshes || meshes->size() == 0) return invalid("a scene needs at least one mesh", -1);
  if (meshes->size() > limits.max_meshes_per_scene) {
    return Failure{ErrorCode::LimitExceeded,
                   fmt::format("{} meshes exceed the limit of {} per scene", meshes->size(),
                               limits.max_meshes_per_scene),
                   int64_t(limits.max_meshes_per_scene)};
  }
  uint64_t triangles = 0;
  uint32_t instances = 0;
  for (uint32_t i = 0; i < meshes->size(); ++i) {
    const wire::Mesh* mesh = meshes->Get(i);
    if (!mesh) return invalid(fmt::format("mesh {} is missing", i), i);
    if (mesh->motion() > wire::Motion::MAX) {
      return invalid(fmt::format("mesh {}: motion {} is unknown (Deforming = 0, Rigid = 1, "
                                 "Static = 2)",
                                 i, uint32_t(mesh->motion())),
                     i);
    }
    if (auto failure = check_instance(*meshes, i, limits, instances)) return failure;
    const uint64_t indices = mesh->indices() ? mesh->indices()->size() : 0;
    if (indices % 3 != 0) {
      return invalid(fmt::format("mesh {}: {} indices is not a multiple of 3", i, indices), i);
    }
    triangles += indices / 3;
    if (triangles > limits.max_triangles_per_scene) {
      return Failure{ErrorCode::LimitExceeded,
                     fmt::format("mesh {}: the scene's triangles exceed the limit of {}", i,
                                 limits.max_triangles_per_scene),
                     i};
    }
    const uint64_t positions = mesh->positions() ? mesh->positions()->size() : 0;
    if (positions % 3 != 0) {
      return invalid(
          fmt::format("mesh {}: {} position floats is not a multiple of 3", i, positions), i);
    }
    if (positions / 3 > kMaxVertices) {
      return Failure{ErrorCode::LimitExceeded,
                     fmt::format("mesh {}: {} vertices exceed the limit of {}", i, positions / 3,
                                 kMaxVertices),
                     i};
    }
    const uint32_t t = mesh->transform() ? mesh->transform()->size() : 0;
    if (t != 0 && t != 12) {
      return invalid(fmt::format("mesh {}: transform has {} floats, not 12", i, t), i);
    }
  }
  out.clear();
  out.reserve(meshes->size());
  for (const wire::Mesh* w : *meshes) {
    MeshView& mesh = out.emplace_back();
    if (const auto* indices = w->indices()) mesh.indices = {indices->data(), indices->size()};
    mesh.positions = as_span(w->positions());
    if (const auto* t = w->transform(); t && t->size() == 12) {
      std::copy(t->begin(), t->end(), mesh.transform.begin());
    }
    mesh.motion = wire::to_engine(w->motion());
    mesh.instance_of = w->instance_of();
  }
  return std::nullopt;
}

std::vector<MeshRules> mesh_rules(std::span<const MeshView> meshes) {
  std::vector<MeshRules> rules;
  rules.reserve(meshes.size());
  for (const MeshView& m : meshes) {
    rules.push_back({uint32_t(m.positions.size() / 3), m.motion, m.instance_of,
                     m.motion == Motion::kRigid || m.instance_of != kNotInstance});
    // An instance's geometry (its source's, down the chain) is traced in its own space too.
    for (int32_t k = m.instance_of; k != kNotInstance; k = rules[size_t(k)].instance_of) {
      rules[size_t(k)].placed = true;
    }
  }
  return rules;
}

bool flattening_transform(std::span<const float> t) {
  Transform transform;
  std::copy(t.begin(), t.begin() + transform.size(), transform.begin());
  return pathkd::transform_flattens(transform);
}

namespace {

// Each entry of one of UpdateFrame's lists (`kind`: "positions" or "transforms"):
// present, naming a mesh of the scene, at most once; then check(entry, mesh).
template <class Entry, class Check>
std::optional<Failure> check_entries(const flatbuffers::Vector<flatbuffers::Offset<Entry>>* list,
                                     const char* kind, uint32_t meshes, Check&& check) {
  if (!list) return std::nullopt;
  std::unordered_set<uint32_t> seen;
  for (uint32_t k = 0; k < list->size(); ++k) {
    const Entry* entry = list->Get(k);
    if (!entry) return invalid(fmt::format("{} entry {} is missing", kind, k), k);
    const uint32_t mesh = entry->mesh();
    if (mesh >= meshes) {
      return invalid(
          fmt::format("{} entry {}: mesh {} out of range (scene has {})", kind, k, mesh, meshes),
          mesh);
    }
    if (!seen.insert(mesh).second) {
      return invalid(fmt::format("{} entry {}: mesh {} named twice", kind, k, mesh), mesh);
    }
    if (auto failure = check(*entry, mesh)) return failure;
  }
  return std::nullopt;
}

}  // namespace

std::optional<Failure> check_update(const wire::UpdateFrame& m,
                                    std::span<const uint32_t> vertex_counts) {
  std::vector<MeshRules> rules(vertex_counts.size());
  for (size_t i = 0; i < rules.size(); ++i) rules[i].vertices = vertex_counts[i];
  return check_update(m, rules);
}

std::optional<Failure> check_update(const wire::UpdateFrame& m, std::span<const MeshRules> rules) {
  const uint32_t meshes = uint32_t(rules.size());
  auto positions = [&](const wire::MeshPositions& p, uint32_t mesh) -> std::optional<Failure> {
    // Named before anything else about the entry: the mesh takes no positions at all.
    if (rules[mesh].instance_of != kNotInstance) {
      return invalid(
          fmt::format("mesh {}: an instance (of mesh {}) has no positions of its own "
                      "to replace{}",
                      mesh, rules[mesh].instance_of,
                      rules[mesh].motion == Motion::kStatic ? "" : "; send its transform"),
          mesh);
    }
    if (rules[mesh].motion != Motion::kDeforming) {
      return invalid(
          fmt::format("mesh {}: a {} mesh keeps the positions it was created with{}", mesh,
                      motion_name(rules[mesh].motion),
                      rules[mesh].motion == Motion::kRigid ? "; send its transform" : ""),
          mesh);
    }
    const uint32_t vertices = rules[mesh].vertices;
    const auto values = as_span(p.positions());
    if (values.size() != 3ull * vertices) {
      return invalid(fmt::format("mesh {}: {} position floats, expected {} ({} vertices)", mesh,
                                 values.size(), 3ull * vertices, vertices),
                     mesh);
    }
    if (const int64_t bad = first_non_finite(values); bad >= 0) {
      return invalid(fmt::format("mesh {}: vertex {} has a NaN or Inf coordinate", mesh, bad / 3),
                     bad / 3);
    }
    // The engine refuses these too, but only when the frame is built: by then the frame
    // number is taken and earlier meshes of this update are uploaded.
    if (const int64_t far = first_out_of_range(values); far >= 0) {
      return invalid(fmt::format("mesh {}: vertex {} coordinate {} is {}, beyond the supported "
                                 "range of +-1e18",
                                 mesh, far / 3, "xyz"[far % 3], values[size_t(far)]),
                     far / 3);
    }
    return std::nullopt;
  };
  auto transforms = [&](const wire::MeshTransform& t, uint32_t mesh) -> std::optional<Failure> {
    if (rules[mesh].motion == Motion::kStatic) {
      return invalid(
          fmt::format("mesh {}: a static mesh keeps the transform it was created with", mesh),
          mesh);
    }
    const auto values = as_span(t.transform());
    if (values.size() != 12) {
      return invalid(fmt::format("mesh {}: transform has {} floats, not 12", mesh, values.size()),
                     mesh);
    }
    // The element is the transform's entry, as CreateScene reports it (the engine's check).
    if (const int64_t bad = first_non_finite(values); bad >= 0) {
      return invalid(fmt::format("mesh {}: transform element {} is not finite", mesh, bad), bad);
    }
    // The engine would refuse it only while applying the update, after the entries before it.
    if (rules[mesh].placed && flattening_transform(values)) {
      return invalid(fmt::format("mesh {}: its transform is singular (it flattens the mesh onto "
                                 "a plane); a rigid or instanced mesh is traced in its own "
                                 "space, which needs an invertible transform (or one that "
                                 "collapses the mesh to a point or line)",
                                 mesh),
                     mesh);
    }
    return std::nullopt;
  };
  if (auto failure = check_entries(m.positions(), "positions", meshes, positions)) return failure;
  return check_entries(m.transforms(), "transforms", meshes, transforms);
}

std::optional<Failure> check_ray_count(const wire::TraceRays& m, const ServiceLimits& limits) {
  const uint64_t floats = m.rays() ? m.rays()->size() : 0;
  if (floats % wire::kFloatsPerRay != 0) {
    return invalid(
        fmt::format("{} ray floats is not a multiple of {}", floats, wire::kFloatsPerRay),
        int64_t(floats / wire::kFloatsPerRay));
  }
  if (floats / wire::kFloatsPerRay > limits.max_rays_per_batch) {
    return Failure{ErrorCode::LimitExceeded,
                   fmt::format("{} rays exceed the limit of {} per batch",
                               floats / wire::kFloatsPerRay, limits.max_rays_per_batch),
                   int64_t(limits.max_rays_per_batch)};
  }
  return std::nullopt;
}

namespace {

// Whether a ray is acceptable, branch-free on the float bits so that the
// loop over a million rays vectorizes: origin and direction finite (exponent
// not all ones), tmin and tmax not NaN (+-inf allowed).
inline uint32_t ray_ok(const uint32_t* b) {
  constexpr uint32_t kExp = 0x7F800000u;
  const uint32_t inf_or_nan = ((b[0] & kExp) == kExp) | ((b[1] & kExp) == kExp) |
                              ((b[2] & kExp) == kExp) | ((b[4] & kExp) == kExp) |
                              ((b[5] & kExp) == kExp) | ((b[6] & kExp) == kExp);
  const uint32_t nan = ((b[3] & 0x7FFFFFFFu) > kExp) | ((b[7] & 0x7FFFFFFFu) > kExp);
  return 1u ^ (inf_or_nan | nan);
}

}  // namespace

std::optional<Failure> check_rays(std::span<const Ray> rays) {
  // Ray is 8 floats (envelope.hpp); read as their bit patterns.
  const auto* bits = reinterpret_cast<const uint32_t*>(rays.data());
  constexpr size_t kBlock = 1024;
  for (size_t first = 0; first < rays.size(); first += kBlock) {
    const size_t last = std::min(rays.size(), first + kBlock);
    uint32_t ok = 1;
    for (size_t i = first; i < last; ++i) ok &= ray_ok(bits + 8 * i);
    if (ok) continue;
    for (size_t i = first; i < last; ++i) {
      if (!ray_ok(bits + 8 * i)) {
        return invalid(
            fmt::format("ray {} has a NaN or Inf origin or direction, or a NaN tmin/tmax", i),
            int64_t(i));
      }
    }
  }
  return std::nullopt;
}

}  // namespace pathkd::server
