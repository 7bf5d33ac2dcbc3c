// Seeded scene and ray generators; see scenes.hpp.
#include "scenes.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <map>

namespace pathkd::test {

namespace {

double uniform(Rng& rng, double lo = 0.0, double hi = 1.0) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

V3 random_unit(Rng& rng) {
  for (;;) {
    V3 v{uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -1, 1)};
    const double l = length(v);
    if (l > 1e-3 && l <= 1.0) return (1.0 / l) * v;
  }
}

uint32_t push_vertex(MeshData& m, V3 p) {
  const uint32_t index = uint32_t(m.positions.size() / 3);
  m.positions.push_back(float(p.x));
  m.positions.push_back(float(p.y));
  m.positions.push_back(float(p.z));
  return index;
}

void push_triangle(MeshData& m, V3 a, V3 b, V3 c) {
  const uint32_t ia = push_vertex(m, a), ib = push_vertex(m, b), ic = push_vertex(m, c);
  m.indices.insert(m.indices.end(), {ia, ib, ic});
}

/// A uniformly random point on a random triangle of the scene.
V3 random_surface_point(Rng& rng, const OracleScene& s) {
  const Tri& t = s.tris[std::uniform_int_distribution<size_t>(0, s.tris.size() - 1)(rng)];
  double r1 = std::sqrt(uniform(rng)), r2 = uniform(rng);
  return (1 - r1) * t[0] + (r1 * (1 - r2)) * t[1] + (r1 * r2) * t[2];
}

Ray make_ray(V3 o, V3 d, float tmin = 0.0f, float tmax = INFINITY) {
  Ray r;
  for (int a = 0; a < 3; ++a) {
    r.org[a] = float(o[a]);
    r.dir[a] = float(d[a]);
  }
  r.tmin = tmin;
  r.tmax = tmax;
  return r;
}

V3 point_in(Rng& rng, const Box& b) {
  return {uniform(rng, b.lo.x, b.hi.x), uniform(rng, b.lo.y, b.hi.y), uniform(rng, b.lo.z, b.hi.z)};
}

}  // namespace

uint32_t TestScene::triangles() const {
  uint64_t n = 0;
  for (const MeshData& m : meshes) n += m.indices.size() / 3;
  return uint32_t(n);
}

TestScene random_soup(uint64_t seed, uint32_t triangles, const SoupConfig& config) {
  Rng rng(seed);
  TestScene s{"soup(seed=" + std::to_string(seed) + ", n=" + std::to_string(triangles) + ")", {{}}};
  MeshData& m = s.meshes[0];
  const double lmin = std::log(config.min_size), lmax = std::log(config.max_size);
  for (uint32_t k = 0; k < triangles; ++k) {
    const V3 c{uniform(rng, 0, config.extent), uniform(rng, 0, config.extent),
               uniform(rng, 0, config.extent)};
    const double size = config.extent * std::exp(uniform(rng, lmin, lmax));
    V3 v[3];
    for (V3& p : v) {
      const double r = size * uniform(rng, 0.3, 1.0);  // drawn before the direction: one order
      p = c + r * random_unit(rng);                    // on every compiler
    }
    if (config.shared_vertices && k > 0 && uniform(rng) < 0.5) {
      // Reuse an edge of the previous triangle: a connected strip, shared indices.
      const size_t base = m.indices.size() - 3;
      const uint32_t i0 = m.indices[base], i1 = m.indices[base + 2];
      const uint32_t i2 = push_vertex(m, v[2]);
      m.indices.insert(m.indices.end(), {i1, i0, i2});
    } else {
      push_triangle(m, v[0], v[1], v[2]);
    }
  }
  return s;
}

TestScene empty_scene() { return {"empty (no meshes)", {}}; }

TestScene empty_mesh_scene() { return {"empty mesh", {MeshData{}}}; }

TestScene one_triangle() {
  TestScene s{"one triangle", {{}}};
  push_triangle(s.meshes[0], {0.1, 0.2, 0.3}, {0.9, 0.25, 0.35}, {0.4, 0.85, 0.6});
  return s;
}

