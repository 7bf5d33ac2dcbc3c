// Choosing an OpenCL device.
#pragma once

#include <string>

#include "cl_include.hpp"
#include "pathkd/engine.hpp"

namespace pathkd::detail {

struct ChosenDevice {
  cl::Platform platform;
  cl::Device device;
  DeviceInfo info;
};

/// Resolves a selector ("", "gpu", "cpu", "P:D", or a name substring; empty
/// means $PATHKD_DEVICE, then the first GPU, then the first CPU device).
ChosenDevice choose_device(const std::string& selector);

}  // namespace pathkd::detail
