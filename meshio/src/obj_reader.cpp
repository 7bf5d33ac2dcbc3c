// Wavefront OBJ, after the statement list of the OBJ specification (Wavefront
// "Advanced Visualizer" manual, appendix B1). Only v and f carry geometry we
// trace; every other statement of the specification is accepted and ignored,
// and anything else is an error, so that a non-OBJ file is not read as an
// empty mesh.
#include <array>
#include <string>
#include <vector>

#include "io_error.hpp"
#include "mesh_builder.hpp"
#include "readers.hpp"
#include "text_scan.hpp"

namespace pathkd::io {

namespace {

constexpr std::array<std::string_view, 36> kIgnoredStatements = {
    "vt",        "vn",     "vp",       "l",        "p",    "g",      "o",      "s",
    "mg",        "usemtl", "mtllib",   "cstype",   "deg",  "bmat",   "step",   "curv",
    "curv2",     "surf",   "parm",     "trim",     "hole", "scrv",   "sp",     "end",
    "con",       "bevel",  "c_interp", "d_interp", "lod",  "maplib", "usemap", "shadow_obj",
    "trace_obj", "ctech",  "stech",    "call"};

bool is_ignored_statement(std::string_view keyword) {
  for (std::string_view k : kIgnoredStatements) {
    if (k == keyword) return true;
  }
  // "csh" runs a shell command in some readers; here it is just ignored.
  return keyword == "csh";
}

// A face corner "v", "v/vt", "v//vn" or "v/vt/vn": the vertex reference,
// resolved to a 0-based index against the vertices read so far.
uint32_t parse_corner(std::string_view token, uint64_t vertex_count, const std::string& name,
                      const std::string& where) {
  const size_t slash = token.find('/');
  const std::string_view v = token.substr(0, slash);
  if (slash != std::string_view::npos) {
    // The vt and vn parts are not used, but must be integers or empty.
    std::string_view rest = token.substr(slash + 1);
    int parts = 0;
    for (;;) {
      const size_t next = rest.find('/');
      const std::string_view part = rest.substr(0, next);
      if (!part.empty() && !parse_int(part)) {
        throw_parse_error(name, where, "bad face corner " + quote_token(token));
      }
      ++parts;
      if (next == std::string_view::npos) break;
      rest = rest.substr(next + 1);
    }
    if (parts > 2) throw_parse_error(name, where, "bad face corner " + quote_token(token));
  }
  const std::optional<int64_t> index = parse_int(v);
  if (!index) throw_parse_error(name, where, "bad vertex index in " + quote_token(token));
  const int64_t count = static_cast<int64_t>(vertex_count);
  // 1-based; negative counts back from the last vertex read (-1 is the last).
  int64_t resolved = -1;
  if (*index > 0) resolved = *index - 1;
  if (*index < 0) resolved = count + *index;
  if (*index == 0 || resolved < 0 || resolved >= count) {
    throw_parse_error(name, where,
                      "vertex index " + std::to_string(*index) + " out of range (" +
                          std::to_string(vertex_count) + " vertices defined so far)");
  }
  return static_cast<uint32_t>(resolved);
}

}  // namespace

LoadedMesh read_obj(std::string_view text, const std::string& name) {
  MeshBuilder builder(name, MeshFormat::kObj);
  LineReader lines(text);
  std::string_view raw;
  std::string joined;  // holds lines continued with a trailing backslash
  std::vector<uint32_t> polygon;
  while (lines.next(raw)) {
    const uint64_t line_number = lines.line_number();
    std::string_view line = raw;
    if (!line.empty() && line.back() == '\\') {
      joined.clear();
      while (!line.empty() && line.back() == '\\') {
        joined.append(line.substr(0, line.size() - 1));
        joined += ' ';
        if (!lines.next(line)) line = {};
      }
      joined.append(line);
      line = joined;
    }
    Tokens tokens(strip_comment(line));
    std::string_view keyword;
    if (!tokens.next(keyword)) continue;
    if (keyword == "v") {
      double xyz[3];
      for (double& c : xyz) {
        std::string_view token;
        if (!tokens.next(token)) {
          throw_parse_error(name, line_where(line_number), "vertex needs 3 coordinates");
        }
        const std::optional<double> value = parse_double(token);
        if (!value) {
          throw_parse_error(name, line_where(line_number), "bad coordinate " + quote_token(token));
        }
        c = *value;
      }
      // A w coordinate or vertex colours may follow; they do not move the point.
      builder.add_vertex(xyz[0], xyz[1], xyz[2], [&] { return line_where(line_number); });
    } else if (keyword == "f" || keyword == "fo") {
      polygon.clear();
      std::string_view token;
      const std::string where = line_where(line_number);
      while (tokens.next(token)) {
        polygon.push_back(parse_corner(token, builder.vertex_count(), name, where));
      }
      if (polygon.size() < 3) {
        throw_parse_error(name, where,
                          "face has " + std::to_string(polygon.size()) + " vertices, needs 3");
      }
      builder.add_polygon(polygon);
    } else if (!is_ignored_statement(keyword)) {
      throw_parse_error(name, line_where(line_number), "unknown statement " + quote_token(keyword));
    }
  }
  return builder.finish();
}

}  // namespace pathkd::io
