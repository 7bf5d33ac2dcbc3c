#include "cl_device.hpp"

#include <algorithm>
#include <cstdlib>
#include <vector>

namespace pathkd::detail {

const char* cl_status_name(cl_int status) {
  switch (status) {
#define PATHKD_CASE(name) \
  case name:              \
    return #name;
    PATHKD_CASE(CL_SUCCESS)
    PATHKD_CASE(CL_DEVICE_NOT_FOUND)
    PATHKD_CASE(CL_DEVICE_NOT_AVAILABLE)
    PATHKD_CASE(CL_COMPILER_NOT_AVAILABLE)
    PATHKD_CASE(CL_MEM_OBJECT_ALLOCATION_FAILURE)
    PATHKD_CASE(CL_OUT_OF_RESOURCES)
    PATHKD_CASE(CL_OUT_OF_HOST_MEMORY)
    PATHKD_CASE(CL_BUILD_PROGRAM_FAILURE)
    PATHKD_CASE(CL_INVALID_VALUE)
    PATHKD_CASE(CL_INVALID_DEVICE)
    PATHKD_CASE(CL_INVALID_CONTEXT)
    PATHKD_CASE(CL_INVALID_COMMAND_QUEUE)
    PATHKD_CASE(CL_INVALID_MEM_OBJECT)
    PATHKD_CASE(CL_INVALID_BUFFER_SIZE)
    PATHKD_CASE(CL_INVALID_PROGRAM)
    PATHKD_CASE(CL_INVALID_PROGRAM_EXECUTABLE)
    PATHKD_CASE(CL_INVALID_KERNEL_NAME)
    PATHKD_CASE(CL_INVALID_KERNEL)
    PATHKD_CASE(CL_INVALID_ARG_INDEX)
    PATHKD_CASE(CL_INVALID_ARG_VALUE)
    PATHKD_CASE(CL_INVALID_ARG_SIZE)
    PATHKD_CASE(CL_INVALID_KERNEL_ARGS)
    PATHKD_CASE(CL_INVALID_WORK_DIMENSION)
    PATHKD_CASE(CL_INVALID_WORK_GROUP_SIZE)
    PATHKD_CASE(CL_INVALID_WORK_ITEM_SIZE)
    PATHKD_CASE(CL_INVALID_GLOBAL_WORK_SIZE)
    PATHKD_CASE(CL_INVALID_EVENT)
    PATHKD_CASE(CL_INVALID_OPERATION)
    PATHKD_CASE(CL_PLATFORM_NOT_FOUND_KHR)
#undef PATHKD_CASE
    default:
      return "unknown OpenCL status";
  }
}

void rethrow_cl_error(const cl::Error& e, const std::string& context) {
  // Running out of device or host memory is a limit, not a broken device: the
  // server refuses the request (LimitExceeded) and goes on serving.
  const bool out_of_memory = e.err() == CL_OUT_OF_RESOURCES ||
                             e.err() == CL_MEM_OBJECT_ALLOCATION_FAILURE ||
                             e.err() == CL_OUT_OF_HOST_MEMORY;
  throw Error(out_of_memory ? ErrorCode::kLimitExceeded : ErrorCode::kDeviceError,
              context + ": OpenCL call " + e.what() + " failed with " + cl_status_name(e.err()) +
                  " (" + std::to_string(e.err()) + ")");
}

namespace {

struct Candidate {
  cl::Platform platform;
  cl::Device device;
  DeviceInfo info;
  size_t platform_index;
  size_t device_index;
};

std::vector<Candidate> enumerate() {
  std::vector<Candidate> out;
  std::vector<cl::Platform> platforms;
  try {
    cl::Platform::get(&platforms);
  } catch (const cl::Error&) {
    return out;  // no ICD installed: no platforms
  }
  for (size_t p = 0; p < platforms.size(); ++p) {
    std::vector<cl::Device> devices;
    try {
      platforms[p].getDevices(CL_DEVICE_TYPE_ALL, &devices);
    } catch (const cl::Error&) {
      continue;
    }
    for (size_t d = 0; d < devices.size(); ++d) {
      DeviceInfo info;
      info.platform = platforms[p].getInfo<CL_PLATFORM_NAME>();
      info.name = devices[d].getInfo<CL_DEVICE_NAME>();
      info.is_gpu = (devices[d].getInfo<CL_DEVICE_TYPE>() & CL_DEVICE_TYPE_GPU) != 0;
      info.has_fp64 =
          devices[d].getInfo<CL_DEVICE_EXTENSIONS>().find("cl_khr_fp64") != std::string::npos;
      info.global_mem_bytes = devices[d].getInfo<CL_DEVICE_GLOBAL_MEM_SIZE>();
      out.push_back({platforms[p], devices[d], info, p, d});
    }
  }
  return out;
}

std::string describe(const std::vector<Candidate>& all) {
  std::string s;
  for (const auto& c : all) {
    s += "\n  " + std::to_string(c.platform_index) + ":" + std::to_string(c.device_index) + " " +
         c.info.name + " (" + c.info.platform + (c.info.is_gpu ? ", GPU)" : ")");
  }
  return s.empty() ? std::string("\n  (none: is an OpenCL ICD such as pocl-opencl-icd installed?)")
                   : s;
}

}  // namespace

ChosenDevice choose_device(const std::string& requested) {
  std::string selector = requested;
  if (selector.empty()) {
    if (const char* env = std::getenv("PATHKD_DEVICE")) selector = env;
  }
  const std::vector<Candidate> all = enumerate();
  auto pick = [](const Candidate& c) { return ChosenDevice{c.platform, c.device, c.info}; };
  auto first_where = [&](auto pred) -> const Candidate* {
    auto it = std::find_if(all.begin(), all.end(), pred);
    return it == all.end() ? nullptr : &*it;
  };
  const Candidate* found = nullptr;
  if (selector.empty()) {
    found = first_where([](const Candidate& c) { return c.info.is_gpu; });
    if (!found)
      found = first_where([](const Candidate& c) {
        return (c.device.getInfo<CL_DEVICE_TYPE>() & CL_DEVICE_TYPE_CPU) != 0;
      });
    if (!found && !all.empty()) found = &all.front();
  } else if (selector == "gpu") {
    found = first_where([](const Candidate& c) { return c.info.is_gpu; });
  } else if (selector == "cpu") {
    found = first_where([](const Candidate& c) {
      return (c.device.getInfo<CL_DEVICE_TYPE>() & CL_DEVICE_TYPE_CPU) != 0;
    });
  } else if (size_t colon = selector.find(':');
             colon != std::string::npos &&
             selector.find_first_not_of("0123456789:") == std::string::npos) {
    size_t p = std::stoul(selector.substr(0, colon)), d = std::stoul(selector.substr(colon + 1));
    found = first_where(
        [&](const Candidate& c) { return c.platform_index == p && c.device_index == d; });
  } else {
    found = first_where(
        [&](const Candidate& c) { return c.info.name.find(selector) != std::string::npos; });
  }
  if (!found) {
    throw Error(ErrorCode::kNotFound, "no OpenCL device matches '" +
                                          (selector.empty() ? std::string("default") : selector) +
                                          "'; devices:" + describe(all));
  }
  return pick(*found);
}

}  // namespace pathkd::detail

namespace pathkd {

std::vector<DeviceInfo> Engine::list_devices() {
  std::vector<DeviceInfo> out;
  for (const auto& c : detail::enumerate()) out.push_back(c.info);
  return out;
}

}  // namespace pathkd
