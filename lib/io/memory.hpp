#pragma once
/// @file memory.hpp
/// The heap of ffr's programs on transparent huge pages (docs/outputs.md "Where the time goes").
/// A run touches some 20-30 MB of fresh memory (the loop's samples, the QP, the tables it
/// writes); at 4 KB a page that is thousands of page faults, which in a virtual machine cost
/// as much as the run itself. Called first in main().
namespace ffr::io {

/// Serves every allocation below 32 MB from the main heap, grows that heap 64 MB at a time and
/// keeps what is freed (so a run reuses the pages it has touched), and asks the kernel for huge
/// pages on the heap (madvise MADV_HUGEPAGE: used where transparent huge pages are in "madvise"
/// or "always" mode, ignored otherwise). Does nothing in a sanitizer build (its allocator is not
/// malloc's). Never fails: each step is a request the system may decline.
void use_huge_page_heap();

}  // namespace ffr::io
