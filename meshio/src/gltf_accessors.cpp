#include "pathkd/gltf_accessors.hpp"

#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include "pathkd/types.hpp"

namespace pathkd::gltf {
namespace {

[[noreturn]] void fail(const std::string& what, int accessor, const std::string& why) {
  throw pathkd::Error(pathkd::ErrorCode::kParseError,
                      what + " (accessor " + std::to_string(accessor) + "): " + why, accessor);
}

uint32_t component_size(int component_type) {
  // INT and DOUBLE are not glTF 2.0 accessor component types.
  if (component_type == TINYGLTF_COMPONENT_TYPE_INT ||
      component_type == TINYGLTF_COMPONENT_TYPE_DOUBLE) {
    return 0;
  }
  return uint32_t(std::max(0, tinygltf::GetComponentSizeInBytes(uint32_t(component_type))));
}

const char* type_name(int type) {
  static constexpr std::pair<int, const char*> kNames[] = {
      {TINYGLTF_TYPE_SCALAR, "SCALAR"}, {TINYGLTF_TYPE_VEC2, "VEC2"}, {TINYGLTF_TYPE_VEC3, "VEC3"},
      {TINYGLTF_TYPE_VEC4, "VEC4"},     {TINYGLTF_TYPE_MAT2, "MAT2"}, {TINYGLTF_TYPE_MAT3, "MAT3"},
      {TINYGLTF_TYPE_MAT4, "MAT4"}};
  for (const auto& [code, name] : kNames) {
    if (code == type) return name;
  }
  return "an unknown type";
}

// Checks that [offset, offset + (count - 1) * stride + element) lies in a
// buffer view and the view in its buffer; returns the first byte.
const unsigned char* view_range(const tinygltf::Model& model, int view_index, uint64_t offset,
                                uint64_t count, uint64_t stride, uint64_t element,
                                const std::string& what, int accessor) {
  if (view_index < 0 || static_cast<size_t>(view_index) >= model.bufferViews.size()) {
    fail(what, accessor, "bufferView " + std::to_string(view_index) + " does not exist");
  }
  const tinygltf::BufferView& view = model.bufferViews[static_cast<size_t>(view_index)];
  // "bufferView N" names the property; the prose says "buffer view".
  if (view.buffer < 0 || static_cast<size_t>(view.buffer) >= model.buffers.size()) {
    fail(what, accessor,
         "bufferView " + std::to_string(view_index) + " names buffer " +
             std::to_string(view.buffer) + ", which does not exist");
  }
  const tinygltf::Buffer& buffer = model.buffers[static_cast<size_t>(view.buffer)];
  const uint64_t size = buffer.data.size();
  if (view.byteOffset > size || view.byteLength > size - view.byteOffset) {
    fail(what, accessor,
         "buffer view " + std::to_string(view_index) + " (offset " +
             std::to_string(view.byteOffset) + ", length " + std::to_string(view.byteLength) +
             ") exceeds buffer " + std::to_string(view.buffer) + " of " + std::to_string(size) +
             " bytes");
  }
  // count >= 1 here; the products stay far below 2^64 because count and stride
  // were bounded by the caller.
  const uint64_t end = offset + (count - 1) * stride + element;
  if (end > view.byteLength) {
    fail(what, accessor,
         std::to_string(count) + " elements of " + std::to_string(element) + " bytes, stride " +
             std::to_string(stride) + ", from offset " + std::to_string(offset) + " need " +
             std::to_string(end) + " bytes but bufferView " + std::to_string(view_index) + " has " +
             std::to_string(view.byteLength) + ": the accessor exceeds its buffer view");
  }
  return buffer.data.data() + view.byteOffset + offset;
}

double read_component(const unsigned char* p, int component_type, bool normalized) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float f;
      std::memcpy(&f, p, 4);
      return f;
    }
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      const int8_t c = static_cast<int8_t>(*p);
      return normalized ? std::max(c / 127.0, -1.0) : c;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return normalized ? *p / 255.0 : *p;
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t c;
      std::memcpy(&c, p, 2);
      return normalized ? std::max(c / 32767.0, -1.0) : c;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t c;
      std::memcpy(&c, p, 2);
      return normalized ? c / 65535.0 : c;
    }
    default: {  // UNSIGNED_INT
      uint32_t c;
      std::memcpy(&c, p, 4);
      return normalized ? c / 4294967295.0 : c;
    }
  }
}

