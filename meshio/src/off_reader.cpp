// OFF (Geomview's Object File Format): a keyword line, "nv nf ne", nv vertex
// lines and nf polygon lines "n i0 ... i(n-1)" with optional colour after the
// indices. Read line by line, as Geomview and CGAL write it, so that the
// optional per-vertex and per-face data at the end of a line are skipped.
#include <string>
#include <vector>

#include "io_error.hpp"
#include "mesh_builder.hpp"
#include "readers.hpp"
#include "text_scan.hpp"

namespace pathkd::io {

namespace {

// The keyword's prefixes name extra per-vertex data (ST texture, C colour,
// N normal) that follows x y z on the line; "4" (homogeneous) and "n"
// (other dimensions) change the coordinates themselves and are refused.
bool is_supported_keyword(std::string_view keyword) {
  if (keyword.size() < 3 || keyword.substr(keyword.size() - 3) != "OFF") return false;
  std::string_view prefix = keyword.substr(0, keyword.size() - 3);
  for (std::string_view part : {"ST", "C", "N"}) {
    if (prefix.substr(0, part.size()) == part) prefix.remove_prefix(part.size());
  }
  return prefix.empty();
}

// The next line holding something other than whitespace and comments.
bool next_content_line(LineReader& lines, std::string_view& line) {
  while (lines.next(line)) {
    line = strip_comment(line);
    Tokens probe(line);
    std::string_view token;
    if (probe.next(token)) return true;
  }
  return false;
}

uint64_t parse_count(std::string_view token, const std::string& name, const std::string& where) {
  const std::optional<int64_t> value = parse_int(token);
  if (!value || *value < 0) throw_parse_error(name, where, "bad count " + quote_token(token));
  return static_cast<uint64_t>(*value);
}

}  // namespace

LoadedMesh read_off(std::string_view text, const std::string& name) {
  MeshBuilder builder(name, MeshFormat::kOff);
  LineReader lines(text);
  std::string_view line;
  if (!next_content_line(lines, line))
    throw_parse_error(name, "line 1", "empty file, no 'OFF' line");
  Tokens header(line);
  std::string_view keyword;
  header.next(keyword);
  if (!is_supported_keyword(keyword)) {
    throw_parse_error(name, line_where(lines.line_number()),
                      "not a supported OFF file (keyword " + quote_token(keyword) + ")");
  }
  // The counts follow on the keyword line or on the next content line.
  std::string_view counts_line = header.rest();
  std::string_view token;
  if (Tokens probe(counts_line); probe.next(token)) {
    if (token == "BINARY") {
      throw_parse_error(name, line_where(lines.line_number()), "binary OFF is not supported");
    }
  } else if (next_content_line(lines, line)) {
    counts_line = line;
  } else {
    throw_parse_error(name, "counts", "file ends before the counts");
  }
  Tokens counts(counts_line);
  const std::string counts_where = line_where(lines.line_number());
  std::string_view nv_token, nf_token;
  if (!counts.next(nv_token) || !counts.next(nf_token)) {
    throw_parse_error(name, counts_where, "expected 'vertices faces edges' counts");
  }
  const uint64_t vertex_count = parse_count(nv_token, name, counts_where);
  const uint64_t face_count = parse_count(nf_token, name, counts_where);
  if (vertex_count > kMaxIndexableVertices) {
    throw_parse_error(name, counts_where, "more vertices than uint32 indices can address");
  }
  builder.reserve(vertex_count, face_count);

  for (uint64_t i = 0; i < vertex_count; ++i) {
    if (!next_content_line(lines, line)) {
      throw_parse_error(name, "vertex " + std::to_string(i),
                        "file ends early (" + std::to_string(vertex_count) + " vertices declared)");
    }
    const uint64_t line_number = lines.line_number();
    Tokens tokens(line);
    double xyz[3];
    for (double& c : xyz) {
      const std::optional<double> value =
          tokens.next(token) ? parse_double(token) : std::optional<double>();
      if (!value) {
        throw_parse_error(name, line_where(line_number),
                          "vertex " + std::to_string(i) + " needs 3 numeric coordinates");
      }
      c = *value;
    }
    builder.add_vertex(xyz[0], xyz[1], xyz[2], [&] { return line_where(line_number); });
  }

  std::vector<uint32_t> polygon;
  for (uint64_t f = 0; f < face_count; ++f) {
    if (!next_content_line(lines, line)) {
      throw_parse_error(name, "face " + std::to_string(f),
                        "file ends early (" + std::to_string(face_count) + " faces declared)");
    }
    const std::string where = line_where(lines.line_number());
    Tokens tokens(line);
    tokens.next(token);
    const std::optional<int64_t> n = parse_int(token);
    if (!n || *n < 3) {
      throw_parse_error(name, where,
                        "face " + std::to_string(f) + " has vertex count " + quote_token(token) +
                            ", needs at least 3");
    }
    polygon.clear();
    for (int64_t k = 0; k < *n; ++k) {
      if (!tokens.next(token)) {
        throw_parse_error(
            name, where,
            "face " + std::to_string(f) + " lists fewer than " + std::to_string(*n) + " indices");
      }
      const std::optional<int64_t> index = parse_int(token);
      if (!index || *index < 0 || static_cast<uint64_t>(*index) >= vertex_count) {
        throw_parse_error(name, where,
                          "face " + std::to_string(f) + ": vertex index " + quote_token(token) +
                              " out of range (" + std::to_string(vertex_count) + " vertices)");
      }
      polygon.push_back(static_cast<uint32_t>(*index));
    }
    // Anything after the indices is the face's colour.
    builder.add_polygon(polygon);
  }
  return builder.finish();
}

}  // namespace pathkd::io
