// PLY, after Greg Turk's description of the format ("The PLY Polygon File
// Format"): a text header declaring elements and their typed properties, then
// the element data as ASCII or binary. Every property is read or skipped by its
// declared type, so files carrying normals, colours or confidence values load;
// only vertex x, y, z and the face vertex list are kept.
#include <bit>
#include <cmath>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "io_error.hpp"
#include "mesh_builder.hpp"
#include "readers.hpp"
#include "text_scan.hpp"

namespace pathkd::io {

namespace {

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

std::optional<PlyType> type_from_name(std::string_view name) {
  if (name == "char" || name == "int8") return PlyType::kInt8;
  if (name == "uchar" || name == "uint8") return PlyType::kUint8;
  if (name == "short" || name == "int16") return PlyType::kInt16;
  if (name == "ushort" || name == "uint16") return PlyType::kUint16;
  if (name == "int" || name == "int32") return PlyType::kInt32;
  if (name == "uint" || name == "uint32") return PlyType::kUint32;
  if (name == "float" || name == "float32") return PlyType::kFloat32;
  if (name == "double" || name == "float64") return PlyType::kFloat64;
  return std::nullopt;
}

size_t size_of(PlyType type) {
  switch (type) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 0;
}

bool is_integer(PlyType type) { return type != PlyType::kFloat32 && type != PlyType::kFloat64; }

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // item type for a list
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
};

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

enum class PlyEncoding { kAscii, kBinaryLittle, kBinaryBig };

struct PlyHeader {
  PlyEncoding encoding = PlyEncoding::kAscii;
  std::vector<PlyElement> elements;
  size_t body_offset = 0;  // first byte after the end_header line
  uint64_t body_line = 0;  // line number of the first body line (ASCII)
};

PlyHeader parse_header(std::string_view text, const std::string& name) {
  PlyHeader header;
  LineReader lines(text);
  std::string_view line;
  if (!lines.next(line) || line != "ply") {
    throw_parse_error(name, "line 1", "not a PLY file (the first line must be 'ply')");
  }
  bool have_format = false;
  for (;;) {
    if (!lines.next(line)) throw_parse_error(name, "header", "no 'end_header' line");
    const std::string where = line_where(lines.line_number());
    Tokens tokens(line);
    std::string_view keyword;
    if (!tokens.next(keyword)) continue;
    if (keyword == "end_header") break;
    if (keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "format") {
      std::string_view encoding, version;
      if (!tokens.next(encoding) || !tokens.next(version)) {
        throw_parse_error(name, where, "format line needs an encoding and a version");
      }
      if (encoding == "ascii") {
        header.encoding = PlyEncoding::kAscii;
      } else if (encoding == "binary_little_endian") {
        header.encoding = PlyEncoding::kBinaryLittle;
      } else if (encoding == "binary_big_endian") {
        header.encoding = PlyEncoding::kBinaryBig;
      } else {
        throw_parse_error(name, where, "unknown encoding " + quote_token(encoding));
      }
      if (version != "1.0") {
        throw_parse_error(name, where, "unsupported version " + quote_token(version));
      }
      have_format = true;
    } else if (keyword == "element") {
      std::string_view element_name, count_token;
      if (!tokens.next(element_name) || !tokens.next(count_token)) {
        throw_parse_error(name, where, "element line needs a name and a count");
      }
      const std::optional<int64_t> count = parse_int(count_token);
      if (!count || *count < 0) {
        throw_parse_error(name, where, "bad element count " + quote_token(count_token));
      }
      header.elements.push_back({std::string(element_name), static_cast<uint64_t>(*count), {}});
    } else if (keyword == "property") {
      if (header.elements.empty()) {
        throw_parse_error(name, where, "property before any element");
      }
      PlyProperty property;
      std::string_view type_token;
      if (!tokens.next(type_token)) throw_parse_error(name, where, "property needs a type");
      if (type_token == "list") {
        std::string_view count_token, item_token;
        if (!tokens.next(count_token) || !tokens.next(item_token)) {
          throw_parse_error(name, where, "list property needs a count type and an item type");
        }
        const auto count_type = type_from_name(count_token);
        const auto item_type = type_from_name(item_token);
        if (!count_type || !is_integer(*count_type)) {
          throw_parse_error(
              name, where,
              "list count type " + quote_token(count_token) + " is not an integer type");
        }
        if (!item_type) throw_parse_error(name, where, "unknown type " + quote_token(item_token));
        property.is_list = true;
        property.count_type = *count_type;
        property.type = *item_type;
      } else {
        const auto type = type_from_name(type_token);
        if (!type) throw_parse_error(name, where, "unknown type " + quote_token(type_token));
        property.type = *type;
      }
      std::string_view property_name;
      if (!tokens.next(property_name)) throw_parse_error(name, where, "property needs a name");
      property.name = property_name;
      header.elements.back().properties.push_back(property);
    } else {
      throw_parse_error(name, where, "unknown header keyword " + quote_token(keyword));
    }
  }
  if (!have_format) throw_parse_error(name, "header", "no 'format' line");
  header.body_offset = lines.position();
  header.body_line = lines.line_number() + 1;
  return header;
}

// The body as a stream of typed values, in the file's encoding. Both sources
// throw through `fail` when the data ends early or a value is malformed.
class AsciiSource {
 public:
  AsciiSource(std::string_view text, uint64_t first_line) : lines_(text), first_line_(first_line) {}

