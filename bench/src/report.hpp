// What the benchmark writes: one JSON record per scene, system and
// configuration; tables on stdout; results.json and results.md in --out.
#pragma once

#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "compare.hpp"
#include "measure.hpp"
#include "runner.hpp"

namespace pathkd::bench {

/// The scene a record belongs to.
struct SceneInfo {
  std::string name;
  std::string description;
  uint32_t triangles = 0;
  uint32_t vertices = 0;
  double diagonal = 0;
};

/// Role of a configuration in the report.
struct RecordRole {
  bool reference = false;    ///< Embree ROBUST: what mismatch_rate is measured against
  bool recommended = false;  ///< pathkd's default, the recommended configuration
  bool yardstick = false;    ///< Embree LOW+DYNAMIC single rays: the ratios' denominator
  /// The yardstick measured again, after pathkd's required rows: the summary's Embree figures
  /// are the geometric mean of the two, so that a machine drifting during a scene moves both
  /// sides of a ratio alike, and the two measurements' quotient shows how far it drifted.
  bool yardstick_after = false;
};

/// One results.json record (the fields bench/README.md lists, plus detail).
nlohmann::json make_record(const SceneInfo& scene, const Runner& runner, const Measurement& m,
                           const MismatchCount& vs_reference, const MismatchCount& vs_oracle,
                           const RecordRole& role);

/// A table of one scene's records.
void print_scene_table(std::ostream& out, const std::vector<nlohmann::json>& records,
                       const std::string& scene);

/// Markdown: per scene, one pathkd configuration (by its config name) against Embree
/// LOW+DYNAMIC, with time ratios (pathkd / Embree; below 1 means pathkd is faster).
std::string summary_markdown(const std::vector<nlohmann::json>& records,
                             const std::string& pathkd_config);

/// Markdown: per scene, a pathkd refit configuration against an Embree
/// configuration that refits too (time ratios, below 1 means pathkd is faster).
std::string refit_summary_markdown(const std::vector<nlohmann::json>& records,
                                   const std::string& pathkd_config,
                                   const std::string& embree_config);

/// Markdown: every record, one table per scene.
std::string records_markdown(const std::vector<nlohmann::json>& records);

/// Writes DIR/results.json: {"meta": ..., "records": [...], "skipped": [...]}.
void write_results_json(const std::filesystem::path& dir, const nlohmann::json& meta,
                        const std::vector<nlohmann::json>& records, const nlohmann::json& skipped);

}  // namespace pathkd::bench
