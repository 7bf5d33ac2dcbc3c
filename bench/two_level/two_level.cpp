// pathkd-bench-two-level: what a two-level scene saves (the engine's README,
// "Two-level scenes"). Three scenes of the two-level issue's targets, each
// animated for a number of frames and measured three ways in one process:
// pathkd's two-level scene, the same scene flattened into one tree of deforming
// meshes (what pathkd did before), and Embree 3 with instances (a static and a
// rigid mesh each a committed scene of its own, a deforming one rebuilt per
// frame, a top-level scene of instances recommitted per frame). Prints medians,
// asserts nothing; the two-level hits are compared with the flat scene's.
#include <embree3/rtcore.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "pathkd/engine.hpp"
#include "pathkd/mesh_io.hpp"
#include "pathkd/stats.hpp"

namespace {

using pathkd::Hit;
using pathkd::MeshData;
using pathkd::Motion;
using pathkd::Ray;
using pathkd::Transform;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// A mesh scaled to a unit bounding-box diagonal and centred on the origin, so that scenes
/// place meshes of any file by the same numbers.
MeshData load_unit_mesh(const std::string& path) {
  MeshData m = pathkd::load_mesh(path);
  float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (size_t i = 0; i < m.positions.size(); ++i) {
    lo[i % 3] = std::min(lo[i % 3], m.positions[i]);
    hi[i % 3] = std::max(hi[i % 3], m.positions[i]);
  }
  double diag = 0;
  for (int a = 0; a < 3; ++a) diag += double(hi[a] - lo[a]) * (hi[a] - lo[a]);
  const double scale = 1.0 / std::sqrt(diag);
  for (size_t i = 0; i < m.positions.size(); ++i) {
    m.positions[i] = float((m.positions[i] - 0.5 * (lo[i % 3] + hi[i % 3])) * scale);
  }
  return m;
}

Transform place(float scale, float x, float y, float z, float angle = 0.0f) {
  const float c = std::cos(angle) * scale, s = std::sin(angle) * scale;
  return {c, 0, s, x, 0, scale, 0, y, -s, 0, c, z};
}

/// One animated scene: its meshes at frame 0 and what changes each frame.
struct Case {
  std::string name;
  std::vector<MeshData> meshes;
  /// Positions of deforming meshes and transforms of moving ones at frame `f`.
  struct Update {
    std::vector<std::pair<uint32_t, std::vector<float>>> positions;
    std::vector<std::pair<uint32_t, Transform>> transforms;
  };
  std::function<Update(uint32_t frame)> update;
};

/// A wave through a mesh's bind pose (the cost of a rebuild does not depend on how the
/// vertices moved).
std::vector<float> waved(const std::vector<float>& bind, uint32_t frame) {
  std::vector<float> p = bind;
  for (size_t v = 0; v < p.size(); v += 3) {
    p[v] += 0.02f * std::sin(12.0f * p[v + 1] + 0.3f * float(frame));
  }
  return p;
}

/// Every instance replaced by a copy of its geometry, every mesh deforming: one tree.
std::vector<MeshData> flattened(const std::vector<MeshData>& meshes) {
  std::vector<MeshData> flat;
  for (const MeshData& m : meshes) {
    MeshData copy = m;
    if (m.instance_of != pathkd::kNotInstance) {
      copy.positions = meshes[m.instance_of].positions;
      copy.indices = meshes[m.instance_of].indices;
    }
    copy.motion = Motion::kDeforming;
    copy.instance_of = pathkd::kNotInstance;
    flat.push_back(std::move(copy));
  }
  return flat;
}

uint64_t stored_triangles(const std::vector<MeshData>& meshes) {
  uint64_t n = 0;
  for (const MeshData& m : meshes) n += m.indices.size() / 3;
  return n;
}

/// Pinhole camera rays over the box [-extent, extent]^2 seen from +z.
std::vector<Ray> camera_rays(uint32_t width, float extent, float distance) {
  std::vector<Ray> rays;
  for (uint32_t y = 0; y < width; ++y) {
    for (uint32_t x = 0; x < width; ++x) {
      const float px = (2.0f * (x + 0.5f) / width - 1.0f) * extent;
      const float py = (2.0f * (y + 0.5f) / width - 1.0f) * extent;
      Ray r{{0.0f, 0.3f, distance}, 0.0f, {px, py - 0.3f, -distance}, INFINITY};
      const float n = std::sqrt(r.dir[0] * r.dir[0] + r.dir[1] * r.dir[1] + r.dir[2] * r.dir[2]);
      for (float& d : r.dir) d /= n;
      rays.push_back(r);
    }
  }
  return rays;
}

/// Embree's two-level scene: a committed scene per geometry, instances of them in a top scene.
class EmbreeTwoLevel {
 public:
  EmbreeTwoLevel(RTCDevice device, const std::vector<MeshData>& meshes) : device_(device) {
    top_ = rtcNewScene(device);
    rtcSetSceneFlags(top_, RTC_SCENE_FLAG_DYNAMIC);
    rtcSetSceneBuildQuality(top_, RTC_BUILD_QUALITY_LOW);
    for (uint32_t m = 0; m < meshes.size(); ++m) {
      const MeshData& mesh = meshes[m];
      Part part;
      if (mesh.instance_of == pathkd::kNotInstance) {
        part.vertices.assign(mesh.positions.begin(), mesh.positions.end());
        part.vertices.push_back(0.0f);  // Embree reads vertices with 16-byte loads
        part.scene = rtcNewScene(device);
        const bool deforming = mesh.motion == Motion::kDeforming;
        const RTCBuildQuality q = deforming ? RTC_BUILD_QUALITY_LOW : RTC_BUILD_QUALITY_MEDIUM;
        rtcSetSceneFlags(part.scene, deforming ? RTC_SCENE_FLAG_DYNAMIC : RTC_SCENE_FLAG_NONE);
        rtcSetSceneBuildQuality(part.scene, q);
        part.triangles = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
        rtcSetGeometryBuildQuality(part.triangles, q);
        rtcSetSharedGeometryBuffer(part.triangles, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                   part.vertices.data(), 0, 12, mesh.positions.size() / 3);
        rtcSetSharedGeometryBuffer(part.triangles, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                   mesh.indices.data(), 0, 12, mesh.indices.size() / 3);
        rtcCommitGeometry(part.triangles);
        rtcAttachGeometryByID(part.scene, part.triangles, 0);
        rtcCommitScene(part.scene);
      }
      const uint32_t geometry =
          mesh.instance_of == pathkd::kNotInstance ? m : uint32_t(mesh.instance_of);
      part.instance = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_INSTANCE);
      parts_.push_back(std::move(part));
      rtcSetGeometryInstancedScene(parts_[m].instance, parts_[geometry].scene);
      set_transform(m, mesh.transform);
      rtcAttachGeometryByID(top_, parts_[m].instance, m);
    }
    rtcCommitScene(top_);
    check();
  }
  ~EmbreeTwoLevel() {
    for (Part& p : parts_) {
      rtcReleaseGeometry(p.instance);
      if (p.triangles) rtcReleaseGeometry(p.triangles);
      if (p.scene) rtcReleaseScene(p.scene);
    }
    rtcReleaseScene(top_);
  }
  void set_positions(uint32_t mesh, const std::vector<float>& p) {
    Part& part = parts_[mesh];
    std::memcpy(part.vertices.data(), p.data(), p.size() * 4);
    rtcUpdateGeometryBuffer(part.triangles, RTC_BUFFER_TYPE_VERTEX, 0);
    rtcCommitGeometry(part.triangles);
    rtcCommitScene(part.scene);
    for (Part& other : parts_) rtcCommitGeometry(other.instance);  // the bottom changed
  }
  void set_transform(uint32_t mesh, const Transform& t) {
    rtcSetGeometryTransform(parts_[mesh].instance, 0, RTC_FORMAT_FLOAT3X4_ROW_MAJOR, t.data());
    rtcCommitGeometry(parts_[mesh].instance);
  }
  void commit() {
    rtcCommitScene(top_);
    check();
  }
  /// Closest hits on 2 threads with rtcIntersect1.
  void trace(const std::vector<Ray>& rays, std::vector<Hit>& hits) const {
    hits.resize(rays.size());
    auto work = [&](size_t begin, size_t end) {
      RTCIntersectContext context;
      rtcInitIntersectContext(&context);
      for (size_t i = begin; i < end; ++i) {
        RTCRayHit rh{};
        const Ray& r = rays[i];
        rh.ray.org_x = r.org[0];
        rh.ray.org_y = r.org[1];
        rh.ray.org_z = r.org[2];
        rh.ray.dir_x = r.dir[0];
        rh.ray.dir_y = r.dir[1];
        rh.ray.dir_z = r.dir[2];
        rh.ray.tnear = r.tmin;
        rh.ray.tfar = r.tmax;
        rh.ray.mask = 0xFFFFFFFFu;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(top_, &context, &rh);
        Hit& h = hits[i];
        const bool hit = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
        h.t = hit ? rh.ray.tfar : INFINITY;
        h.prim = hit ? rh.hit.primID : pathkd::kInvalidId;
        h.mesh = hit ? rh.hit.instID[0] : pathkd::kInvalidId;
        h.u = rh.hit.u;
        h.v = rh.hit.v;
      }
    };
    const size_t half = rays.size() / 2;
    std::thread other(work, half, rays.size());
    work(0, half);
    other.join();
  }