uint32_t read_unsigned(const unsigned char* p, int component_type) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return *p;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t c;
      std::memcpy(&c, p, 2);
      return c;
    }
    default: {
      uint32_t c;
      std::memcpy(&c, p, 4);
      return c;
    }
  }
}

// Elements per accessor at most; with a bufferView the count is further bounded
// by the view's length, checked before anything is allocated.
constexpr uint64_t kMaxCount = 1ull << 31;
// An accessor without a bufferView is all zeros: its count is not bounded by
// the file's size, so it is bounded here (the engine's vertex limit).
constexpr uint64_t kMaxZeroCount = pathkd::kMaxVertices;

}  // namespace

struct AccessorReader::Raw {
  const tinygltf::Accessor* accessor = nullptr;
  const unsigned char* data = nullptr;  // null: all zeros (no bufferView)
  uint64_t stride = 0;
  uint32_t components = 0;
  uint32_t csize = 0;
};

uint32_t AccessorReader::components_of(int type) {
  return uint32_t(std::max(0, tinygltf::GetNumComponentsInType(uint32_t(type))));
}

size_t AccessorReader::count(int index, const std::string& what) const {
  if (index < 0 || static_cast<size_t>(index) >= model_.accessors.size()) {
    fail(what, index,
         "the accessor does not exist (the file has " + std::to_string(model_.accessors.size()) +
             ")");
  }
  return model_.accessors[static_cast<size_t>(index)].count;
}

AccessorReader::Raw AccessorReader::locate(int index, int type, const std::string& what) const {
  count(index, what);
  const tinygltf::Accessor& a = model_.accessors[static_cast<size_t>(index)];
  if (a.type != type) {
    fail(what, index,
         std::string("type is ") + type_name(a.type) + ", expected " + type_name(type));
  }
  Raw raw;
  raw.accessor = &a;
  raw.components = components_of(type);
  raw.csize = component_size(a.componentType);
  if (raw.csize == 0) {
    fail(what, index, "componentType " + std::to_string(a.componentType) + " is not valid");
  }
  if (a.count == 0 || a.count > kMaxCount) {
    fail(what, index, "count " + std::to_string(a.count) + " is out of range");
  }
  if (type == TINYGLTF_TYPE_MAT2 || type == TINYGLTF_TYPE_MAT3) {
    fail(what, index, "MAT2 and MAT3 accessors are not used by this loader");
  }
  const uint64_t element = uint64_t{raw.components} * raw.csize;
  if (a.bufferView < 0) {
    if (!a.sparse.isSparse) fail(what, index, "has neither a bufferView nor sparse values");
    if (a.count > kMaxZeroCount) {
      fail(what, index, "count " + std::to_string(a.count) + " without a bufferView is too large");
    }
    raw.stride = element;
    return raw;  // zeros, then sparse values
  }
  if (static_cast<size_t>(a.bufferView) >= model_.bufferViews.size()) {
    fail(what, index, "bufferView " + std::to_string(a.bufferView) + " does not exist");
  }
  const uint64_t view_stride = model_.bufferViews[static_cast<size_t>(a.bufferView)].byteStride;
  if (view_stride != 0 && (view_stride < element || view_stride > 252)) {
    fail(what, index,
         "byteStride " + std::to_string(view_stride) + " is invalid for " +
             std::to_string(element) + "-byte elements");
  }
  if (a.byteOffset % raw.csize != 0) {
    fail(what, index,
         "byteOffset " + std::to_string(a.byteOffset) + " is not a multiple of the component size");
  }
  raw.stride = view_stride ? view_stride : element;
  raw.data =
      view_range(model_, a.bufferView, a.byteOffset, a.count, raw.stride, element, what, index);
  return raw;
}

