#pragma once
// Large arrays on transparent huge pages. The hot loops walk 1M-face arrays in neighbour order; on
// 4 KiB pages most of their time went to TLB misses and page faults (perf, bench/README.md: the
// cascade 1.5x, uFND 2.2x faster on 2 MiB pages). glibc maps big malloc blocks with
// madvise(MADV_HUGEPAGE) only when its tunable glibc.malloc.hugetlb=1 is set at program start.

namespace medmesh {

// Re-executes this program once with glibc.malloc.hugetlb=1 added to GLIBC_TUNABLES, unless it is
// already there or MEDMESH_HUGE_PAGES=0. Call first in main(), before any thread starts; returns
// (and the program runs on 4 KiB pages) when the exec is not possible. The kernel's THP setting
// still decides: with "never" nothing changes.
void reexec_with_huge_page_malloc(char** argv) noexcept;

}  // namespace medmesh