 private:
  struct Part {
    std::vector<float> vertices;
    RTCScene scene = nullptr;
    RTCGeometry triangles = nullptr;
    RTCGeometry instance = nullptr;
  };
  void check() const {
    if (rtcGetDeviceError(device_) != RTC_ERROR_NONE) throw std::runtime_error("Embree error");
  }
  RTCDevice device_;
  RTCScene top_;
  std::vector<Part> parts_;
};

/// Medians of one system over a case's frames.
struct Figures {
  std::string system;
  double frame_ms = NAN;    ///< updates plus build (commit), median
  double trace_ms = NAN;    ///< the camera batch, closest hit, median
  double rebuilt = NAN;     ///< triangles rebuilt per frame, median (pathkd)
  uint64_t tree_bytes = 0;  ///< pathkd: the last frame's
  std::string note;
};

template <typename Apply, typename Build, typename Trace>
Figures measure(const std::string& system, const Case& c, uint32_t frames, bool trace_each_frame,
                Apply apply, Build build, Trace trace) {
  std::vector<double> frame_ms, trace_ms, rebuilt;
  Figures out;
  out.system = system;
  for (uint32_t f = 1; f <= frames; ++f) {
    const Case::Update u = c.update(f);
    const auto t0 = Clock::now();
    apply(u);
    const double built = build(&out);
    frame_ms.push_back(ms_since(t0));
    rebuilt.push_back(built);
    // Without traces between builds, every system's build finds the caches as its own last
    // build left them (a trace through the whole scene evicts the next build's data).
    if (!trace_each_frame && f < frames) continue;
    const auto t1 = Clock::now();
    trace();
    trace_ms.push_back(ms_since(t1));
  }
  out.frame_ms = pathkd::median(frame_ms);
  out.trace_ms = pathkd::median(trace_ms);
  out.rebuilt = pathkd::median(rebuilt);
  return out;
}

