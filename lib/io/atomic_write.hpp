#pragma once
/// @file atomic_write.hpp
/// Every output of ffr is written atomically: to a temporary file in the same folder, flushed,
/// then renamed over the target, so that a failed or interrupted run leaves either the previous
/// file or the complete new one, never half a file. SIGINT and SIGTERM are held while a file is
/// written (io/interrupt.hpp), so an interrupt never leaves a temporary file behind.
#include <string>

namespace ffr::io {

/// Writes `content` to `path` atomically. Throws InputError if the folder does not exist or is
/// not writable (the message names the path).
void write_file_atomic(const std::string& path, const std::string& content);

/// Removes `path` if it exists (a stale member of a multi-file output); throws RuntimeError if it
/// exists and cannot be removed.
void remove_file_if_exists(const std::string& path);

/// Creates `dir` (and parents) if missing; throws InputError if it cannot, or if it is a file.
void ensure_directory(const std::string& dir);

}  // namespace ffr::io
