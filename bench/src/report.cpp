#include "report.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "pathkd/stats.hpp"

namespace pathkd::bench {
namespace {

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

double num(const nlohmann::json& j, const char* key) {
  auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : 0.0;
}

/// "rate (count)" of differing rays, with self-hits named, e.g. "2.0e-06 (2, 1 self)".
std::string diff_text(const nlohmann::json& r, bool oracle) {
  const char* rate = oracle ? "oracle_mismatch_rate" : "mismatch_rate";
  const char* rays = oracle ? "oracle_mismatch_rays" : "mismatch_rays";
  const char* self = oracle ? "oracle_mismatch_self_hits" : "mismatch_self_hits";
  uint64_t n = r[rays].get<uint64_t>(), s = r[self].get<uint64_t>();
  if (n == 0) return "0";
  char buf[96];
  if (s)
    std::snprintf(buf, sizeof buf, "%.1e (%llu, %llu self)", num(r, rate),
                  static_cast<unsigned long long>(n), static_cast<unsigned long long>(s));
  else
    std::snprintf(buf, sizeof buf, "%.1e (%llu)", num(r, rate), static_cast<unsigned long long>(n));
  return buf;
}

/// A number with `digits` decimals, or "-" where the record holds none.
std::string opt_fixed(const nlohmann::json& r, const char* key, int digits) {
  auto it = r.find(key);
  return it != r.end() && it->is_number() ? fixed(it->get<double>(), digits) : "-";
}

std::string ratio(double a, double b) { return b > 0 && a > 0 ? fixed(a / b, 2) : "-"; }

std::vector<std::string> scenes_in_order(const std::vector<nlohmann::json>& records) {
  std::vector<std::string> names;
  for (const auto& r : records) {
    std::string s = r["scene"];
    if (names.empty() || names.back() != s) names.push_back(s);
  }
  return names;
}

/// The paper's GPU figures (GTX 580, 2014): other hardware, for context only.
std::string paper_figures(const std::string& scene) {
  if (scene == "bunny") return "4.3 ms build, 8.0 ms primary";
  if (scene == "dragon") return "8.7 ms build, 17.8 ms primary";
  return "";
}

}  // namespace

nlohmann::json make_record(const SceneInfo& scene, const Runner& runner, const Measurement& m,
                           const MismatchCount& vs_reference, const MismatchCount& vs_oracle,
                           const RecordRole& role) {
  nlohmann::json r;
  r["scene"] = scene.name;
  r["triangles"] = scene.triangles;
  r["vertices"] = scene.vertices;
  r["system"] = runner.system();
  r["config"] = runner.config();
  r["params"] = runner.params();
  r["reference"] = role.reference;
  r["recommended"] = role.recommended;
  r["yardstick"] = role.yardstick;
  r["yardstick_after"] = role.yardstick_after;
  r["build_ms_cold"] = m.build_cold_ms;
  // Rows measured without rebuilds (the reference, the packet row) have none.
  r["build_ms_median"] =
      m.rebuild_ms.empty() ? nlohmann::json() : nlohmann::json(median(m.rebuild_ms));
  r["build_ms_p90"] =
      m.rebuild_ms.empty() ? nlohmann::json() : nlohmann::json(percentile(m.rebuild_ms, 90));
  r["build_ms_all"] = m.rebuild_ms;
  r["rebuilds"] = m.rebuild_ms.size();
  r["rebuilds_cut"] = m.rebuilds_cut;
  bool subsampled = false;
  auto trace = [&](const char* prefix, const TraceTiming& t) {
    std::string p = prefix;
    r[p + "_rays"] = t.rays;
    r[p + "_rays_traced"] = t.traced;
    r[p + "_rays_judged_untimed"] = t.judged_untimed;
    r[p + "_ms"] = t.batch_ms();
    r[p + "_ms_measured"] = t.median_ms();
    r[p + "_mrays"] = t.mrays();
    r[p + "_ms_warmup"] = t.warmup_ms;
    r[p + "_ms_all"] = t.ms;
    if (t.probe_ms > 0) r[p + "_ms_probe"] = t.probe_ms;
    subsampled = subsampled || t.subsampled();
  };
  trace("primary", m.primary_closest);
  trace("primary_any", m.primary_any);
  trace("incoherent", m.incoherent_closest);
  trace("incoherent_any", m.incoherent_any);
  // Over the time budget some batches were traced on a subsample; their *_ms
  // are then scaled to the whole batch from the measured median.
  r["subsampled"] = subsampled;
  auto mismatches = [&](const std::string& prefix, const MismatchCount& c) {
    r[prefix + "mismatch_rate"] = c.rate();
    r[prefix + "mismatch_rays"] = c.rays_differing;
    r[prefix + "mismatch_closest"] = c.closest_differing;
    r[prefix + "mismatch_any"] = c.any_differing;
    r[prefix + "mismatch_self_hits"] = c.self_hits;
    r[prefix + "mismatch_at_interval_ends"] = c.boundary;
  };
  mismatches("", vs_reference);
  r["compared_rays"] = vs_reference.rays;
  mismatches("oracle_", vs_oracle);
  r["oracle_rays"] = vs_oracle.rays;
  uint64_t primary_hits = 0;
  uint64_t primary_traced = 0;
  for (const Hit& h : m.hits.primary_closest) {
    primary_traced += is_traced(h);
    primary_hits += is_traced(h) && is_hit(h);
  }
  r["primary_hit_rate"] = primary_traced ? double(primary_hits) / double(primary_traced) : 0.0;
  r["tree"] = m.tree;
  for (auto it = m.tree.begin(); it != m.tree.end(); ++it) r[it.key()] = it.value();
  return r;
}

void print_scene_table(std::ostream& out, const std::vector<nlohmann::json>& records,
                       const std::string& scene) {
  char line[512];
  bool first = true;
  for (const auto& r : records) {
    if (r["scene"] != scene) continue;
    if (first) {
      std::snprintf(line, sizeof line, "\n== %s: %u triangles\n", scene.c_str(),
                    r["triangles"].get<uint32_t>());
      out << line;
      std::snprintf(line, sizeof line,
                    "%-7s %-24s %9s %9s %9s | %8s %6s %6s | %8s %6s %6s | %-18s %-18s %6s %8s\n",
                    "system", "config", "cold ms", "build ms", "p90 ms", "prim ms", "Mray/s", "any",
                    "inc ms", "Mray/s", "any", "vs ROBUST", "vs oracle", "refs/t", "tree MB");
      out << line;
      first = false;
    }
    std::string refs =
        r.contains("refs_per_triangle") ? fixed(num(r, "refs_per_triangle"), 2) : "-";
    std::string config = r["config"].get<std::string>() + (r["subsampled"].get<bool>() ? " ~" : "");
    std::snprintf(line, sizeof line,
                  "%-7s %-24s %9.1f %9s %9s | %8.1f %6.2f %6.2f | %8.1f %6.2f %6.2f | %-18s "
                  "%-18s %6s %8.1f\n",
                  r["system"].get<std::string>().c_str(), config.c_str(), num(r, "build_ms_cold"),
                  opt_fixed(r, "build_ms_median", 2).c_str(),
                  opt_fixed(r, "build_ms_p90", 2).c_str(), num(r, "primary_ms"),
                  num(r, "primary_mrays"), num(r, "primary_any_mrays"), num(r, "incoherent_ms"),
                  num(r, "incoherent_mrays"), num(r, "incoherent_any_mrays"),
                  diff_text(r, false).c_str(), diff_text(r, true).c_str(), refs.c_str(),
                  num(r, "tree_bytes") / 1048576.0);
    out << line;
  }
  out.flush();
}

std::string summary_markdown(const std::vector<nlohmann::json>& records,
                             const std::string& pathkd_config) {
  std::ostringstream md;
  md << "pathkd " << pathkd_config << ":\n\n";
  md << "| scene | triangles | build ms pathkd / Embree LOW (ratio) | primary ms pathkd / Embree "
        "LOW "
        "(ratio) | incoherent ms pathkd / Embree LOW (ratio) | pathkd Mrays/s primary, incoherent "
        "| differing rays vs ROBUST; vs oracle | refs/tri | paper, GTX 580 (other hardware) | "
        "Embree LOW after / before pathkd: build, primary, incoherent |\n"
        "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const std::string& scene : scenes_in_order(records)) {
    const nlohmann::json* p = nullptr;
    const nlohmann::json* e = nullptr;
    const nlohmann::json* again = nullptr;  // the yardstick measured after pathkd's rows
    for (const auto& r : records) {
      if (r["scene"] != scene) continue;
      if (r["system"] == "pathkd" && r["config"] == pathkd_config) p = &r;
      if (r["yardstick"].get<bool>()) e = &r;
      if (r.value("yardstick_after", false)) again = &r;
    }
    if (!p || !e) continue;
    // Embree's two measurements of `key`, before and after pathkd's rows; both
    // exist only when `again` does and both are positive.
    auto bracket = [&](const char* key) {
      double before = num(*e, key), after = again ? num(*again, key) : 0.0;
      return std::pair<double, double>{before, before > 0 && after > 0 ? after : 0.0};
    };
    // Embree's figure: the geometric mean of the two, so that drift during the
    // scene moves both sides of a ratio alike.
    auto embree = [&](const char* key) {
      auto [before, after] = bracket(key);
      return after > 0 ? std::sqrt(before * after) : before;
    };
    auto triple = [&](const char* key, int digits) {
      return fixed(num(*p, key), digits) + " / " + fixed(embree(key), digits) + " (**" +
             ratio(num(*p, key), embree(key)) + "**)";
    };
    auto drift = [&](const char* key) {
      auto [before, after] = bracket(key);
      return after > 0 ? fixed(after / before, 2) : std::string("-");
    };
    bool subsampled = (*p)["subsampled"].get<bool>() || (*e)["subsampled"].get<bool>() ||
                      (again && (*again)["subsampled"].get<bool>());
    md << "| " << scene << (subsampled ? " ~" : "") << " | " << (*p)["triangles"].get<uint32_t>()
       << " | " << triple("build_ms_median", 1) << " | " << triple("primary_ms", 1) << " | "
       << triple("incoherent_ms", 1) << " | " << fixed(num(*p, "primary_mrays"), 2) << ", "
       << fixed(num(*p, "incoherent_mrays"), 2) << " | " << diff_text(*p, false) << "; "
       << diff_text(*p, true) << " | "
       << (p->contains("refs_per_triangle") ? fixed(num(*p, "refs_per_triangle"), 2) : "-") << " | "
       << paper_figures(scene) << " | " << drift("build_ms_median") << ", " << drift("primary_ms")
       << ", " << drift("incoherent_ms") << " |\n";
  }
  return md.str();
}

