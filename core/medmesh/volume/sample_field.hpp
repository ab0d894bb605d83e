#pragma once
// A field of float samples on a grid, allocated without the zero-fill: the loops that produce a
// field write every sample in parallel, so its pages are first touched (and cleared by the kernel)
// on the writing threads instead of by one serial memset. On a 512 x 512 CT organ's fine grid
// that fill was a serial pass over ~300 MB (bench/README.md, "The slice-aware path's memory and
// the solver's steps").
#include <memory>
#include <type_traits>
#include <utility>
#include <vector>

namespace medmesh::volume {

// std::allocator whose value-less construct default-initialises: trivial types stay uninitialised.
template <class T>
struct DefaultInitAllocator : std::allocator<T> {
  template <class U>
  struct rebind {
    using other = DefaultInitAllocator<U>;
  };
  DefaultInitAllocator() = default;
  template <class U>
  DefaultInitAllocator(const DefaultInitAllocator<U>&) noexcept {}
  template <class U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

using SampleField = std::vector<float, DefaultInitAllocator<float>>;

}  // namespace medmesh::volume
