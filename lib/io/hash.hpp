#pragma once
/// @file hash.hpp
/// Content hashes recorded in every artifact for its inputs, so that a stale or edited artifact
/// can be told from a fresh one: SHA-256 (FIPS 180-4, OpenSSL's libcrypto), as 64 lower-case hex
/// digits, which any standard tool (`sha256sum`, Python's hashlib, MATLAB's Java) can check.
#include <cstddef>
#include <string>

namespace ffr::io {

/// 64 lower-case hex digits of the SHA-256 of `size` bytes at `data`.
std::string sha256_hex(const void* data, std::size_t size);
inline std::string sha256_hex(const std::string& bytes) {
  return sha256_hex(bytes.data(), bytes.size());
}

/// Hash of a file's bytes (io::read_input_file: regular files only); throws InputError if it
/// cannot be read.
std::string file_hash(const std::string& path);

/// The first 16 hex digits of a hash as a number (a cache key: e.g. a QP's structure id).
unsigned long long hash_prefix_u64(const std::string& hex);

}  // namespace ffr::io