std::string refit_summary_markdown(const std::vector<nlohmann::json>& records,
                                   const std::string& pathkd_config,
                                   const std::string& embree_config) {
  std::ostringstream md;
  md << "pathkd " << pathkd_config << " against Embree " << embree_config
     << " (both refit each frame after a cold build; the trace reads each one's refitted tree):\n\n"
     << "| scene | refit ms pathkd / Embree (ratio) | primary ms pathkd / Embree (ratio) | "
        "incoherent ms pathkd / Embree (ratio) |\n"
     << "|---|---|---|---|\n";
  for (const std::string& scene : scenes_in_order(records)) {
    const nlohmann::json* p = nullptr;
    const nlohmann::json* e = nullptr;
    for (const auto& r : records) {
      if (r["scene"] != scene) continue;
      if (r["system"] == "pathkd" && r["config"] == pathkd_config) p = &r;
      if (r["system"] == "embree" && r["config"] == embree_config) e = &r;
    }
    if (!p || !e) continue;
    auto pair = [&](const char* key, int digits) {
      return fixed(num(*p, key), digits) + " / " + fixed(num(*e, key), digits) + " (**" +
             ratio(num(*p, key), num(*e, key)) + "**)";
    };
    bool subsampled = (*p)["subsampled"].get<bool>() || (*e)["subsampled"].get<bool>();
    md << "| " << scene << (subsampled ? " ~" : "") << " | " << pair("build_ms_median", 2) << " | "
       << pair("primary_ms", 1) << " | " << pair("incoherent_ms", 1) << " |\n";
  }
  return md.str();
}