TestScene copies_of_one_triangle(uint32_t copies) {
  TestScene s{"copies of one triangle x" + std::to_string(copies), {{}}};
  for (uint32_t k = 0; k < copies; ++k) {
    push_triangle(s.meshes[0], {0.1, 0.2, 0.3}, {0.9, 0.25, 0.35}, {0.4, 0.85, 0.6});
  }
  return s;
}

TestScene one_finest_cell(uint64_t seed, uint32_t count) {
  Rng rng(seed);
  TestScene s{"one finest cell(seed=" + std::to_string(seed) + ")", {{}}};
  MeshData& m = s.meshes[0];
  // A centre in the middle of a level-21 cell of [0, 1]: (2k + 1) / 2^22 is exact in float.
  const double c = (2.0 * 629145 + 1) / double(1 << 22);
  const V3 centre{c, c, c};
  for (uint32_t k = 0; k < count; ++k) {
    // a + b + (-(a + b)) around the centre: the centroid is the centre up to float rounding,
    // while sizes and orientations vary (triangles cross each other).
    const double la = uniform(rng, 0.001, 0.2);
    const V3 a = la * random_unit(rng);
    const double lb = uniform(rng, 0.001, 0.2);
    const V3 b = lb * random_unit(rng);
    push_triangle(m, centre + a, centre + b, centre - (a + b));
  }
  // Two small triangles at the corners of [0, 1]^3 stretch the grid.
  push_triangle(m, {0, 0, 0}, {0.01, 0, 0}, {0, 0.01, 0.01});
  push_triangle(m, {1, 1, 1}, {0.99, 1, 1}, {1, 0.99, 0.99});
  return s;
}

namespace {

/// Adds a closed box whose faces are n x n grids of quads sharing lattice vertices.
void add_closed_box(MeshData& m, uint32_t n, V3 lo, V3 hi) {
  std::map<std::array<uint32_t, 3>, uint32_t> index_of;
  auto vertex = [&](std::array<uint32_t, 3> ijk) {
    auto it = index_of.find(ijk);
    if (it != index_of.end()) return it->second;
    V3 p;
    for (int a = 0; a < 3; ++a) {
      // Endpoints exactly lo and hi; interior lattice points interpolated.
      p[a] = ijk[a] == 0 ? lo[a] : ijk[a] == n ? hi[a] : lo[a] + (hi[a] - lo[a]) * ijk[a] / n;
    }
    const uint32_t i = push_vertex(m, p);
    index_of.emplace(ijk, i);
    return i;
  };
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    for (uint32_t side = 0; side < 2; ++side) {
      for (uint32_t i = 0; i < n; ++i) {
        for (uint32_t j = 0; j < n; ++j) {
          auto at = [&](uint32_t di, uint32_t dj) {
            std::array<uint32_t, 3> ijk{};
            ijk[axis] = side * n;
            ijk[u] = i + di;
            ijk[v] = j + dj;
            return vertex(ijk);
          };
          const uint32_t q00 = at(0, 0), q10 = at(1, 0), q11 = at(1, 1), q01 = at(0, 1);
          if (side == 1) {
            m.indices.insert(m.indices.end(), {q00, q10, q11, q00, q11, q01});
          } else {
            m.indices.insert(m.indices.end(), {q00, q11, q10, q00, q01, q11});
          }
        }
      }
    }
  }
}

}  // namespace

TestScene box_grid(uint32_t n) {
  TestScene s{"box grid " + std::to_string(n) + "^3", {{}}};
  for (uint32_t i = 0; i < n; ++i) {
    for (uint32_t j = 0; j < n; ++j) {
      for (uint32_t k = 0; k < n; ++k) {
        const bool corner =
            (i == 0 && j == 0 && k == 0) || (i == n - 1 && j == n - 1 && k == n - 1);
        if (!corner && (i + 2 * j + 4 * k) % 3 == 1) continue;
        add_closed_box(s.meshes[0], 1, {double(i), double(j), double(k)},
                       {double(i + 1), double(j + 1), double(k + 1)});
      }
    }
  }
  return s;
}

