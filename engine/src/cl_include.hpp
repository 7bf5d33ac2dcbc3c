// The one place the OpenCL C++ bindings are included, with the settings the
// engine builds them with (see engine/CMakeLists.txt).
#pragma once

#include <CL/opencl.hpp>
#include <string>

namespace pathkd::detail {

/// Symbolic name of an OpenCL status code, e.g. "CL_OUT_OF_RESOURCES".
const char* cl_status_name(cl_int status);

/// Converts the bindings' exception into pathkd::Error naming the failed call.
[[noreturn]] void rethrow_cl_error(const cl::Error& e, const std::string& context);

}  // namespace pathkd::detail
