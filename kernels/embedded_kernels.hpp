// The kernel files embedded at build time (cmake/EmbedKernels.cmake).
#pragma once

namespace pathkd::kernels {

struct EmbeddedFile {
  const char* name;  ///< file name under kernels/, e.g. "trace.cl"
  const char* text;  ///< its contents, NUL-terminated
};

/// Every embedded file, ended by {nullptr, nullptr}.
extern const EmbeddedFile kFiles[];

}  // namespace pathkd::kernels
