#pragma once
/// @file hash.hpp
/// Content hash recorded in every artifact for its inputs, so that a stale artifact can be told
/// from a fresh one. FNV-1a, 64 bit: not cryptographic; it detects edits, not tampering.
#include <string>

namespace ffr::io {

/// 16 lower-case hex digits of the FNV-1a 64-bit hash of `bytes`.
std::string fnv1a64_hex(const std::string& bytes);

/// Hash of a file's bytes (io::read_input_file: regular files only); throws InputError if it
/// cannot be read.
std::string file_hash(const std::string& path);

}  // namespace ffr::io