/// Rays whose closest hits differ between two systems (another triangle, or t further
/// apart than 1e-5 of the scene).
size_t differing(const std::vector<Hit>& a, const std::vector<Hit>& b) {
  size_t n = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const bool ha = a[i].prim != pathkd::kInvalidId, hb = b[i].prim != pathkd::kInvalidId;
    if (ha != hb || (ha && (a[i].mesh != b[i].mesh || a[i].prim != b[i].prim) &&
                     std::fabs(a[i].t - b[i].t) > 1e-5f)) {
      ++n;
    }
  }
  return n;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "pathkd-bench-two-level: frame and trace times of two-level scenes (static, rigid, "
      "deforming meshes and instances) against the same scenes flattened into one tree and "
      "against Embree 3 with instances, in one run"};
  std::string data = PATHKD_BENCH_SHARED_DATA;
  uint32_t frames = 30, width = 256, instances = 1000, props = 100;
  std::string json_path, structure = "kd";
  bool trace_each_frame = true;
  app.add_option("--data", data, "folder of the shared meshes (../shared/data)")
      ->capture_default_str();
  app.add_option("--frames", frames, "animated frames per scene and system")
      ->capture_default_str()
      ->check(CLI::Range(1u, 100000u));
  app.add_option("--width", width, "camera rays per side (width^2 rays a frame)")
      ->capture_default_str()
      ->check(CLI::Range(1u, 4096u));
  app.add_option("--instances", instances, "bunny instances of the third scene")
      ->capture_default_str()
      ->check(CLI::Range(1u, pathkd::kMaxInstances));
  app.add_option("--props", props, "distinct rigid meshes of the fourth scene")
      ->capture_default_str()
      ->check(CLI::Range(1u, 1000u));
  app.add_option("--structure", structure, "what pathkd builds: kd or bvh")
      ->capture_default_str()
      ->check(CLI::IsMember({"kd", "bvh"}));
  app.add_flag("!--no-trace-between", trace_each_frame,
               "trace only after the last frame, not between builds (frame times then do not "
               "include the caches a whole-scene trace leaves to the next build; trace ms is of "
               "one batch)");
  app.add_option("--json", json_path, "also write the figures as JSON here");
  CLI11_PARSE(app, argc, argv);

  const std::string dragon_path = data + "/static/stanford-dragon/dragon_vrip_binary_le.ply";
  const std::string bunny_path = data + "/static/stanford-bunny/stanford-bunny.obj";
  const std::string brainstem_path = data + "/animated/BrainStem/BrainStem.glb";
  std::vector<Case> cases;
  try {
    std::fprintf(stderr, "loading the dragon, the bunny and BrainStem from %s\n", data.c_str());
    MeshData dragon = load_unit_mesh(dragon_path);
    MeshData bunny = load_unit_mesh(bunny_path);
    MeshData brainstem = load_unit_mesh(brainstem_path);
    dragon.transform = place(2.0f, 0.0f, 0.0f, 0.0f);
    {
      Case c{"static dragon + deforming BrainStem", {dragon, brainstem}, {}};
      c.meshes[0].motion = Motion::kStatic;
      c.meshes[1].transform = place(1.0f, 1.2f, 0.0f, 0.3f);
      const std::vector<float> bind = brainstem.positions;
      c.update = [bind](uint32_t f) {
        Case::Update u;
        u.positions.emplace_back(1, waved(bind, f));
        return u;
      };
      cases.push_back(std::move(c));
    }
    {
      Case c{"static dragon + rigid bunny", {dragon, bunny}, {}};
      c.meshes[0].motion = Motion::kStatic;
      c.meshes[1].motion = Motion::kRigid;
      c.update = [](uint32_t f) {
        Case::Update u;
        u.transforms.emplace_back(1, place(0.8f, 1.2f, 0.0f, 0.3f, 0.05f * float(f)));
        return u;
      };
      cases.push_back(std::move(c));
    }
    {
      Case c{std::to_string(instances) + " rigid bunnies", {bunny}, {}};
      c.meshes[0].motion = Motion::kRigid;
      const uint32_t side = uint32_t(std::ceil(std::sqrt(double(instances))));
      auto where = [side](uint32_t i, uint32_t f) {
        const float s = 2.4f / float(side);
        return place(s, -1.2f + s * (0.5f + float(i % side)), -1.2f + s * (0.5f + float(i / side)),
                     0.0f, 0.1f * float(f) + 0.37f * float(i));
      };
      c.meshes[0].transform = where(0, 0);
      for (uint32_t i = 1; i < instances; ++i) {
        MeshData inst;
        inst.instance_of = 0;
        inst.motion = Motion::kRigid;
        inst.transform = where(i, 0);
        c.meshes.push_back(inst);
      }
      c.update = [instances, where](uint32_t f) {
        Case::Update u;
        for (uint32_t i = 0; i < instances; ++i) u.transforms.emplace_back(i, where(i, f));
        return u;
      };
      cases.push_back(std::move(c));
    }
    {
      // Many distinct rigid meshes (not instances): each is a bottom level of its own, and a
      // trace runs one top-level pass per bottom level.
      Case c{std::to_string(props) + " distinct rigid props (bunny pieces)", {}, {}};
      const uint32_t side = uint32_t(std::ceil(std::sqrt(double(props))));
      const uint32_t piece = uint32_t(bunny.indices.size() / 3) / props;
      auto where = [side](uint32_t i, uint32_t f) {
        const float s = 4.0f / float(side);
        return place(s, -1.2f + 0.6f * s * float(i % side), -1.2f + 0.6f * s * float(i / side),
                     0.0f, 0.1f * float(f) + 0.37f * float(i));
      };
      for (uint32_t i = 0; i < props; ++i) {
        // A run of the bunny's triangles with only the vertices they use.
        MeshData m;
        std::vector<int64_t> remap(bunny.positions.size() / 3, -1);
        for (size_t k = size_t(3) * piece * i; k < size_t(3) * piece * (i + 1); ++k) {
          const uint32_t v = bunny.indices[k];
          if (remap[v] < 0) {
            remap[v] = int64_t(m.positions.size() / 3);
            m.positions.insert(m.positions.end(), bunny.positions.begin() + 3 * v,
                               bunny.positions.begin() + 3 * v + 3);
          }
          m.indices.push_back(uint32_t(remap[v]));
        }
        m.motion = Motion::kRigid;
        m.transform = where(i, 0);
        c.meshes.push_back(std::move(m));
      }
      c.update = [props, where](uint32_t f) {
        Case::Update u;
        for (uint32_t i = 0; i < props; ++i) u.transforms.emplace_back(i, where(i, f));
        return u;
      };
      cases.push_back(std::move(c));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pathkd-bench-two-level: %s\n(the shared meshes are needed: --data)\n",
                 e.what());
    return 2;
  }

  pathkd::Engine engine;
  RTCDevice device = rtcNewDevice("threads=2");
  if (!device) {
    std::fprintf(stderr, "pathkd-bench-two-level: rtcNewDevice failed\n");
    return 1;
  }
  pathkd::BuildConfig config;
  config.structure = structure == "bvh" ? pathkd::Structure::kBvh : pathkd::Structure::kKd;
  const std::vector<Ray> rays = camera_rays(width, 1.6f, 4.0f);
  nlohmann::json report = nlohmann::json::array();
  std::printf(
      "%u frames per system, %zu camera rays a frame (closest hit), pathkd builds %s, "
      "medians\n\n",
      frames, rays.size(), structure.c_str());
  std::printf("| scene | system | frame ms | trace ms | rebuilt triangles | tree MB | note |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (const Case& c : cases) {
    std::fprintf(stderr, "%s: %zu meshes, %llu stored triangles\n", c.name.c_str(), c.meshes.size(),
                 (unsigned long long)stored_triangles(c.meshes));
    std::vector<Figures> rows;
    std::vector<Hit> two_level_hits, flat_hits, embree_hits;
    auto apply_to = [](pathkd::Scene& s) {
      return [&s](const Case::Update& u) {
        for (const auto& [m, p] : u.positions) s.set_positions(m, p);
        for (const auto& [m, t] : u.transforms) s.set_transform(m, t);
      };
    };
    for (bool flat : {false, true}) {
      const std::vector<MeshData> meshes = flat ? flattened(c.meshes) : c.meshes;
      const std::string system =
          flat ? "pathkd flat (one " + structure + " tree)" : "pathkd two-level";
      if (stored_triangles(meshes) > pathkd::kMaxTriangles) {
        Figures f;
        f.system = system;
        f.note = std::to_string(stored_triangles(meshes)) + " triangles exceed a scene's limit";
        rows.push_back(f);
        continue;
      }
      pathkd::Scene scene(engine, meshes, config);
      std::shared_ptr<const pathkd::Frame> frame = scene.build();
      std::vector<Hit>& hits = flat ? flat_hits : two_level_hits;
      rows.push_back(measure(
          system, c, frames, trace_each_frame, apply_to(scene),
          [&](Figures* out) {
            frame = scene.build();
            out->tree_bytes = frame->stats().tree_bytes;
            return double(frame->stats().rebuilt_triangles);
          },
          [&] { hits = frame->trace(rays, pathkd::TraceMode::kClosest); }));
    }
    // What the two-level frame cannot avoid: the deforming meshes' own rebuild, alone.
    std::vector<MeshData> alone;
    std::vector<int32_t> alone_index(c.meshes.size(), -1);
    for (uint32_t m = 0; m < c.meshes.size(); ++m) {
      if (c.meshes[m].motion != Motion::kDeforming || c.meshes[m].instance_of >= 0) continue;
      alone_index[m] = int32_t(alone.size());
      alone.push_back(c.meshes[m]);
    }
    if (!alone.empty()) {
      pathkd::Scene scene(engine, alone, config);
      std::shared_ptr<const pathkd::Frame> frame = scene.build();
      std::vector<Hit> hits;
      rows.push_back(measure(
          "pathkd, the deforming meshes alone", c, frames, trace_each_frame,
          [&](const Case::Update& u) {
            for (const auto& [m, p] : u.positions) scene.set_positions(alone_index[m], p);
            for (const auto& [m, t] : u.transforms) {
              if (alone_index[m] >= 0) scene.set_transform(alone_index[m], t);
            }
          },
          [&](Figures* out) {
            frame = scene.build();
            out->tree_bytes = frame->stats().tree_bytes;
            return double(frame->stats().rebuilt_triangles);
          },
          [&] { hits = frame->trace(rays, pathkd::TraceMode::kClosest); }));
      rows.back().note = "the two-level frame's floor";
    }
    {
      EmbreeTwoLevel embree(device, c.meshes);
      rows.push_back(measure(
          "Embree 3 instances (LOW top, rebuilt deforming)", c, frames, trace_each_frame,
          [&](const Case::Update& u) {
            for (const auto& [m, p] : u.positions) embree.set_positions(m, p);
            for (const auto& [m, t] : u.transforms) embree.set_transform(m, t);
          },
          [&](Figures*) {
            embree.commit();
            return NAN;
          },
          [&] { embree.trace(rays, embree_hits); }));
    }
    if (!flat_hits.empty()) {
      rows[0].note = std::to_string(differing(two_level_hits, flat_hits)) + " of " +
                     std::to_string(rays.size()) + " rays differ from the flat scene";
    }
    rows[0].note += (rows[0].note.empty() ? "" : "; ") +
                    std::to_string(differing(two_level_hits, embree_hits)) + " from Embree";
    if (c.meshes.size() > 1 && c.meshes[1].instance_of == 0) {
      // Instances' memory: the geometry's own BVH against the two-level frame's whole tree.
      MeshData geometry = c.meshes[0];
      geometry.motion = Motion::kDeforming;
      pathkd::BuildConfig bvh = config;
      bvh.structure = pathkd::Structure::kBvh;
      pathkd::Scene one(engine, std::vector<MeshData>{geometry}, bvh);
      const double one_bytes = double(one.build()->stats().tree_bytes);
      const double per_instance = (double(rows[0].tree_bytes) - one_bytes) / double(instances);
      rows[0].note += "; one mesh's BVH " + std::to_string(one_bytes / 1e6).substr(0, 5) +
                      " MB, then " + std::to_string(int(std::lround(per_instance))) +
                      " bytes per instance";
    }
    const double embree_frame = rows.back().frame_ms, embree_trace = rows.back().trace_ms;
    for (const Figures& f : rows) {
      if (std::isnan(f.frame_ms)) {
        std::printf("| %s | %s | - | - | - | - | %s |\n", c.name.c_str(), f.system.c_str(),
                    f.note.c_str());
      } else {
        const std::string rebuilt =
            std::isnan(f.rebuilt) ? "-" : std::to_string(int64_t(f.rebuilt));
        const std::string mb = f.tree_bytes ? std::to_string(f.tree_bytes / 1e6) : "-";
        std::printf("| %s | %s | %.3f (%.2fx Embree) | %.2f (%.2fx Embree) | %s | %.5s | %s |\n",
                    c.name.c_str(), f.system.c_str(), f.frame_ms, f.frame_ms / embree_frame,
                    f.trace_ms, f.trace_ms / embree_trace, rebuilt.c_str(), mb.c_str(),
                    f.note.c_str());
      }
      report.push_back({{"scene", c.name},
                        {"system", f.system},
                        {"frame_ms", f.frame_ms},
                        {"trace_ms", f.trace_ms},
                        {"rebuilt_triangles", f.rebuilt},
                        {"tree_bytes", f.tree_bytes},
                        {"note", f.note}});
    }
    std::fflush(stdout);
  }
  rtcReleaseDevice(device);
  if (!json_path.empty()) {
    std::FILE* out = std::fopen(json_path.c_str(), "w");
    if (!out) {
      std::fprintf(stderr, "pathkd-bench-two-level: cannot write %s\n", json_path.c_str());
      return 1;
    }
    std::fputs(report.dump(2).c_str(), out);
    std::fclose(out);
  }
  return 0;
}
