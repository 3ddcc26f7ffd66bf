#include "io/memory.hpp"

#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>

namespace ffr::io {

void use_huge_page_heap() {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  return;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
  return;
#endif
#endif
  constexpr std::size_t kMb = std::size_t{1} << 20, kHuge = 2 * kMb;
  mallopt(M_MMAP_THRESHOLD, static_cast<int>(32 * kMb));
  mallopt(M_TOP_PAD, static_cast<int>(64 * kMb));
  mallopt(M_TRIM_THRESHOLD, static_cast<int>(128 * kMb));
  // Grow the heap now (one allocation past its top), then mark the new range.
  const auto before = reinterpret_cast<std::uintptr_t>(sbrk(0));
  void* volatile p = std::malloc(kMb);  // volatile: the pair is not optimised away
  std::free(p);
  const auto after = reinterpret_cast<std::uintptr_t>(sbrk(0));
  const std::uintptr_t begin = (before + kHuge - 1) / kHuge * kHuge, end = after / kHuge * kHuge;
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
}

}  // namespace ffr::io
