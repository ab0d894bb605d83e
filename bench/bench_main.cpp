// The benchmarks' main: the same process setup as medmeshd and the CLI (huge-page malloc), so the
// numbers are the ones the service gets; MEDMESH_HUGE_PAGES=0 runs the 4 KiB-page baseline.
#include <benchmark/benchmark.h>

#include "medmesh/huge_pages.hpp"

int main(int argc, char** argv) {
  medmesh::reexec_with_huge_page_malloc(argv);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
