#include "io/hash.hpp"

#include <openssl/evp.h>

#include "io/errors.hpp"
#include "io/json_reader.hpp"

namespace ffr::io {

std::string sha256_hex(const void* data, std::size_t size) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (EVP_Digest(data, size, digest, &length, EVP_sha256(), nullptr) != 1 || length != 32)
    throw RuntimeError("SHA-256: OpenSSL's EVP_Digest failed");
  static const char* const kHex = "0123456789abcdef";
  std::string out(64, '0');
  for (unsigned int i = 0; i < 32; ++i) {
    out[2 * i] = kHex[digest[i] >> 4];
    out[2 * i + 1] = kHex[digest[i] & 15];
  }
  return out;
}

std::string file_hash(const std::string& path) {
  return sha256_hex(read_input_file(path, "a regular file"));
}

unsigned long long hash_prefix_u64(const std::string& hex) {
  return std::stoull(hex.substr(0, 16), nullptr, 16);
}

}  // namespace ffr::io
