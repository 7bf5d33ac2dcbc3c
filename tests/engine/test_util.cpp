// Helpers shared by the engine tests; see test_util.hpp.
#include "test_util.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <utility>

#ifdef PATHKD_HAVE_MESHIO
#include "pathkd/mesh_io.hpp"
#else
#include <zlib.h>
#endif

namespace pathkd::test {

Engine& engine() {
  static Engine e;
  return e;
}

Structure test_structure() {
  static const Structure s = [] {
    const char* e = std::getenv("PATHKD_TEST_STRUCTURE");
    return e && std::string(e) == "bvh" ? Structure::kBvh : Structure::kKd;
  }();
  return s;
}

BuildConfig test_config() {
  BuildConfig c;
  c.structure = test_structure();
  return c;
}

namespace {

Built build_as(const TestScene& scene, BuildConfig config, Structure structure) {
  Built b;
  config.structure = structure;
  b.config = config;
  b.scene = std::make_unique<Scene>(engine(), scene.meshes, config);
  keep_sorted_keys(*b.scene, true);  // for check_tree's key and radix-tree checks
  b.frame = b.scene->build();
  return b;
}

template <class T>
void append_bytes(std::string& out, const std::vector<T>& v) {
  const uint64_t size = v.size();
  out.append(reinterpret_cast<const char*>(&size), sizeof size);
  out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

}  // namespace

Built build(const TestScene& scene, const BuildConfig& config) {
  return build_as(scene, config, test_structure());
}

Built build_kd(const TestScene& scene, const BuildConfig& config) {
  return build_as(scene, config, Structure::kKd);
}

HostTree expect_kd_tree_ok(const Frame& frame, const OracleScene& scene,
                           const TreeCheckOptions& options, const std::string& what) {
  HostTree tree = download_tree(frame);
  const TreeReport r = check_tree(tree, frame.stats(), scene, options);
  EXPECT_TRUE(r.ok()) << what << ": " << r.text();
  return tree;
}

TreeReport check_frame(const Frame& frame, const OracleScene& scene,
                       const TreeCheckOptions& options) {
  if (frame.stats().structure == Structure::kBvh) {
    return check_bvh(download_bvh(frame), frame.stats(), scene);
  }
  return check_tree(download_tree(frame), frame.stats(), scene, options);
}

uint32_t longest_run(const std::vector<uint64_t>& sorted_keys, uint32_t shift) {
  uint32_t longest = 0;
  for (size_t i = 0, j = 0; i < sorted_keys.size(); i = j) {
    for (j = i + 1; j < sorted_keys.size() && sorted_keys[j] >> shift == sorted_keys[i] >> shift;
         ++j) {
    }
    longest = std::max(longest, uint32_t(j - i));
  }
  return longest;
}

std::vector<uint32_t> reference_leaf_starts(const std::vector<uint64_t>& sorted_keys,
                                            const std::vector<uint32_t>& sorted_subs,
                                            uint32_t id_bits, uint32_t leaf, Structure structure) {
  const size_t n = sorted_keys.size();
  const auto highest = [](uint64_t x) { return 63 - __builtin_clzll(x); };
  // The runs' first triangles, and the rank of the split between each two: code bits above
  // sub code bits above (BVH) id bits, the highest differing one deciding.
  std::vector<uint32_t> run_start;
  std::vector<int> rank;
  for (size_t i = 0; i < n; ++i) {
    if (i == 0) {
      run_start.push_back(0);
      continue;
    }
    const uint64_t code_a = sorted_keys[i - 1] >> id_bits, code_b = sorted_keys[i] >> id_bits;
    const uint32_t sub_a = sorted_subs[i - 1], sub_b = sorted_subs[i];
    int r;
    if (code_a != code_b) {
      r = 256 + highest(code_a ^ code_b);
    } else if (sub_a != sub_b) {
      r = 128 + highest(sub_a ^ sub_b);
    } else if (structure == Structure::kBvh) {
      r = highest(sorted_keys[i - 1] ^ sorted_keys[i]);
    } else {
      continue;  // the same kd run
    }
    run_start.push_back(uint32_t(i));
    rank.push_back(r);
  }
  const size_t runs = run_start.size();
  run_start.push_back(uint32_t(n));
  std::vector<uint32_t> starts;
  std::vector<std::pair<size_t, size_t>> todo;  // runs [first, end)
  if (runs > 0) todo.push_back({0, runs});
  while (!todo.empty()) {
    const auto [first, end] = todo.back();
    todo.pop_back();
    if (end - first == 1 || run_start[end] - run_start[first] <= leaf) {
      starts.push_back(run_start[first]);
      continue;
    }
    size_t split = first;  // rank[j] is the split between runs j and j + 1
    bool tie = false;
    for (size_t j = first + 1; j + 1 < end; ++j) {
      if (rank[j] == rank[split]) tie = true;
      if (rank[j] > rank[split]) {
        split = j;
        tie = false;
      }
    }
    EXPECT_FALSE(tie) << "two splits of runs " << first << ".." << end << " tie";
    todo.push_back({split + 1, end});
    todo.push_back({first, split + 1});
  }
  starts.push_back(uint32_t(n));
  return starts;
}

std::string frame_bytes(const Frame& frame) {
  std::string out;
  if (frame.stats().structure == Structure::kBvh) {
    const HostBvh b = download_bvh(frame);
    append_bytes(out, b.nodes);
    append_bytes(out, b.leaf_first);
    append_bytes(out, b.sorted_ids);
    append_bytes(out, b.triangles);
    out.append(reinterpret_cast<const char*>(&b.root), sizeof b.root);
    return out;
  }
  const HostTree t = download_tree(frame);
  append_bytes(out, t.nodes);
  append_bytes(out, t.leaf_first);
  append_bytes(out, t.refs);
  append_bytes(out, t.node_list_first);
  append_bytes(out, t.node_lists);
  append_bytes(out, t.sorted_keys);
  append_bytes(out, t.triangles);
  append_bytes(out, t.leaf_boxes);
  append_bytes(out, t.node_boxes);
  out.append(reinterpret_cast<const char*>(&t.root), sizeof t.root);
  return out;
}

Comparison expect_hits_match(const Frame& frame, const Oracle& oracle, std::span<const Ray> rays,
                             TraceMode mode, const std::string& what, double max_excused) {
  std::vector<Hit> hits = frame.trace(rays, mode);
  const Comparison c = oracle.compare(rays, hits, mode);
  const char* mode_name = mode == TraceMode::kClosest ? "closest" : "any";
  std::ostringstream os;
  for (const std::string& r : c.reports) os << "\n  " << r;
  EXPECT_EQ(c.failures, 0u) << what << " [" << mode_name << "]: " << c.summary() << os.str();
  // Excuses are for rare edge-grazing rays: if they are common the test would prove little.
  EXPECT_LE(double(c.excused), max_excused * double(c.rays) + 2)
      << what << " [" << mode_name << "]: too many excused rays, " << c.summary();
  return c;
}

void expect_hits_match_both(const Frame& frame, const Oracle& oracle, std::span<const Ray> rays,
                            const std::string& what, double max_excused) {
  expect_hits_match(frame, oracle, rays, TraceMode::kClosest, what, max_excused);
  expect_hits_match(frame, oracle, rays, TraceMode::kAny, what, max_excused);
}

std::vector<std::pair<uint32_t, float>> expect_tree_ok(const Frame& frame, const OracleScene& scene,
                                                       const TreeCheckOptions& options,
                                                       const std::string& what) {
  if (frame.stats().structure == Structure::kBvh) {
    const HostBvh bvh = download_bvh(frame);
    const TreeReport r = check_bvh(bvh, frame.stats(), scene);
    EXPECT_TRUE(r.ok()) << what << " [bvh]: " << r.text();
    return bvh_planes(bvh);
  }
  const HostTree tree = download_tree(frame);
  const TreeReport r = check_tree(tree, frame.stats(), scene, options);
  EXPECT_TRUE(r.ok()) << what << ": " << r.text();
  return tree_planes(tree);
}

std::string shared_data_dir() {
#ifdef PATHKD_SHARED_DATA
  const std::string dir = PATHKD_SHARED_DATA;
  std::error_code ec;
  if (std::filesystem::is_directory(dir, ec)) return dir;
#endif
  return {};
}

#ifdef PATHKD_HAVE_MESHIO
MeshData load_test_mesh(const std::string& path) { return load_mesh(path); }
#else
namespace {

std::string read_maybe_gzipped(const std::string& path) {
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f) throw std::runtime_error("cannot open " + path);
  std::string out;
  char buf[1 << 16];
  int n;
  while ((n = gzread(f, buf, sizeof buf)) > 0) out.append(buf, size_t(n));
  gzclose(f);
  return out;
}

void add_fan(MeshData& m, const std::vector<uint32_t>& poly) {
  for (size_t i = 1; i + 1 < poly.size(); ++i) {
    m.indices.insert(m.indices.end(), {poly[0], poly[i], poly[i + 1]});
  }
}

}  // namespace

/// Minimal readers for the test meshes only (v/f OBJ, ASCII PLY with x y z first).
MeshData load_test_mesh(const std::string& path) {
  const std::string text = read_maybe_gzipped(path);
  std::istringstream in(text);
  MeshData m;
  std::string line;
  if (path.find(".obj") != std::string::npos) {
    while (std::getline(in, line)) {
      std::istringstream ls(line);
      std::string tag;
      ls >> tag;
      if (tag == "v") {
        float x, y, z;
        ls >> x >> y >> z;
        m.positions.insert(m.positions.end(), {x, y, z});
      } else if (tag == "f") {
        std::vector<uint32_t> poly;
        std::string tok;
        while (ls >> tok) poly.push_back(uint32_t(std::stoul(tok.substr(0, tok.find('/'))) - 1));
        add_fan(m, poly);
      }
    }
    return m;
  }
  size_t vertices = 0, faces = 0;
  while (std::getline(in, line)) {
    if (line.rfind("element vertex", 0) == 0) vertices = std::stoul(line.substr(15));
    if (line.rfind("element face", 0) == 0) faces = std::stoul(line.substr(13));
    if (line.rfind("end_header", 0) == 0) break;
  }
  for (size_t i = 0; i < vertices && std::getline(in, line); ++i) {
    std::istringstream ls(line);
    float x, y, z;
    ls >> x >> y >> z;
    m.positions.insert(m.positions.end(), {x, y, z});
  }
  for (size_t i = 0; i < faces && std::getline(in, line); ++i) {
    std::istringstream ls(line);
    size_t count;
    ls >> count;
    std::vector<uint32_t> poly(count);
    for (uint32_t& v : poly) ls >> v;
    add_fan(m, poly);
  }
  return m;
}
#endif

const std::vector<NamedScene>& adversarial_scenes() {
  static const std::vector<NamedScene> scenes = {
      {"EmptyScene", [] { return empty_scene(); }},
      {"EmptyMesh", [] { return empty_mesh_scene(); }},
      {"OneTriangle", [] { return one_triangle(); }},
      {"TenThousandCopies", [] { return copies_of_one_triangle(10000); }, 0.5},
      {"OneFinestCell", [] { return one_finest_cell(7); }, 0.2},
      {"BoxGridOnPlanes", [] { return box_grid(8); }, 0.3},
      {"ZeroAreaAndNeedles", [] { return degenerate_triangles(11); }, 0.3},
      {"ZeroAreaNoPointsAndNeedles", [] { return degenerate_triangles(12, 1500, false); }, 0.3},
      {"TeapotInStadium", [] { return teapot_in_stadium(13); }, 0.35},
      {"OffsetBy1e6",
       [] {
         return offset_scene(random_soup(17, 1500, {100.0f, 0.01f, 0.1f}), 1e6f);
       }},
      {"ScaledTo1e-6", [] { return scaled_scene(random_soup(19, 1500), 1e-6f); }},
      {"ScaledTo1e-9", [] { return scaled_scene(random_soup(20, 1000), 1e-9f); }},
      {"ScaledTo1e12", [] { return scaled_scene(random_soup(21, 1000), 1e12f); }},
      {"LineScene",
       [] {
         // Every vertex on the x axis: two flat axes, zero-area triangles only.
         TestScene s = random_soup(22, 500);
         for (size_t i = 0; i < s.meshes[0].positions.size(); ++i) {
           if (i % 3 != 0) s.meshes[0].positions[i] = 0.5f;
         }
         s.name = "line (y = z = 0.5)";
         return s;
       },
       1.0},
      {"FlatScene",
       [] {
         TestScene s = random_soup(23, 1500);
         for (size_t i = 2; i < s.meshes[0].positions.size(); i += 3)
           s.meshes[0].positions[i] = 0.25f;
         s.name = "flat soup (z = 0.25)";
         return s;
       },
       0.5},
  };
  return scenes;
}

void PrintTo(const NamedScene& scene, std::ostream* os) { *os << scene.name; }

std::string named_scene_name(const ::testing::TestParamInfo<NamedScene>& info) {
  std::string n = info.param.name;
  for (char& c : n) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  return n;
}

void expect_same_answers(const Frame& a, const Frame& b, std::span<const Ray> rays,
                         const std::string& what) {
  const std::vector<Hit> ca = a.trace(rays, TraceMode::kClosest);
  const std::vector<Hit> cb = b.trace(rays, TraceMode::kClosest);
  size_t differ = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    const bool same = std::memcmp(&ca[i], &cb[i], sizeof(Hit)) == 0;
    if (!same && ++differ <= 3) {
      ADD_FAILURE() << what << ": ray " << i << " closest " << describe_hit(ca[i]) << " vs "
                    << describe_hit(cb[i]);
    }
  }
  EXPECT_EQ(differ, 0u) << what;
  std::vector<uint8_t> oa(rays.size()), ob(rays.size());
  a.occluded(rays, oa);
  b.occluded(rays, ob);
  EXPECT_TRUE(oa == ob) << what << ": occlusion differs";
}

std::vector<Ray> shorten_to_half(std::span<const Ray> rays, std::span<const Hit> hits) {
  std::vector<Ray> out;
  for (size_t i = 0; i < rays.size(); ++i) {
    if (hits[i].prim == kInvalidId || !(hits[i].t > 0)) continue;
    Ray r = rays[i];
    r.tmax = 0.5f * hits[i].t;
    out.push_back(r);
    r.tmin = 0.5f * hits[i].t;  // and one that starts half-way (the hit stays inside)
    r.tmax = rays[i].tmax;
    out.push_back(r);
  }
  return out;
}

}  // namespace pathkd::test
