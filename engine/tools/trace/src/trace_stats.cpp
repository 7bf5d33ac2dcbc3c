#include "trace_stats.hpp"

#include "pathkd/stats.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>

namespace pathkd::trace {

nlohmann::ordered_json stats_json(const TraceRun& run) {
  const TreeStats& t = run.tree;
  const double per_triangle = t.triangles ? 1.0 / t.triangles : 0.0;
  nlohmann::ordered_json j;
  j["mesh"] = run.mesh_path;
  j["mesh_format"] = mesh_format_name(run.mesh_info.format);
  j["mesh_gzipped"] = run.mesh_info.gzipped;
  j["triangles"] = t.triangles;
  j["vertices"] = run.vertices;
  j["faces"] = run.mesh_info.faces;
  j["split_faces"] = run.mesh_info.split_faces;
  j["skipped_primitives"] = run.mesh_info.skipped_primitives;
  j["load_ms"] = run.load_ms;
  j["device"] = run.device.name;
  j["device_platform"] = run.device.platform;
  j["device_is_gpu"] = run.device.is_gpu;
  j["mode"] = run.mode == TraceMode::kClosest ? "closest" : "any";
  j["structure"] = structure_name(t.structure);
  j["refitted_frames"] = run.refitted_frames;
  j["rebuilds"] = run.build_ms.size();
  j["build_ms_median"] = median(run.build_ms);
  j["build_ms_min"] =
      run.build_ms.empty() ? 0.0 : *std::min_element(run.build_ms.begin(), run.build_ms.end());
  j["build_ms_max"] =
      run.build_ms.empty() ? 0.0 : *std::max_element(run.build_ms.begin(), run.build_ms.end());
  j["build_ms"] = run.build_ms;
  j["build_call_ms_median"] = median(run.build_call_ms);
  j["rays"] = run.rays;
  j["hits"] = run.hits;
  j["trace_ms"] = run.trace_ms;
  j["mrays_per_s"] = run.trace_ms > 0 ? run.rays / (run.trace_ms * 1e3) : 0.0;
  j["nodes"] = t.nodes;
  j["leaves"] = t.leaves;
  j["max_depth"] = t.max_depth;
  j["references"] = t.references;
  j["oversized"] = t.oversized;
  j["refs_per_triangle"] = t.refs_per_triangle();
  j["code_bits"] = {t.code_bits[0], t.code_bits[1], t.code_bits[2]};
  j["tree_bytes"] = t.tree_bytes;
  j["tree_bytes_per_triangle"] = t.tree_bytes * per_triangle;
  j["triangle_bytes"] = t.triangle_bytes;
  j["peak_build_bytes"] = t.peak_build_bytes;
  j["peak_build_bytes_per_triangle"] = t.peak_build_bytes * per_triangle;
  if (!run.stage_ms.entries().empty()) {
    // Medians over the rebuilds after the first (which also compiles work-group functions),
    // or of the one build there was.
    nlohmann::ordered_json stages = nlohmann::ordered_json::object();
    for (const auto& [name, times] : run.stage_ms.entries()) {
      std::vector<double> later(times.size() > 1 ? times.begin() + 1 : times.begin(), times.end());
      stages[name] = median(later);
    }
    j["stage_ms"] = stages;
  }
  return j;
}

void write_stats(const std::string& path, const nlohmann::ordered_json& stats) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) {
    throw Error(ErrorCode::kIoError, path + ": cannot create stats file: " + std::strerror(errno));
  }
  out << stats.dump(2) << '\n';
  out.close();
  if (!out) throw Error(ErrorCode::kIoError, path + ": writing the stats file failed");
}

}  // namespace pathkd::trace
