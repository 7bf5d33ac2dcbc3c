#include "cl_programs.hpp"

#include <cstring>

#include "embedded_kernels.hpp"
#include "pathkd/engine.hpp"

namespace pathkd::detail {

namespace {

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
  std::string source = std::string("#line 1 \"common.h.cl\"\n") + embedded_text("common.h.cl");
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