std::vector<float> AccessorReader::read_floats(int index, int type, const std::string& what,
                                               Components accepted) const {
  const Raw raw = locate(index, type, what);
  const tinygltf::Accessor& a = *raw.accessor;
  if (a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT) {
    if (accepted == Components::kFloat) {
      fail(what, index, "componentType " + std::to_string(a.componentType) + " must be FLOAT");
    }
    if (accepted == Components::kFloatOrNormalized && !a.normalized) {
      fail(what, index,
           "componentType " + std::to_string(a.componentType) + " must be FLOAT or normalized");
    }
  }
  const size_t n = a.count * raw.components;
  std::vector<float> out(n, 0.0f);
  if (raw.data) {
    for (size_t e = 0; e < a.count; ++e) {
      const unsigned char* p = raw.data + e * raw.stride;
      for (uint32_t c = 0; c < raw.components; ++c) {
        out[e * raw.components + c] =
            static_cast<float>(read_component(p + c * raw.csize, a.componentType, a.normalized));
      }
    }
  }
  if (a.sparse.isSparse) {
    const int sparse_count = a.sparse.count;
    if (sparse_count < 1 || static_cast<size_t>(sparse_count) > a.count) {
      fail(what, index, "sparse count " + std::to_string(sparse_count) + " is out of range");
    }
    const int itype = a.sparse.indices.componentType;
    const uint32_t isize = component_size(itype);
    if (itype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
        itype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        itype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
      fail(what, index, "sparse indices componentType " + std::to_string(itype) + " is invalid");
    }
    if (a.sparse.indices.byteOffset < 0 || a.sparse.values.byteOffset < 0) {
      fail(what, index, "sparse byteOffset is negative");
    }
    const uint64_t element = uint64_t{raw.components} * raw.csize;
    const unsigned char* ip =
        view_range(model_, a.sparse.indices.bufferView, a.sparse.indices.byteOffset, sparse_count,
                   isize, isize, what + " sparse indices", index);
    const unsigned char* vp =
        view_range(model_, a.sparse.values.bufferView, a.sparse.values.byteOffset, sparse_count,
                   element, element, what + " sparse values", index);
    int64_t previous = -1;
    for (int s = 0; s < sparse_count; ++s) {
      const uint32_t target = read_unsigned(ip + s * isize, itype);
      if (target >= a.count || int64_t{target} <= previous) {
        fail(what, index,
             "sparse index " + std::to_string(s) + " = " + std::to_string(target) +
                 " is out of range or not increasing");
      }
      previous = target;
      for (uint32_t c = 0; c < raw.components; ++c) {
        out[size_t{target} * raw.components + c] = static_cast<float>(
            read_component(vp + s * element + c * raw.csize, a.componentType, a.normalized));
      }
    }
  }
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(out[i])) {
      fail(what, index,
           "element " + std::to_string(i / raw.components) + " component " +
               std::to_string(i % raw.components) + " is not finite (NaN or infinite)");
    }
  }
  return out;
}

std::vector<uint32_t> AccessorReader::read_uints(int index, int type,
                                                 const std::string& what) const {
  const Raw raw = locate(index, type, what);
  const tinygltf::Accessor& a = *raw.accessor;
  if (a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
      a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
      a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
    fail(what, index,
         "componentType " + std::to_string(a.componentType) +
             " must be UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT");
  }
  if (a.sparse.isSparse) fail(what, index, "sparse integer accessors are not supported");
  if (!raw.data) fail(what, index, "has no bufferView");
  std::vector<uint32_t> out(a.count * raw.components);
  for (size_t e = 0; e < a.count; ++e) {
    const unsigned char* p = raw.data + e * raw.stride;
    for (uint32_t c = 0; c < raw.components; ++c) {
      out[e * raw.components + c] = read_unsigned(p + c * raw.csize, a.componentType);
    }
  }
  return out;
}

}  // namespace pathkd::gltf
