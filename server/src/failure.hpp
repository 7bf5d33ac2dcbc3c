// Why a request failed, as the Error reply states it.
#pragma once

#include <cstdint>
#include <string>

#include "pathkd/engine.hpp"
#include "pathkd/wire/pathkd_generated.h"

namespace pathkd::server {

/// A refused request: what the Error reply will say.
struct Failure {
  wire::ErrorCode code = wire::ErrorCode::InvalidArgument;
  std::string message;
  int64_t element = -1;  ///< the offending element's index, or -1
};

/// The engine's codes are the wire's codes 1..6 (pathkd::ErrorCode is stable).
inline Failure failure_from(const pathkd::Error& e) {
  return {wire::ErrorCode(uint32_t(e.code())), e.what(), e.element()};
}

}  // namespace pathkd::server
