#include "cl_programs.hpp"

#include <cstring>

#include "device_types.hpp"
#include "embedded_kernels.hpp"
#include "pathkd/engine.hpp"
#include "top_level.hpp"

namespace pathkd::detail {

namespace {

/// The numbers host and kernels must agree on (work per work-item, header
/// words, record sizes), defined for every program from the host's own
/// constants: copied into the kernel files by hand, a change on one side
/// alone would silently launch the wrong number of work-items.
std::string host_constants() {
  std::string text;
  const auto define = [&text](const char* name, uint32_t value) {
    text += std::string("#define ") + name + " " + std::to_string(value) + "u\n";
  };
  define("kMortonChunk", kMortonChunk);
  define("kMortonTables", kMortonTables);
  define("kRunChunk", kRunChunk);
  define("kScatterChunk", kScatterChunk);
  define("kLeafSearch", kLeafSearch);
  define("kRegionBlock", kRegionBlock);
  define("kBoxChunk", kBoxChunk);
  define("kInstanceWords", kInstanceWords);
  define("kHeaderLeaves", kHeaderLeaves);
  define("kHeaderRoot", kHeaderRoot);
  define("kHeaderWideNodes", kHeaderWideNodes);
  define("kHeaderOversized", kHeaderOversized);
  define("kHeaderMaxDepth", kHeaderMaxDepth);
  define("kHeaderNodes", kHeaderNodes);
  define("kHeaderLeafCount", kHeaderLeafCount);
  define("kHeaderLongRun", kHeaderLongRun);
  define("kHeaderSubCodes", kHeaderSubCodes);
  define("kHeaderMaybeLongRuns", kHeaderMaybeLongRuns);
  define("kHeaderWords", kHeaderWords);
  return text;
}

const char* embedded_text(const std::string& name) {
  for (const kernels::EmbeddedFile* f = kernels::kFiles; f->name; ++f) {
    if (name == f->name) return f->text;
  }
  throw Error(ErrorCode::kDeviceError, "kernel file " + name + " is not embedded in this binary");
}

}  // namespace

ProgramCache::ProgramCache(cl::Context context, cl::Device device)
    : context_(std::move(context)), device_(std::move(device)) {}

cl::Program ProgramCache::get(const std::vector<std::string>& files, const std::string& options) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto key = std::make_pair(files, options);
  if (auto it = programs_.find(key); it != programs_.end()) return it->second;
  // #line keeps compiler messages pointing at the real file and line.
  std::string source = std::string("#line 1 \"host-constants\"\n") + host_constants() +
                       "#line 1 \"common.h.cl\"\n" + embedded_text("common.h.cl");
  std::string file;  // for messages
  for (const std::string& f : files) {
    source += "\n#line 1 \"" + f + "\"\n" + embedded_text(f);
    file += (file.empty() ? "" : "+") + f;
  }
  cl::Program program;
  try {
    program = cl::Program(context_, source);
  } catch (const cl::Error& e) {
    rethrow_cl_error(e, "creating program " + file);
  }
  cl_int status = CL_SUCCESS;
  try {
    status = program.build({device_}, options.c_str());
  } catch (const cl::Error& e) {
    status = e.err();
  }
  if (status != CL_SUCCESS) {
    std::string log;
    try {
      log = program.getBuildInfo<CL_PROGRAM_BUILD_LOG>(device_);
    } catch (const cl::Error&) {
      log = "(no build log)";
    }
    throw Error(ErrorCode::kDeviceError, "building kernels/" + file + " (options '" + options +
                                             "') failed with " + cl_status_name(status) +
                                             "; build log:\n" + log);
  }
  programs_.emplace(key, program);
  return program;
}

}  // namespace pathkd::detail
