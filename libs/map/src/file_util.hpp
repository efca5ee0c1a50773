#pragma once
// Small file helpers shared by the map library's readers and writers (internal).

#include <string>

#include "tn/core/status.hpp"

namespace tn::map::detail {

/// The whole file as bytes. Missing file → kNotFound; a directory or an unreadable file → kIo.
Expected<std::string> read_whole_file(const std::string& path);

/// Writes `bytes` to `path` (truncating), creating no directories. Errors name the file.
Status write_whole_file(const std::string& path, const std::string& bytes);

/// Lower-case extension including the dot (".stl"), or "".
std::string lower_extension(const std::string& path);

}  // namespace tn::map::detail
