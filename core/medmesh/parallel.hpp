#pragma once
// The one parallel-loop mechanism of the project: TBB. The service bounds every request with a
// tbb::task_arena sized to its worker share, so loops here never oversubscribe the pool.
#include <cstddef>
#include <utility>

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

namespace medmesh {

// How many threads all parallel loops of the process may use together: `wanted`, or 1 in a
// ThreadSanitizer build (CMakeLists.txt: TSan cannot see TBB's joins). Programs hold one of these
// for their lifetime.
inline tbb::global_control parallelism_limit(std::size_t wanted) {
#ifdef MEDMESH_TBB_SERIAL
  wanted = 1;
#endif
  return tbb::global_control(tbb::global_control::max_allowed_parallelism, wanted);
}

// Calls body(i) for i in [0, n). Grain keeps tiny meshes on one thread.
template <class Body>
void parallel_for(std::size_t n, Body&& body, std::size_t grain = 2048) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) body(i);
  });
}

// Runs a() and b() at the same time (two independent halves of one stage).
template <class A, class B>
void parallel_invoke(A&& a, B&& b) {
  tbb::parallel_invoke(std::forward<A>(a), std::forward<B>(b));
}

}  // namespace medmesh
