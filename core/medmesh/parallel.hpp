#pragma once
// The one parallel-loop mechanism of the project: TBB. The service bounds every request with a
// tbb::task_arena sized to its worker share, so loops here never oversubscribe the pool.
#include <cstddef>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace medmesh {

// Calls body(i) for i in [0, n). Grain keeps tiny meshes on one thread.
template <class Body>
void parallel_for(std::size_t n, Body&& body, std::size_t grain = 2048) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) body(i);
  });
}

}  // namespace medmesh
