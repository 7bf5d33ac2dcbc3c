// The two ways a mesh file fails, phrased the same way by every reader:
// "NAME: WHERE: WHAT", WHERE being a line ("line 12") or an element.
#pragma once

#include <string>
#include <string_view>

namespace pathkd::io {

/// The file could not be read (missing, unreadable, too large).
[[noreturn]] void throw_io_error(std::string_view name, std::string_view what);

/// The bytes were read but do not form a valid file of their format.
[[noreturn]] void throw_parse_error(std::string_view name, std::string_view where,
                                    std::string_view what);

}  // namespace pathkd::io
