#include "io/hash.hpp"

#include <cstdint>
#include <cstdio>

#include "io/errors.hpp"
#include "io/json_reader.hpp"

namespace ffr::io {

std::string fnv1a64_hex(const std::string& bytes) {
  std::uint64_t h = 14695981039346656037ULL;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  char out[17];
  std::snprintf(out, sizeof(out), "%016llx", static_cast<unsigned long long>(h));
  return out;
}

std::string file_hash(const std::string& path) {
  return fnv1a64_hex(read_input_file(path, "a regular file"));
}

}  // namespace ffr::io