  double read_real(PlyType type) {
    const std::string_view token = next_token();
    if (is_integer(type)) return static_cast<double>(integer_of(token, type));
    const std::optional<double> value = parse_double(token);
    if (!value) throw Bad{"bad number " + quote_token(token)};
    return *value;
  }
  int64_t read_integer(PlyType type) { return integer_of(next_token(), type); }
  void skip(PlyType type) { read_real(type); }
  void skip_items(PlyType type, uint64_t count) {
    for (uint64_t i = 0; i < count; ++i) skip(type);
  }
  /// Throws when anything but whitespace is left.
  void expect_end() {
    std::string_view token;
    if (next_token_if_any(token)) throw Bad{"unexpected data after the last element"};
  }
  std::string position() const { return line_where(first_line_ + lines_.line_number() - 1); }

  struct Bad {
    std::string what;
  };

 private:
  bool next_token_if_any(std::string_view& token) {
    while (!tokens_.next(token)) {
      std::string_view line;
      if (!lines_.next(line)) return false;
      tokens_ = Tokens(line);
    }
    return true;
  }
  std::string_view next_token() {
    std::string_view token;
    if (!next_token_if_any(token)) throw Bad{"file ends early"};
    return token;
  }
  static int64_t integer_of(std::string_view token, PlyType type) {
    const std::optional<int64_t> value = parse_int(token);
    if (!value) throw Bad{"bad integer " + quote_token(token)};
    if (!fits(*value, type))
      throw Bad{"integer " + quote_token(token) + " out of its type's range"};
    return *value;
  }
  static bool fits(int64_t v, PlyType type) {
    switch (type) {
      case PlyType::kInt8:
        return v >= -128 && v <= 127;
      case PlyType::kUint8:
        return v >= 0 && v <= 255;
      case PlyType::kInt16:
        return v >= -32768 && v <= 32767;
      case PlyType::kUint16:
        return v >= 0 && v <= 65535;
      case PlyType::kInt32:
        return v >= INT32_MIN && v <= INT32_MAX;
      case PlyType::kUint32:
        return v >= 0 && v <= int64_t{UINT32_MAX};
      default:
        return true;
    }
  }

  LineReader lines_;
  Tokens tokens_{std::string_view()};
  uint64_t first_line_;
};

class BinarySource {
 public:
  using Bad = AsciiSource::Bad;

  BinarySource(std::span<const std::byte> body, size_t body_offset, bool big_endian)
      : body_(body),
        body_offset_(body_offset),
        swap_(big_endian != (std::endian::native == std::endian::big)) {}

