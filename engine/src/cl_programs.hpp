// Programs built from the embedded kernel files, once per (file, options) per
// engine, and reused by every scene and frame.
#pragma once

#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "cl_include.hpp"

namespace pathkd::detail {

class ProgramCache {
 public:
  ProgramCache(cl::Context context, cl::Device device);
  /// The built program of kernels/<files...> in order, common.h.cl prepended.
  /// Throws Error(kDeviceError) carrying the compiler's build log on failure.
  cl::Program get(const std::vector<std::string>& files, const std::string& options = "");
  cl::Program get(const std::string& file, const std::string& options = "") {
    return get(std::vector<std::string>{file}, options);
  }

 private:
  cl::Context context_;
  cl::Device device_;
  std::mutex mutex_;
  std::map<std::pair<std::vector<std::string>, std::string>, cl::Program> programs_;
};

}  // namespace pathkd::detail
