// The sandboxed decode: a Draco bomb (header claiming 715M faces; the decoder of libdraco 1.5.5
// allocates tens of GB for it, like the 61-byte PoC of google/draco#1169) fails within seconds
// while this process stays small; timeouts, crashes and child errors come back as Errors.
// AddressSanitizer cannot run under RLIMIT_AS (its shadow memory reserves terabytes of address
// space), so the memory-capped cases skip in ASan builds (sandbox_caps_memory() is false there).
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <fstream>
#include <thread>

#include "medmesh/error.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/io/sandboxed_decode.hpp"
#include "test_support.hpp"

namespace medmesh::io {
namespace {

using Clock = std::chrono::steady_clock;

// Peak resident set of this process (VmHWM), bytes.
std::uint64_t peak_rss() {
  std::ifstream status("/proc/self/status");
  std::string key;
  std::uint64_t kb = 0;
  while (status >> key)
    if (key == "VmHWM:") return (status >> kb, kb * 1024);
  return 0;
}

void append_varint(std::vector<std::uint8_t>& out, std::uint64_t v) {
  do {
    out.push_back(static_cast<std::uint8_t>((v & 0x7f) | (v > 0x7f ? 0x80 : 0)));
    v >>= 7;
  } while (v);
}

// A valid Edgebreaker tetrahedron whose connectivity header is rewritten to claim 50 M faces and
// encoded symbols: within the default face limit, so the header check lets it through, but the
// corner table Draco sizes from these counts before it reads a symbol (150 M corners) is over the
// test's 512 MiB decode cap. Counts over the face limit never reach Draco (io_malformed_test).
std::vector<std::uint8_t> draco_bomb() {
  const auto tet = write_mesh(test::icosphere(1.0, 0), MeshFormat::Draco);
  // "DRACO", version 2.2, mesh, Edgebreaker, flags(2), traversal type, then varints:
  // vertices, faces, attribute-data count (byte), symbols, split symbols.
  std::size_t at = 12;
  auto skip_varint = [&] {
    while (tet.at(at) & 0x80) ++at;
    ++at;
  };
  skip_varint();  // vertices
  skip_varint();  // faces
  const std::uint8_t attribute_data = tet.at(at++);
  skip_varint();  // symbols
  skip_varint();  // split symbols
  std::vector<std::uint8_t> bomb(tet.begin(), tet.begin() + 12);
  const std::uint64_t faces = 50'000'000;
  append_varint(bomb, 1'000'000);
  append_varint(bomb, faces);
  bomb.push_back(attribute_data);
  append_varint(bomb, faces);
  append_varint(bomb, 0);
  bomb.insert(bomb.end(), tet.begin() + static_cast<std::ptrdiff_t>(at), tet.end());
  return bomb;
}

TEST(IoSandbox, DracoBombFailsFastAndSmall) {
  if (!sandbox_caps_memory()) GTEST_SKIP() << "RLIMIT_AS is not applied under AddressSanitizer or ThreadSanitizer";
  const auto bomb = draco_bomb();
  ASSERT_LT(bomb.size(), 200u);
  InputLimits limits;
  limits.max_decode_memory_bytes = 512ull << 20;
  const auto start = Clock::now();
  try {
    read_mesh(bomb, std::nullopt, limits);
    ADD_FAILURE() << "the bomb decoded";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::TooLarge) << e.what();
    EXPECT_NE(std::string(e.what()).find("memory"), std::string::npos) << e.what();
  }
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - start).count(), 5.0);
  EXPECT_LT(peak_rss(), 300ull << 20);
}

TEST(IoSandbox, TimeoutKillsTheChild) {
  InputLimits limits;
  limits.decode_timeout_seconds = 0.5;
  const auto start = Clock::now();
  try {
    sandboxed_decode(
        []() -> Mesh {
          for (;;) std::this_thread::sleep_for(std::chrono::seconds(1));
        },
        limits, "test");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::TooLarge);
    EXPECT_NE(std::string(e.what()).find("wall-clock"), std::string::npos) << e.what();
  }
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - start).count(), 3.0);
}

TEST(IoSandbox, CrashesBecomeInvalidInput) {
  for (int sig : {SIGSEGV, SIGABRT}) {
    try {
      sandboxed_decode(
          [sig]() -> Mesh {
            std::raise(sig);
            return {};
          },
          {}, "test");
      ADD_FAILURE();
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::InvalidInput);
      // "died with signal N"; under ASan its SEGV handler exits with status 1 instead.
      EXPECT_NE(std::string(e.what()).find("decoder"), std::string::npos) << e.what();
    }
  }
}

TEST(IoSandbox, OutOfMemoryBecomesTooLarge) {
  if (!sandbox_caps_memory()) GTEST_SKIP() << "RLIMIT_AS is not applied under AddressSanitizer or ThreadSanitizer";
  InputLimits limits;
  limits.max_decode_memory_bytes = 256ull << 20;
  try {
    sandboxed_decode(
        []() -> Mesh {
          std::vector<char> huge(1ull << 32, 1);
          return {};
        },
        limits, "test");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::TooLarge) << e.what();
  }
}

