// Why a request failed, as the Error reply states it.
#pragma once

#include <cstdint>
#include <string>

#include "pathkd/engine.hpp"
#include "pathkd/wire/envelope.hpp"

namespace pathkd::server {

/// A refused request: what the Error reply will say.
struct Failure {
  wire::ErrorCode code = wire::ErrorCode::InvalidArgument;
  std::string message;
  int64_t element = -1;  ///< the offending element's index, or -1
};

/// An engine error as the wire states it: the same code (wire::to_wire), message
/// and element.
inline Failure failure_from(const pathkd::Error& e) {
  return {wire::to_wire(e.code()), e.what(), e.element()};
}

}  // namespace pathkd::server
