// Mesh I/O from memory on a ~1M-face closed mesh in every format (write, read in process and
// sandboxed), plus cleaning of the STL-style soup read back.
#include <benchmark/benchmark.h>

#include <cmath>

#include "medmesh/io/mesh_io.hpp"
#include "medmesh/io/sandboxed_decode.hpp"
#include "medmesh/topology/mesh_cleaning.hpp"

namespace {

using medmesh::io::MeshFormat;

// Closed torus of 2 n m faces (n = 1000, m = 500: 1M faces), ~300 mm across, off the origin.
medmesh::Mesh torus(int n, int m) {
  medmesh::Mesh mesh;
  mesh.vertices.resize(static_cast<Eigen::Index>(n) * m, 3);
  mesh.faces.resize(2 * static_cast<Eigen::Index>(n) * m, 3);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const double u = 2 * M_PI * i / n, v = 2 * M_PI * j / m, r = 110 + 40 * std::cos(v);
      mesh.vertices.row(static_cast<Eigen::Index>(i) * m + j) << 100 + r * std::cos(u), -50 + r * std::sin(u),
          300 + 40 * std::sin(v);
    }
  Eigen::Index f = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const int a = i * m + j, b = ((i + 1) % n) * m + j, c = ((i + 1) % n) * m + (j + 1) % m, d = i * m + (j + 1) % m;
      mesh.faces.row(f++) << a, b, c;
      mesh.faces.row(f++) << a, c, d;
    }
  return mesh;
}

const medmesh::Mesh& mesh_1m() {
  static const medmesh::Mesh mesh = torus(1000, 500);
  return mesh;
}

struct Variant {
  const char* name;
  MeshFormat format;
  bool binary;
};
constexpr Variant kVariants[] = {{"ply_binary", MeshFormat::Ply, true}, {"ply_ascii", MeshFormat::Ply, false},
                                 {"stl_binary", MeshFormat::Stl, true}, {"stl_ascii", MeshFormat::Stl, false},
                                 {"obj", MeshFormat::Obj, false},       {"off", MeshFormat::Off, false},
                                 {"drc_16bit", MeshFormat::Draco, true}};

std::vector<std::uint8_t> encoded(const Variant& v) {
  medmesh::io::MeshWriteOptions o;
  o.binary = v.binary;
  return medmesh::io::write_mesh(mesh_1m(), v.format, o);
}

void BM_Write(benchmark::State& state) {
  const Variant& v = kVariants[state.range(0)];
  state.SetLabel(v.name);
  medmesh::io::MeshWriteOptions o;
  o.binary = v.binary;
  std::size_t bytes = 0;
  for (auto _ : state) bytes = medmesh::io::write_mesh(mesh_1m(), v.format, o).size();
  state.counters["MB"] = static_cast<double>(bytes) / 1e6;
}

void BM_Read(benchmark::State& state) {
  const Variant& v = kVariants[state.range(0)];
  const bool sandboxed = state.range(1) != 0;
  state.SetLabel(std::string(v.name) + (sandboxed ? " sandboxed" : " in-process"));
  const auto bytes = encoded(v);
  for (auto _ : state)
    benchmark::DoNotOptimize(
        medmesh::io::read_mesh(bytes, v.format, {}, medmesh::io::DecodeOptions{.sandboxed = sandboxed}));
  state.counters["faces"] = static_cast<double>(mesh_1m().num_faces());
}

// The sandbox's hand-back alone: the child decodes nothing, it copies a ready 1M-face mesh into
// fresh memory as a decoder's result would be. Arg 0 reads it out of the child's memory, 1 through
// the pipe (detail::set_child_memory_reads); the rest is fork, that copy and teardown. (Returning
// the parent's own pages, shared copy-on-write, made process_vm_readv slower than the pipe here.)
void BM_SandboxHandBack(benchmark::State& state) {
  const bool pipe = state.range(0) != 0;
  state.SetLabel(pipe ? "pipe" : "child memory");
  static const medmesh::Mesh ready = mesh_1m();
  const bool before = medmesh::detail::set_child_memory_reads(!pipe);
  for (auto _ : state)
    benchmark::DoNotOptimize(medmesh::io::sandboxed_decode([] { return medmesh::Mesh(ready); }, {}, "bench"));
  medmesh::detail::set_child_memory_reads(before);
}

void BM_CleanStlSoup(benchmark::State& state) {
  const auto bytes = encoded(kVariants[2]);
  const medmesh::Mesh read = medmesh::io::read_mesh(bytes, MeshFormat::Stl);
  for (auto _ : state) {
    state.PauseTiming();
    medmesh::Mesh m = read;
    state.ResumeTiming();
    benchmark::DoNotOptimize(medmesh::topology::clean_mesh(m));
  }
}

void all_variants(benchmark::internal::Benchmark* b) {
  for (int i = 0; i < static_cast<int>(std::size(kVariants)); ++i) b->Args({i, 0});
}
void all_variants_both_modes(benchmark::internal::Benchmark* b) {
  for (int i = 0; i < static_cast<int>(std::size(kVariants)); ++i) b->Args({i, 0})->Args({i, 1});
}

}  // namespace

BENCHMARK(BM_Write)
    ->Apply(all_variants)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_Read)
    ->Apply(all_variants_both_modes)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_SandboxHandBack)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_CleanStlSoup)->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(3)->ReportAggregatesOnly(true);
