// A FlatBufferBuilder that reserves a vector of structs for the engine to
// write into. FlatBuffers 2.0.8 aligns a struct vector to sizeof(struct),
// which for the 20-byte Hit is not a power of two and corrupts the buffer's
// padding (later releases pass the struct's alignment instead); this does
// what they do.
#pragma once

#include <cstddef>

#include <flatbuffers/flatbuffers.h>

namespace pathkd::wire {

/// A builder whose struct vectors the engine can fill in place.
class StructVectorBuilder : public flatbuffers::FlatBufferBuilder {
 public:
  using flatbuffers::FlatBufferBuilder::FlatBufferBuilder;

  /// Reserves `count` uninitialized structs; `*out` points at the first.
  template <class T>
  flatbuffers::Offset<flatbuffers::Vector<const T*>> reserve_structs(size_t count, T** out) {
    static_assert(alignof(T) <= sizeof(flatbuffers::uoffset_t));
    NotNested();
    nested = true;
    PreAlign<flatbuffers::uoffset_t>(count * sizeof(T));
    PreAlign(count * sizeof(T), alignof(T));
    buf_.make_space(count * sizeof(T));
    const flatbuffers::uoffset_t start = GetSize();
    const flatbuffers::uoffset_t end = EndVector(count);
    *out = reinterpret_cast<T*>(buf_.data_at(start));
    return flatbuffers::Offset<flatbuffers::Vector<const T*>>(end);
  }
};

}  // namespace pathkd::wire
