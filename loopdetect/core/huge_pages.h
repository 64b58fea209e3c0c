// Transparent-huge-page hint for large buffers about to be filled.
//
// Where THP is in "madvise" mode (Debian's default), big std::vector / std::string buffers are
// backed by 4 KiB pages, and the first-touch page faults can dominate the cost of filling them:
// on the project's VM, ~10 us per fault, i.e. 0.4 s to fill a 150 MB buffer that takes 10 ms to
// copy into once mapped. 2 MiB pages cut the fault count 512-fold. The hint is best effort: no-op
// for small buffers, on systems without MADV_HUGEPAGE, or when the kernel refuses.
#pragma once

#include <sys/mman.h>

#include <cstddef>
#include <cstdint>

namespace loopdetect::internal {

// Call on memory that is allocated but not yet touched (e.g. right after reserve()).
inline void AdviseHugePages(const void* data, std::size_t bytes) {
#ifdef MADV_HUGEPAGE
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  if (bytes < 4 * kHuge) return;
  const std::uintptr_t start = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t begin = (start + kHuge - 1) & ~(kHuge - 1);
  const std::uintptr_t end = (start + bytes) & ~(kHuge - 1);
  if (end > begin) ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#else
  (void)data;
  (void)bytes;
#endif
}

// reserve(n) plus the hint, for a container that is empty or about to be filled.
template <typename Container>
void ReserveHuge(Container* c, std::size_t n) {
  c->reserve(n);
  AdviseHugePages(c->data(), c->capacity() * sizeof(typename Container::value_type));
}

}  // namespace loopdetect::internal
