#include "io_error.hpp"

#include "pathkd/types.hpp"

namespace pathkd::io {

void throw_io_error(std::string_view name, std::string_view what) {
  std::string message(name);
  message += ": ";
  message += what;
  throw Error(ErrorCode::kIoError, message);
}

void throw_parse_error(std::string_view name, std::string_view where, std::string_view what) {
  std::string message(name);
  message += ": ";
  if (!where.empty()) {
    message += where;
    message += ": ";
  }
  message += what;
  throw Error(ErrorCode::kParseError, message);
}

}  // namespace pathkd::io
