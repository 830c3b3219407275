#pragma once
// Crash-safe file replacement for files that must survive (keys, taught poses,
// calibrations): a reader sees either the old file or the whole new one, never a
// half-written one. Not real-time safe.

#include <filesystem>
#include <string_view>

namespace vvs {

// Writes `contents` to a temporary file in the target's folder with permissions
// `mode`, fsyncs it, renames it over `target` and fsyncs the folder.
// Throws std::system_error naming the path on any failure; the target is untouched then.
void write_file_atomically(const std::filesystem::path& target, std::string_view contents,
                           unsigned mode = 0644);

}  // namespace vvs