std::string records_markdown(const std::vector<nlohmann::json>& records) {
  std::ostringstream md;
  for (const std::string& scene : scenes_in_order(records)) {
    md << "\n#### " << scene << "\n\n"
       << "| system | config | cold ms | build ms median | p90 | primary ms | Mrays/s | any "
          "Mrays/s "
          "| incoherent ms | Mrays/s | any Mrays/s | vs ROBUST | vs oracle | refs/tri | tree MB |\n"
       << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& r : records) {
      if (r["scene"] != scene) continue;
      md << "| " << r["system"].get<std::string>() << " | " << r["config"].get<std::string>()
         << (r["subsampled"].get<bool>() ? " ~" : "") << " | " << fixed(num(r, "build_ms_cold"), 1)
         << " | " << opt_fixed(r, "build_ms_median", 2) << " | " << opt_fixed(r, "build_ms_p90", 2)
         << " | " << fixed(num(r, "primary_ms"), 1) << " | " << fixed(num(r, "primary_mrays"), 2)
         << " | " << fixed(num(r, "primary_any_mrays"), 2) << " | "
         << fixed(num(r, "incoherent_ms"), 1) << " | " << fixed(num(r, "incoherent_mrays"), 2)
         << " | " << fixed(num(r, "incoherent_any_mrays"), 2) << " | " << diff_text(r, false)
         << " | " << diff_text(r, true) << " | "
         << (r.contains("refs_per_triangle") ? fixed(num(r, "refs_per_triangle"), 2) : "-") << " | "
         << fixed(num(r, "tree_bytes") / 1048576.0, 1) << " |\n";
    }
  }
  return md.str();
}

void write_results_json(const std::filesystem::path& dir, const nlohmann::json& meta,
                        const std::vector<nlohmann::json>& records, const nlohmann::json& skipped) {
  nlohmann::json doc;
  doc["meta"] = meta;
  doc["records"] = records;
  doc["skipped"] = skipped;
  std::filesystem::path tmp = dir / "results.json.tmp";
  {
    std::ofstream f(tmp);
    if (!f) throw std::runtime_error("cannot write " + tmp.string());
    f << doc.dump(1) << "\n";
  }
  std::filesystem::rename(tmp, dir / "results.json");
}

}  // namespace pathkd::bench