  double read_real(PlyType type) {
    switch (type) {
      case PlyType::kFloat32:
        return load<float>();
      case PlyType::kFloat64:
        return load<double>();
      default:
        return static_cast<double>(read_integer(type));
    }
  }
  int64_t read_integer(PlyType type) {
    switch (type) {
      case PlyType::kInt8:
        return load<int8_t>();
      case PlyType::kUint8:
        return load<uint8_t>();
      case PlyType::kInt16:
        return load<int16_t>();
      case PlyType::kUint16:
        return load<uint16_t>();
      case PlyType::kInt32:
        return load<int32_t>();
      case PlyType::kUint32:
        return load<uint32_t>();
      default:
        throw Bad{"an integer was expected"};
    }
  }
  void skip(PlyType type) { skip_items(type, 1); }
  void skip_items(PlyType type, uint64_t count) {
    const uint64_t bytes = count * size_of(type);
    if (count > remaining() || bytes > remaining()) throw Bad{"file ends early"};
    pos_ += bytes;
  }
  /// Bytes not yet read.
  uint64_t remaining() const { return body_.size() - pos_; }
  void expect_end() {
    if (remaining() != 0) {
      throw Bad{std::to_string(remaining()) + " bytes of unexpected data after the last element"};
    }
  }
  std::string position() const { return "byte " + std::to_string(body_offset_ + pos_); }