TEST(IoSandbox, ChildErrorsKeepKindAndMessage) {
  try {
    sandboxed_decode([]() -> Mesh { throw Error(ErrorKind::Unusable, "nothing to see"); }, {}, "test");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Unusable);
    EXPECT_STREQ(e.what(), "nothing to see");
  }
}

TEST(IoSandbox, LargeMeshCrossesThePipeIntact) {
  const Mesh mesh = test::icosphere(50.0, 6);  // 40962 vertices: far more than a pipe buffer
  const Mesh back = sandboxed_decode([&] { return mesh; }, {}, "test");
  EXPECT_EQ(back.vertices, mesh.vertices);
  EXPECT_EQ(back.faces, mesh.faces);
  InputLimits small;
  small.max_faces = 1000;
  EXPECT_THROW(sandboxed_decode([&] { return mesh; }, small, "test"), Error);
}

// A result of `n` ints whose writer can die half-way (SIGSEGV after the first half).
struct Ints {
  std::vector<std::int32_t> values;
  bool die_half_way = false;
};
constexpr SandboxCodec<Ints> kIntsCodec{[](SandboxSink& sink, const Ints& v) {
                                          sink.value(std::uint64_t{v.values.size()});
                                          const std::size_t half = v.values.size() / 2;
                                          sink.write(v.values.data(), half * 4);
                                          if (v.die_half_way) std::raise(SIGSEGV);
                                          sink.write(v.values.data() + half, (v.values.size() - half) * 4);
                                        },
                                        [](SandboxReader& r, const InputLimits& limits) {
                                          Ints v;
                                          v.values.resize(r.count(limits.max_faces, 4));
                                          r.read(v.values.data(), v.values.size() * 4);
                                          return v;
                                        }};

TEST(IoSandbox, ResultStreamsIntoPlaceAndAChildDyingMidResultIsACrash) {
  const std::vector<std::int32_t> values = [] {
    std::vector<std::int32_t> v(3'000'000);  // 12 MB: a dozen pipe buffers
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<std::int32_t>(i * 2654435761u);
    return v;
  }();
  const Ints back = run_sandboxed<Ints>([&] { return Ints{values}; }, kIntsCodec, {}, 1u << 26, "test");
  EXPECT_EQ(back.values, values);
  try {
    run_sandboxed<Ints>([&] { return Ints{values, true}; }, kIntsCodec, {}, 1u << 26, "test");
    ADD_FAILURE() << "a half result was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::InvalidInput);
    // SIGSEGV itself, or SIGABRT where AddressSanitizer's handler reports it first.
    EXPECT_NE(std::string(e.what()).find("died with signal"), std::string::npos) << e.what();
  }
}

TEST(IoSandbox, ChildMemoryReadsAndThePipeHandBackTheSameResult) {
  std::vector<std::int32_t> values(2'500'000);
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = static_cast<std::int32_t>(i * 40503u + 7);
  const Ints direct = run_sandboxed<Ints>([&] { return Ints{values}; }, kIntsCodec, {}, 1u << 26, "test");
  const bool memory_reads = detail::set_child_memory_reads(false);
  const Ints streamed = run_sandboxed<Ints>([&] { return Ints{values}; }, kIntsCodec, {}, 1u << 26, "test");
  detail::set_child_memory_reads(memory_reads);
  EXPECT_EQ(direct.values, values);
  EXPECT_EQ(streamed.values, values);
  // A container whose seccomp profile predates process_vm_readv's allowance refuses it.
  if (!memory_reads) GTEST_SKIP() << "this kernel refused process_vm_readv: both results came through the pipe";
}

// A writer that describes its result in more pieces than a reply may hold.
constexpr SandboxCodec<Ints> kScatteredCodec{[](SandboxSink& sink, const Ints& v) {
                                               sink.value(std::uint64_t{v.values.size()});
                                               for (std::size_t i = 0; i < v.values.size(); i += 1024)
                                                 sink.write(v.values.data() + i, 4096);
                                             },
                                             kIntsCodec.read};

TEST(IoSandbox, AResultInTooManyPiecesIsRefused) {
  const std::vector<std::int32_t> values(1024 * 70'000, 3);  // 70,000 pieces of 4 KiB
  try {
    run_sandboxed<Ints>([&] { return Ints{values}; }, kScatteredCodec, {}, 1u << 30, "test");
    ADD_FAILURE() << "a result in 70,000 pieces was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Internal);
    EXPECT_NE(std::string(e.what()).find("too many pieces"), std::string::npos) << e.what();
  }
}

TEST(IoSandbox, ACountOverTheLimitsIsRefusedWhileTheChildStillWrites) {
  // The announced size is within the byte limit, the count is not: the reader refuses it at once,
  // with most of the 12 MB still in the child; the child is killed, not waited for, and the error
  // is the refusal, not the kill.
  InputLimits limits;
  limits.max_faces = 1000;
  const std::vector<std::int32_t> values(3'000'000, 7);
  const auto start = Clock::now();
  try {
    run_sandboxed<Ints>([&] { return Ints{values}; }, kIntsCodec, limits, 1u << 26, "test");
    ADD_FAILURE() << "an over-limit count was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Internal);
    EXPECT_NE(std::string(e.what()).find("count over the limits"), std::string::npos) << e.what();
  }
  EXPECT_LT(Clock::now() - start, std::chrono::seconds(5));
}

}  // namespace
}  // namespace medmesh::io