void add_plane_quads(TestScene& scene, std::span<const std::pair<uint32_t, float>> planes,
                     const Box& box) {
  if (scene.meshes.empty()) scene.meshes.emplace_back();
  MeshData& m = scene.meshes.back();
  for (const auto& [axis, value] : planes) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    V3 p[4];
    for (int k = 0; k < 4; ++k) {
      p[k][int(axis)] = value;
      p[k][u] = (k == 1 || k == 2) ? box.hi[u] : box.lo[u];
      p[k][v] = (k >= 2) ? box.hi[v] : box.lo[v];
    }
    const uint32_t i0 = push_vertex(m, p[0]), i1 = push_vertex(m, p[1]);
    const uint32_t i2 = push_vertex(m, p[2]), i3 = push_vertex(m, p[3]);
    // Exactly the plane value: push_vertex rounds to float, and value is a float already.
    m.indices.insert(m.indices.end(), {i0, i1, i2, i0, i2, i3});
  }
  scene.name += " + " + std::to_string(planes.size()) + " plane quads";
}

TestScene degenerate_triangles(uint64_t seed, uint32_t count, bool points) {
  Rng rng(seed);
  TestScene s{std::string(points ? "zero-area" : "zero-area (no points)") +
                  " and needles(seed=" + std::to_string(seed) + ")",
              {{}}};
  MeshData& m = s.meshes[0];
  for (uint32_t k = 0; k < count; ++k) {
    const V3 a{uniform(rng), uniform(rng), uniform(rng)};
    const double len = uniform(rng, 0.01, 0.2);
    const V3 b = a + len * random_unit(rng);
    const V3 e = b - a;
    switch (k % 6) {
      case 0:
        push_triangle(m, a, a, b);
        break;  // two equal vertices
      case 1:   // a point
        if (points)
          push_triangle(m, a, a, a);
        else
          push_triangle(m, b, a, b);
        break;
      case 2:
        push_triangle(m, a, a + 0.375 * e, b);
        break;   // collinear
      case 3: {  // needle, width 1e-6 of its length
        V3 w = cross(e, random_unit(rng));
        w = (1e-6 * length(e) / std::max(length(w), 1e-30)) * w;
        push_triangle(m, a, b, a + 0.5 * e + w);
        break;
      }
      case 4: {  // needle, width 1e-3
        V3 w = cross(e, random_unit(rng));
        w = (1e-3 * length(e) / std::max(length(w), 1e-30)) * w;
        push_triangle(m, a, b, a + 0.5 * e + w);
        break;
      }
      default: {
        const double side = uniform(rng, 0.01, 0.2);
        push_triangle(m, a, b, a + side * random_unit(rng));
      } break;
    }
  }
  return s;
}

TestScene teapot_in_stadium(uint64_t seed, uint32_t tiny) {
  Rng rng(seed);
  TestScene s{"teapot in a stadium(seed=" + std::to_string(seed) + ")", {{}, {}}};
  MeshData& stadium = s.meshes[0];
  // One huge triangle through the middle, tilted so that it crosses every axis.
  push_triangle(stadium, {-1000, -1000, -30}, {1000, -1000, 30}, {0, 1000, 0.01});
  // Long sticks through the teapot region along each axis.
  for (int k = 0; k < 12; ++k) {
    const int axis = k % 3, u = (axis + 1) % 3, v = (axis + 2) % 3;
    V3 a, b, c;
    a[axis] = -1000;
    b[axis] = 1000;
    c[axis] = 0;
    a[u] = b[u] = uniform(rng, -1, 1);
    a[v] = b[v] = uniform(rng, -1, 1);
    c[u] = a[u] + 0.01;
    c[v] = a[v] + 0.02;
    push_triangle(stadium, a, b, c);
  }
  TestScene pot = random_soup(seed + 1, tiny, {2.0f, 0.002f, 0.05f});
  for (size_t i = 0; i < pot.meshes[0].positions.size(); ++i) pot.meshes[0].positions[i] -= 1.0f;
  s.meshes[1] = std::move(pot.meshes[0]);
  return s;
}

