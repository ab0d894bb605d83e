#pragma once
// Progress of a sub-stage (e.g. the vertex update inside a two-stage denoiser) mapped onto
// [begin, end] of its caller's progress; cancellation propagates because report() throws.
#include "medmesh/progress.hpp"

namespace medmesh::filters {

// The returned Progress refers to `parent`: use it only while `parent` is alive.
inline Progress sub_progress(const Progress& parent, double begin, double end) {
  return Progress([&parent, begin, end](std::string_view stage, double fraction) {
    parent.report(stage, begin + (end - begin) * fraction);
    return true;
  });
}

}  // namespace medmesh::filters