 private:
  template <typename T>
  T load() {
    if (remaining() < sizeof(T)) throw Bad{"file ends early"};
    unsigned char raw[sizeof(T)];
    std::memcpy(raw, body_.data() + pos_, sizeof(T));
    if (swap_) {
      for (size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(raw[i], raw[sizeof(T) - 1 - i]);
    }
    pos_ += sizeof(T);
    T value;
    std::memcpy(&value, raw, sizeof(T));
    return value;
  }

  std::span<const std::byte> body_;
  size_t body_offset_;
  size_t pos_ = 0;
  bool swap_;
};

// Where in the header each kept value sits.
struct PlyLayout {
  int vertex_element = -1;
  int xyz[3] = {-1, -1, -1};  // property indices within the vertex element
  int face_element = -1;
  int face_list = -1;  // the vertex_indices (or vertex_index) property
};

constexpr std::string_view kAxisNames[3] = {"x", "y", "z"};

PlyLayout find_layout(const PlyHeader& header, const std::string& name) {
  PlyLayout layout;
  for (size_t e = 0; e < header.elements.size(); ++e) {
    const PlyElement& element = header.elements[e];
    if (element.name == "vertex" && layout.vertex_element < 0) {
      layout.vertex_element = static_cast<int>(e);
      for (size_t p = 0; p < element.properties.size(); ++p) {
        const PlyProperty& property = element.properties[p];
        for (int axis = 0; axis < 3; ++axis) {
          if (property.name == kAxisNames[axis] && layout.xyz[axis] < 0) {
            if (property.is_list) {
              throw_parse_error(
                  name, "header",
                  "vertex property '" + property.name + "' is a list, expected a number");
            }
            layout.xyz[axis] = static_cast<int>(p);
          }
        }
      }
      for (int axis = 0; axis < 3; ++axis) {
        if (layout.xyz[axis] < 0) {
          throw_parse_error(
              name, "header",
              "vertex element has no property '" + std::string(kAxisNames[axis]) + "'");
        }
      }
      if (element.count > kMaxIndexableVertices) {
        throw_parse_error(name, "header", "more vertices than uint32 indices can address");
      }
    } else if (element.name == "face" && layout.face_element < 0) {
      layout.face_element = static_cast<int>(e);
      for (size_t p = 0; p < element.properties.size(); ++p) {
        const PlyProperty& property = element.properties[p];
        if (property.name == "vertex_indices" || property.name == "vertex_index") {
          if (!property.is_list || !is_integer(property.type)) {
            throw_parse_error(name, "header",
                              "face property '" + property.name + "' must be a list of integers");
          }
          layout.face_list = static_cast<int>(p);
          break;
        }
      }
      if (layout.face_list < 0 && element.count > 0) {
        throw_parse_error(name, "header",
                          "face element has no 'vertex_indices' or 'vertex_index' list");
      }
    }
  }
  if (layout.vertex_element < 0) throw_parse_error(name, "header", "no 'vertex' element");
  return layout;
}

template <typename Source>
void read_body(Source& source, const PlyHeader& header, const PlyLayout& layout,
               MeshBuilder& builder) {
  const uint64_t vertex_count = header.elements[layout.vertex_element].count;
  std::vector<uint32_t> polygon;
  for (size_t e = 0; e < header.elements.size(); ++e) {
    const PlyElement& element = header.elements[e];
    uint64_t i = 0;
    const auto where = [&] {
      return "element '" + element.name + "' " + std::to_string(i) + " (" + source.position() + ")";
    };
    try {
      // Nothing to read per item: a count of them says nothing, and looping over a huge
      // one would hang (found by the fuzzer: 2e15 items of an element without properties).
      if (element.properties.empty() && element.count > 0) {
        throw typename Source::Bad{std::to_string(element.count) +
                                   " elements declared without any property"};
      }
      if constexpr (std::is_same_v<Source, BinarySource>) {
        // A fixed-size element that cannot fit is reported before any of it is read.
        bool fixed = true;
        uint64_t bytes = 0;
        for (const PlyProperty& p : element.properties) {
          fixed = fixed && !p.is_list;
          bytes += size_of(p.type);
        }
        if (fixed && bytes > 0 && element.count > source.remaining() / bytes) {
          throw
              typename Source::Bad{"truncated: " + std::to_string(element.count) + " elements of " +
                                   std::to_string(bytes) + " bytes do not fit in the " +
                                   std::to_string(source.remaining()) + " bytes left"};
        }
      }
      for (; i < element.count; ++i) {
        double xyz[3] = {0, 0, 0};
        polygon.clear();
        for (size_t p = 0; p < element.properties.size(); ++p) {
          const PlyProperty& property = element.properties[p];
          const int ip = static_cast<int>(p);
          if (property.is_list) {
            const int64_t n = source.read_integer(property.count_type);
            if (n < 0) throw typename Source::Bad{"negative list length " + std::to_string(n)};
            if (static_cast<int>(e) == layout.face_element && ip == layout.face_list) {
              if (n < 3) {
                throw typename Source::Bad{"face has " + std::to_string(n) + " vertices, needs 3"};
              }
              for (int64_t k = 0; k < n; ++k) {
                const int64_t index = source.read_integer(property.type);
                if (index < 0 || static_cast<uint64_t>(index) >= vertex_count) {
                  throw typename Source::Bad{"vertex index " + std::to_string(index) +
                                             " out of range (" + std::to_string(vertex_count) +
                                             " vertices)"};
                }
                polygon.push_back(static_cast<uint32_t>(index));
              }
            } else {
              source.skip_items(property.type, static_cast<uint64_t>(n));
            }
          } else if (static_cast<int>(e) == layout.vertex_element &&
                     (ip == layout.xyz[0] || ip == layout.xyz[1] || ip == layout.xyz[2])) {
            const double value = source.read_real(property.type);
            for (int axis = 0; axis < 3; ++axis) {
              if (ip == layout.xyz[axis]) xyz[axis] = value;
            }
          } else {
            source.skip(property.type);
          }
        }
        if (static_cast<int>(e) == layout.vertex_element) {
          builder.add_vertex(xyz[0], xyz[1], xyz[2], where);
        } else if (static_cast<int>(e) == layout.face_element) {
          builder.add_polygon(polygon);
        }
      }
    } catch (const typename Source::Bad& bad) {
      throw_parse_error(builder.name(), where(), bad.what);
    }
  }
  try {
    source.expect_end();
  } catch (const typename Source::Bad& bad) {
    throw_parse_error(builder.name(), source.position(), bad.what);
  }
}

}  // namespace

LoadedMesh read_ply(std::span<const std::byte> bytes, const std::string& name) {
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  const PlyHeader header = parse_header(text, name);
  const PlyLayout layout = find_layout(header, name);
  MeshBuilder builder(name, MeshFormat::kPly);
  const uint64_t faces = layout.face_element >= 0 ? header.elements[layout.face_element].count : 0;
  builder.reserve(header.elements[layout.vertex_element].count, faces);
  if (header.encoding == PlyEncoding::kAscii) {
    AsciiSource source(text.substr(header.body_offset), header.body_line);
    read_body(source, header, layout, builder);
  } else {
    BinarySource source(bytes.subspan(header.body_offset), header.body_offset,
                        header.encoding == PlyEncoding::kBinaryBig);
    read_body(source, header, layout, builder);
  }
  return builder.finish();
}

}  // namespace pathkd::io