TestScene long_slivers_over_cluster(uint64_t seed) {
  Rng rng(seed);
  TestScene s{"long slivers over a cluster(seed=" + std::to_string(seed) + ")", {{}}};
  MeshData& m = s.meshes[0];
  for (const TestScene& part : {random_soup(seed + 1, 6000, {0.1f, 0.01f, 0.1f}),
                                random_soup(seed + 2, 2000, {1.0f, 0.002f, 0.02f})}) {
    const MeshData& p = part.meshes[0];
    const uint32_t base = uint32_t(m.positions.size() / 3);
    m.positions.insert(m.positions.end(), p.positions.begin(), p.positions.end());
    for (uint32_t i : p.indices) m.indices.push_back(base + i);
  }
  for (int k = 0; k < 240; ++k) {
    const int axis = k % 3, u = (axis + 1) % 3, v = (axis + 2) % 3;
    const bool across = k % 2 == 0;
    V3 a, b, c;
    a[u] = b[u] = across ? uniform(rng) : uniform(rng, 0.0, 0.1);
    a[v] = b[v] = across ? uniform(rng) : uniform(rng, 0.0, 0.1);
    a[axis] = across ? uniform(rng, 0.0, 0.05) : uniform(rng, 0.01, 0.09);
    b[axis] = across ? uniform(rng, 0.95, 1.0) : uniform(rng, 0.15, 0.6);
    const double psi = uniform(rng, 0.0, 6.283185307179586);
    c = a;
    c[u] += 1e-3 * std::cos(psi);
    c[v] += 1e-3 * std::sin(psi);
    push_triangle(m, a, b, c);
  }
  return s;
}

TestScene offset_scene(TestScene scene, float offset) {
  for (MeshData& m : scene.meshes) {
    for (float& p : m.positions) p += offset;
  }
  scene.name += " offset by " + std::to_string(offset);
  return scene;
}

TestScene scaled_scene(TestScene scene, float scale) {
  for (MeshData& m : scene.meshes) {
    for (float& p : m.positions) p *= scale;
  }
  scene.name += " scaled by " + std::to_string(scale);
  return scene;
}

Transform rotation_z(double angle, double scale, V3 t) {
  const float c = float(scale * std::cos(angle)), s = float(scale * std::sin(angle));
  return {c, -s, 0, float(t.x), s, c, 0, float(t.y), 0, 0, float(scale), float(t.z)};
}

TestScene icosphere(uint32_t subdivisions, float radius, V3 centre) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<V3> v = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                       {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<uint32_t, 3>> f = {
      {0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
      {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
      {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (V3& p : v) p = (1.0 / length(p)) * p;
  for (uint32_t s = 0; s < subdivisions; ++s) {
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
    auto midpoint = [&](uint32_t a, uint32_t b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      V3 p = 0.5 * (v[a] + v[b]);
      v.push_back((1.0 / length(p)) * p);
      mid.emplace(key, uint32_t(v.size() - 1));
      return uint32_t(v.size() - 1);
    };
    std::vector<std::array<uint32_t, 3>> g;
    for (auto [a, b, c] : f) {
      const uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      g.push_back({a, ab, ca});
      g.push_back({b, bc, ab});
      g.push_back({c, ca, bc});
      g.push_back({ab, bc, ca});
    }
    f = std::move(g);
  }
  TestScene s{"icosphere(" + std::to_string(subdivisions) + ")", {{}}};
  MeshData& m = s.meshes[0];
  for (const V3& p : v) push_vertex(m, centre + double(radius) * p);
  for (auto [a, b, c] : f) m.indices.insert(m.indices.end(), {a, b, c});
  return s;
}

TestScene closed_box(uint32_t n, V3 lo, V3 hi) {
  TestScene s{"closed box " + std::to_string(n) + "x" + std::to_string(n), {{}}};
  add_closed_box(s.meshes[0], n, lo, hi);
  return s;
}

Box scene_bounds(const TestScene& scene) { return make_oracle_scene(scene.meshes).bounds; }

const char* ray_kind_name(RayKind kind) {
  // In RayKind's order.
  static constexpr const char* kNames[] = {"random",        "aimed",  "inside",
                                           "axis-parallel", "window", "unnormalized"};
  static_assert(std::size(kNames) == size_t(RayKind::kUnnormalized) + 1);
  const auto i = size_t(kind);
  return i < std::size(kNames) ? kNames[i] : "?";
}

std::vector<Ray> make_rays(RayKind kind, uint64_t seed, size_t count, const TestScene& scene) {
  Rng rng(seed);
  const OracleScene os = make_oracle_scene(scene.meshes);
  Box box = os.bounds;
  if (box.empty()) box = {{0, 0, 0}, {1, 1, 1}};
  double diag = box.diagonal();
  if (diag == 0) diag = 1;
  const V3 centre = 0.5 * (box.lo + box.hi);
  const bool can_aim = !os.tris.empty();
  std::vector<Ray> rays;
  rays.reserve(count);
  auto outside_origin = [&] {
    const double r = diag * uniform(rng, 0.75, 2.0);
    return centre + r * random_unit(rng);
  };
  for (size_t i = 0; i < count; ++i) {
    switch (kind) {
      case RayKind::kRandom: {
        Box big = box;
        for (int a = 0; a < 3; ++a) {
          const double w = std::max(box.hi[a] - box.lo[a], 0.1 * diag);
          big.lo[a] -= 0.5 * w;
          big.hi[a] += 0.5 * w;
        }
        const V3 o = point_in(rng, big);
        rays.push_back(make_ray(o, random_unit(rng)));
        break;
      }
      case RayKind::kAimed:
      case RayKind::kUnnormalized: {
        if (!can_aim) {
          rays.push_back(make_ray(outside_origin(), random_unit(rng)));
          break;
        }
        const V3 o = outside_origin();
        const V3 target = random_surface_point(rng, os);
        V3 d = target - o;
        d = (1.0 / length(d)) * d;
        if (kind == RayKind::kUnnormalized) d = std::pow(10.0, uniform(rng, -3, 3)) * d;
        rays.push_back(make_ray(o, d));
        break;
      }
      case RayKind::kInside: {
        const V3 o = point_in(rng, box);
        rays.push_back(make_ray(o, random_unit(rng)));
      } break;
      case RayKind::kAxisParallel: {
        V3 d = random_unit(rng);
        const int zero = std::uniform_int_distribution<int>(0, 2)(rng);
        const bool two = uniform(rng) < 0.4;
        const double neg0 = -0.0;
        d[zero] = uniform(rng) < 0.5 ? 0.0 : neg0;
        if (two) d[(zero + 1) % 3] = uniform(rng) < 0.5 ? 0.0 : neg0;
        if (length(d) == 0) d[(zero + 2) % 3] = 1;
        d = (1.0 / length(d)) * d;
        // Keep the signed zeros: scaling -0 by a positive number keeps it -0.
        V3 o;
        if (can_aim && uniform(rng) < 0.7) {
          const V3 target = random_surface_point(rng, os);
          o = target - (diag * uniform(rng, 0.05, 1.0)) * d;
          // The origin's zero-direction coordinates equal the target's, so the ray passes it.
        } else {
          o = point_in(rng, box);
        }
        rays.push_back(make_ray(o, d));
        break;
      }
      case RayKind::kWindow: {
        V3 o = outside_origin(), target = centre;
        if (can_aim) target = random_surface_point(rng, os);
        V3 d = target - o;
        const double l = length(d);
        d = (1.0 / l) * d;
        const int w = int(i % 8);
        float tmin = 0, tmax = INFINITY;
        if (w == 6) {
          // Behind the origin: start past the target looking away; the window is at negative t.
          o = target + l * d;
          rays.push_back(
              make_ray(o, d, float(-2 * l), uniform(rng) < 0.5 ? 0.0f : float(-0.5 * l)));
          break;
        }
        switch (w) {
          case 0:
            tmin = 0;
            tmax = float(0.5 * l);
            break;  // ends before the target
          case 1:
            tmin = float(0.9 * l);
            tmax = float(1.1 * l);
            break;  // contains it
          case 2:
            tmin = float(1.5 * l);
            tmax = INFINITY;
            break;  // starts after it
          case 3:
            tmin = float(0.999 * l);
            tmax = float(1.001 * l);
            break;
          case 4:
            tmin = float(uniform(rng, 0, 2) * l);
            tmax = tmin + float(uniform(rng, 0, 1) * l);
            break;
          case 5:
            tmin = float(l);
            tmax = float(l);
            break;  // a single point
          default:
            tmin = float(1.1 * l);
            tmax = float(0.9 * l);
            break;  // inverted: misses
        }
        rays.push_back(make_ray(o, d, tmin, tmax));
        break;
      }
    }
  }
  return rays;
}

std::vector<Ray> rays_on_planes(uint64_t seed, size_t count,
                                std::span<const std::pair<uint32_t, float>> planes,
                                const Box& box) {
  Rng rng(seed);
  std::vector<Ray> rays;
  if (planes.empty()) return rays;
  for (size_t i = 0; i < count; ++i) {
    const auto& [axis, value] = planes[i % planes.size()];
    const V3 o = point_in(rng, box);
    Ray r = make_ray(o, random_unit(rng));
    r.org[axis] = value;
    if (i % 2 == 0) r.dir[axis] = (i % 4 == 0) ? 0.0f : -0.0f;
    if (r.dir[0] == 0 && r.dir[1] == 0 && r.dir[2] == 0) r.dir[(axis + 1) % 3] = 1;
    rays.push_back(r);
  }
  return rays;
}

std::vector<Ray> mixed_rays(uint64_t seed, size_t per_kind, const TestScene& scene) {
  std::vector<Ray> all;
  const RayKind kinds[] = {RayKind::kRandom,       RayKind::kAimed,  RayKind::kInside,
                           RayKind::kAxisParallel, RayKind::kWindow, RayKind::kUnnormalized};
  for (RayKind k : kinds) {
    std::vector<Ray> r = make_rays(k, seed * 16 + uint64_t(k), per_kind, scene);
    all.insert(all.end(), r.begin(), r.end());
  }
  return all;
}

TestScene soup_with_far_corners() {
  TestScene s = random_soup(91, 2000, {1.0f, 0.01f, 0.1f});
  s.name += " with 8 triangles at +-4";
  MeshData& m = s.meshes[0];
  for (int corner = 0; corner < 8; ++corner) {
    V3 p;
    for (int a = 0; a < 3; ++a) p[a] = 0.5 + (((corner >> a) & 1) ? 4.0 : -4.0);
    V3 q = p, r = p;
    q[0] += 0.05;
    r[1] += 0.05;
    push_triangle(m, p, q, r);
  }
  return s;
}

TestScene soup_with_dense_cluster() {
  TestScene s = random_soup(81, 1000);
  const TestScene cluster = random_soup(82, 12000, {0.05f, 0.01f, 0.02f});
  s.meshes.insert(s.meshes.end(), cluster.meshes.begin(), cluster.meshes.end());
  s.name += " with a cluster of 12000 in one cell";
  return s;
}

std::vector<Ray> rays_between(uint64_t seed, size_t count, double from_lo, double from_hi,
                              double to_lo, double to_hi) {
  Rng rng(seed);
  std::uniform_real_distribution<double> from(from_lo, from_hi), to(to_lo, to_hi);
  std::vector<Ray> rays;
  for (size_t k = 0; k < count; ++k) {
    Ray ray{};
    for (int a = 0; a < 3; ++a) {
      ray.org[a] = float(from(rng));
      ray.dir[a] = float(to(rng)) - ray.org[a];
    }
    ray.tmin = 0.0f;
    ray.tmax = INFINITY;
    rays.push_back(ray);
  }
  return rays;
}

std::vector<Ray> rays_at_dense_cluster(const TestScene& scene) {
  std::vector<Ray> rays = mixed_rays(81, 100, scene);
  const std::vector<Ray> at = rays_between(83, 400, -0.15, 0.2, 0.0, 0.05);
  rays.insert(rays.end(), at.begin(), at.end());
  return rays;
}

}  // namespace pathkd::test
