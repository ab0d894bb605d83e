// Volume decoding: NIfTI-1/-2 round trips for every label type, sform/qform/pixdim geometry,
// NRRD raw/gzip/4-D segmentations in LPS, and refusal of lying, truncated or oversized input.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cstring>
#include <fstream>
#include <random>

#include "medmesh/error.hpp"
#include "medmesh/volume/marching_cubes.hpp"
#include "medmesh/volume/volume_io.hpp"
#include "test_support.hpp"

namespace {
using medmesh::ErrorKind;
using medmesh::MaskVolume;
using medmesh::VoxelType;
using medmesh::volume::NiftiWriteOptions;

std::vector<std::uint8_t> file_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

std::vector<std::uint8_t> gzip(std::span<const std::uint8_t> data) {
  z_stream zs{};
  deflateInit2(&zs, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY);
  std::vector<std::uint8_t> out(deflateBound(&zs, static_cast<uLong>(data.size())) + 64);
  zs.next_in = const_cast<Bytef*>(data.data());
  zs.avail_in = static_cast<uInt>(data.size());
  zs.next_out = out.data();
  zs.avail_out = static_cast<uInt>(out.size());
  deflate(&zs, Z_FINISH);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}

Eigen::Matrix4d oblique_affine() {
  Eigen::Matrix4d a = Eigen::Matrix4d::Identity();
  a.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix() *
                            Eigen::Vector3d(0.8, 0.9, 2.5).asDiagonal();
  a.block<3, 1>(0, 3) << -100.5, 20.25, 33.0;
  return a;
}

MaskVolume test_volume(std::int32_t max_label) {
  MaskVolume v;
  v.dims = {7, 5, 4};
  v.voxel_to_world = oblique_affine();
  v.frame = medmesh::WorldFrame::RAS;
  v.labels.resize(v.num_voxels());
  for (std::size_t n = 0; n < v.labels.size(); ++n)
    v.labels[n] = static_cast<std::int32_t>((n * 7919) % (max_label + 1));
  return v;
}

TEST(NiftiIo, RoundTripsEveryLabelTypeAsNiiAndNiiGz) {
  const struct {
    VoxelType type;
    std::int32_t max;
  } cases[] = {{VoxelType::UInt8, 255},
               {VoxelType::Int16, 32000},
               {VoxelType::UInt16, 65535},
               {VoxelType::Int32, 2000000},
               {VoxelType::Float32, 1000}};
  for (const auto& c : cases)
    for (const char* ext : {".nii", ".nii.gz"}) {
      SCOPED_TRACE(std::string(medmesh::to_string(c.type)) + ext);
      const MaskVolume v = test_volume(c.max);
      const auto path = medmesh::test::temp_dir() / (std::string("rt_") + medmesh::to_string(c.type) + ext);
      medmesh::volume::NiftiWriteOptions o;
      o.type = c.type;
      medmesh::volume::write_nifti_file(v, path, o);
      const MaskVolume r = medmesh::volume::read_volume_file(path);
      EXPECT_EQ(r.dims, v.dims);
      EXPECT_EQ(r.labels, v.labels);
      EXPECT_EQ(r.source_type, c.type);
      EXPECT_EQ(r.frame, medmesh::WorldFrame::RAS);
      EXPECT_LT((r.voxel_to_world - v.voxel_to_world).cwiseAbs().maxCoeff(), 1e-4);  // sform holds floats
    }
}

TEST(NiftiIo, WorldCoordinatesOfAVoxelCentreFollowSformThenQformThenPixdim) {
  const MaskVolume v = test_volume(3);
  const Eigen::Vector4d voxel(3, 2, 1, 1);
  const Eigen::Vector3d expected = (v.voxel_to_world * voxel).head<3>();
  for (int mode = 0; mode < 3; ++mode) {
    medmesh::volume::NiftiWriteOptions o;
    o.sform = mode == 0;
    o.qform = mode <= 1;
    const auto path = medmesh::test::temp_dir() / ("geom" + std::to_string(mode) + ".nii");
    medmesh::volume::write_nifti_file(v, path, o);
    const MaskVolume r = medmesh::volume::read_volume_file(path);
    const Eigen::Vector3d world = (r.voxel_to_world * voxel).head<3>();
    if (mode < 2) {
      EXPECT_LT((world - expected).norm(), 1e-3) << "mode " << mode;  // sform, or qform (rotation + offset)
    } else {
      EXPECT_LT((world - Eigen::Vector3d(3 * 0.8, 2 * 0.9, 1 * 2.5)).norm(), 1e-5);  // pixdim only
    }
    EXPECT_NEAR(r.spacing()[2], 2.5, 1e-5);
    EXPECT_EQ(r.slice_axis(), 2);
  }
}

TEST(NiftiIo, ReadsNifti2AndScaledFloatLabels) {
  const MaskVolume v = test_volume(9);
  medmesh::volume::NiftiWriteOptions o;
  o.version = 2;
  const auto p2 = medmesh::test::temp_dir() / "v2.nii.gz";
  medmesh::volume::write_nifti_file(v, p2, o);
  std::vector<std::uint8_t> raw(540);
  gzFile gz = gzopen(p2.c_str(), "rb");
  ASSERT_EQ(gzread(gz, raw.data(), 540), 540);
  gzclose(gz);
  std::int32_t sizeof_hdr;
  std::memcpy(&sizeof_hdr, raw.data(), 4);
  EXPECT_EQ(sizeof_hdr, 540);  // really NIfTI-2
  const MaskVolume r2 = medmesh::volume::read_volume_file(p2);
  EXPECT_EQ(r2.labels, v.labels);
  EXPECT_LT((r2.voxel_to_world - v.voxel_to_world).cwiseAbs().maxCoeff(), 1e-9);  // doubles in NIfTI-2

  medmesh::volume::NiftiWriteOptions s;
  s.type = VoxelType::Float32;
  s.scl_slope = 0.5;
  s.scl_inter = 1.0;
  const auto ps = medmesh::test::temp_dir() / "scaled.nii";
  medmesh::volume::write_nifti_file(v, ps, s);
  EXPECT_EQ(medmesh::volume::read_volume_file(ps).labels, v.labels);
}

TEST(NiftiIo, LpsVolumeIsWrittenAsRas) {
  MaskVolume v = test_volume(1);
  v.frame = medmesh::WorldFrame::LPS;
  const auto path = medmesh::test::temp_dir() / "lps.nii";
  medmesh::volume::write_nifti_file(v, path);
  const MaskVolume r = medmesh::volume::read_volume_file(path);
  Eigen::Matrix4d ras = v.voxel_to_world;
  ras.row(0) *= -1;
  ras.row(1) *= -1;
  EXPECT_LT((r.voxel_to_world - ras).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(NiftiIo, RefusesLyingTruncatedOversizedAndGarbageInput) {
  const MaskVolume v = test_volume(1);
  const auto path = medmesh::test::temp_dir() / "base.nii";
  medmesh::volume::write_nifti_file(v, path);
  const std::vector<std::uint8_t> good = file_bytes(path);
  using medmesh::volume::read_volume;
  using medmesh::volume::VolumeFormat;
  EXPECT_NO_THROW(medmesh::volume::read_volume(good, medmesh::volume::VolumeFormat::Nifti));

  // dim[1..3] (int16 at byte 42) = 10000 each: 10^12 voxels, refused from the header.
  std::vector<std::uint8_t> huge = good;
  const std::int16_t d = 10000;
  for (int a = 1; a <= 3; ++a) std::memcpy(huge.data() + 40 + 2 * a, &d, 2);
  EXPECT_EQ(
      medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(huge, medmesh::volume::VolumeFormat::Nifti); }),
      ErrorKind::TooLarge);
  EXPECT_EQ(medmesh::test::thrown_kind(
                [&] { medmesh::volume::read_volume(gzip(huge), medmesh::volume::VolumeFormat::NiftiGz); }),
            ErrorKind::TooLarge);

  // A 4-D image with two volumes.
  std::vector<std::uint8_t> four = good;
  const std::int16_t four_d[2] = {4, 2};
  std::memcpy(four.data() + 40, &four_d[0], 2);
  std::memcpy(four.data() + 48, &four_d[1], 2);
  EXPECT_EQ(
      medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(four, medmesh::volume::VolumeFormat::Nifti); }),
      ErrorKind::UnsupportedFormat);

  const std::vector<std::uint8_t> truncated(good.begin(), good.end() - 10);
  EXPECT_EQ(medmesh::test::thrown_kind(
                [&] { medmesh::volume::read_volume(truncated, medmesh::volume::VolumeFormat::Nifti); }),
            ErrorKind::InvalidInput);
  std::vector<std::uint8_t> gz_cut = gzip(good);
  gz_cut.resize(gz_cut.size() / 2);
  EXPECT_EQ(
      medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(gz_cut, medmesh::volume::VolumeFormat::NiftiGz); }),
      ErrorKind::InvalidInput);
  const std::vector<std::uint8_t> header_only(good.begin(), good.begin() + 200);
  EXPECT_EQ(medmesh::test::thrown_kind(
                [&] { medmesh::volume::read_volume(header_only, medmesh::volume::VolumeFormat::Nifti); }),
            ErrorKind::InvalidInput);

  std::mt19937 rng(7);
  std::vector<std::uint8_t> garbage(4096);
  for (auto& b : garbage) b = static_cast<std::uint8_t>(rng());
  EXPECT_NE(
      medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(garbage, medmesh::volume::VolumeFormat::Nifti); }),
      ErrorKind::Internal);
  EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(garbage, std::nullopt); }),
            ErrorKind::UnsupportedFormat);
  EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::read_volume({}, medmesh::volume::VolumeFormat::Nifti); }),
            ErrorKind::InvalidInput);
  medmesh::InputLimits tiny;
  tiny.max_input_bytes = 100;
  EXPECT_EQ(medmesh::test::thrown_kind(
                [&] { medmesh::volume::read_volume(good, medmesh::volume::VolumeFormat::Nifti, tiny); }),
            ErrorKind::TooLarge);
}

TEST(NiftiIo, GzipBombIsRefusedBeforeInflating) {
  // 256^3 zeros compress to a few kB; a 1 MiB decompression cap must refuse it from the header,
  // and a header claiming a small image inflates no further than that image plus one byte.
  MaskVolume v;
  v.dims = {256, 256, 256};
  v.labels.assign(v.num_voxels(), 0);
  v.labels[0] = 1;
  const auto path = medmesh::test::temp_dir() / "bomb.nii.gz";
  medmesh::volume::write_nifti_file(v, path);
  const std::vector<std::uint8_t> bomb = file_bytes(path);
  EXPECT_LT(bomb.size(), 200000u);
  medmesh::InputLimits limits;
  limits.max_decompressed_bytes = 1u << 20;
  EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(bomb, std::nullopt, limits); }),
            ErrorKind::TooLarge);

  MaskVolume small = test_volume(1);
  const auto small_path = medmesh::test::temp_dir() / "small.nii";
  medmesh::volume::write_nifti_file(small, small_path);
  std::vector<std::uint8_t> padded = file_bytes(small_path);
  EXPECT_EQ(medmesh::volume::read_volume(gzip(padded), std::nullopt, limits).labels, small.labels);
  padded.resize(padded.size() + (64u << 20), 0);  // 64 MiB of trailing zeros after the data
  // Refused at the first inflated byte past the image (finding: junk after any input was accepted).
  EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(gzip(padded), std::nullopt, limits); }),
            ErrorKind::InvalidInput);
}

std::vector<std::uint8_t> nrrd_bytes(const std::string& header, std::span<const std::uint8_t> data) {
  std::vector<std::uint8_t> out(header.begin(), header.end());
  out.insert(out.end(), data.begin(), data.end());
  return out;
}

TEST(NrrdIo, RawAndGzipWithSpaceDirectionsInLps) {
  std::vector<std::uint8_t> data(4 * 3 * 2);
  for (std::size_t n = 0; n < data.size(); ++n) data[n] = static_cast<std::uint8_t>(n % 3);
  const std::string fields =
      "type: unsigned char\ndimension: 3\nspace: left-posterior-superior\nsizes: 4 3 2\n"
      "space directions: (0.5,0,0) (0,0.6,0) (0,0.1,3)\nkinds: domain domain domain\nendian: little\n"
      "space origin: (10,-20,30)\n";
  for (const bool gz : {false, true}) {
    const auto bytes = gz ? nrrd_bytes("NRRD0004\n" + fields + "encoding: gzip\n\n", gzip(data))
                          : nrrd_bytes("NRRD0004\n" + fields + "encoding: raw\n\n", data);
    const MaskVolume v = medmesh::volume::read_volume(bytes, medmesh::volume::VolumeFormat::Nrrd);
    EXPECT_EQ(v.frame, medmesh::WorldFrame::LPS);
    EXPECT_EQ(v.dims, (std::array<std::int64_t, 3>{4, 3, 2}));
    EXPECT_EQ(v.labels, std::vector<std::int32_t>(data.begin(), data.end()));
    const Eigen::Vector3d centre = (v.voxel_to_world * Eigen::Vector4d(1, 2, 1, 1)).head<3>();
    EXPECT_LT((centre - Eigen::Vector3d(10.5, -18.7, 33.0)).norm(), 1e-12);
    EXPECT_EQ(v.slice_axis(), 2);
  }
  // RAS files come out in LPS: x and y negated.
  const std::string ras =
      "NRRD0004\ntype: short\ndimension: 3\nspace: right-anterior-superior\nsizes: 2 2 1\n"
      "space directions: (1,0,0) (0,1,0) (0,0,1)\nendian: little\nencoding: raw\n"
      "space origin: (1,2,3)\n\n";
  const std::int16_t sdata[4] = {0, 5, 0, 5};
  const MaskVolume r = medmesh::volume::read_volume(
      nrrd_bytes(ras, {reinterpret_cast<const std::uint8_t*>(sdata), sizeof sdata}), std::nullopt);
  EXPECT_EQ(r.source_type, VoxelType::Int16);
  EXPECT_EQ(r.labels, (std::vector<std::int32_t>{0, 5, 0, 5}));
  EXPECT_LT((r.voxel_to_world.col(3).head<3>() - Eigen::Vector3d(-1, -2, 3)).norm(), 1e-12);
  EXPECT_LT((r.voxel_to_world.col(0).head<3>() - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-12);
}

TEST(NrrdIo, RasSphereMeshesAtItsLpsPlace) {
  // Sphere of radius 6 mm around RAS (10, 20, 30) on a 1 x 1 x 2 mm grid, gzip-encoded.
  const int nx = 20, ny = 20, nz = 10;
  std::vector<std::uint8_t> data(nx * ny * nz, 0);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        if (Eigen::Vector3d(i - 10.0, j - 10.0, 2.0 * k - 10.0).norm() < 6.0) data[i + nx * (j + ny * k)] = 1;
  const std::string header =
      "NRRD0004\ntype: uint8\ndimension: 3\nspace: right-anterior-superior\nsizes: 20 20 10\n"
      "space directions: (1,0,0) (0,1,0) (0,0,2)\nkinds: domain domain domain\n"
      "encoding: gzip\nspace origin: (0,10,20)\n\n";
  const MaskVolume v = medmesh::volume::read_volume(nrrd_bytes(header, gzip(data)), std::nullopt);
  const medmesh::Mesh m = medmesh::volume::marching_cubes(v);
  EXPECT_EQ(m.frame, medmesh::WorldFrame::LPS);
  EXPECT_GT(medmesh::signed_volume(m), 0);  // RAS->LPS keeps the orientation
  const Eigen::Vector3d centre = m.vertices.colwise().mean().transpose();
  EXPECT_LT((centre - Eigen::Vector3d(-10, -20, 30)).norm(), 0.05);
}

TEST(NrrdIo, SegNrrdLayersAreMergedOrRefusedWhenOverlapping) {
  // Slicer's 4-D layout: list axis first (no space direction), 2 layers over 2x2x1 voxels.
  const std::string header =
      "NRRD0004\ntype: unsigned char\ndimension: 4\nspace: left-posterior-superior\nsizes: 2 2 2 1\n"
      "space directions: none (1,0,0) (0,1,0) (0,0,1)\nkinds: list domain domain domain\nencoding: raw\n"
      "space origin: (0,0,0)\nSegment0_ID:=a\nSegment0_Layer:=0\nSegment0_LabelValue:=1\n\n";
  const std::uint8_t distinct[8] = {1, 0, 0, 1, 0, 0, 1, 0};  // layer 0 label 1, layer 1 label 1
  const MaskVolume v = medmesh::volume::read_volume(nrrd_bytes(header, distinct), std::nullopt);
  EXPECT_EQ(v.dims, (std::array<std::int64_t, 3>{2, 2, 1}));
  EXPECT_EQ(v.labels, (std::vector<std::int32_t>{1, 2, 0, 1}));  // layer 1 shifted above layer 0
  const std::uint8_t overlap[8] = {1, 1, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(
      medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(nrrd_bytes(header, overlap), std::nullopt); }),
      ErrorKind::Unusable);
}

TEST(NrrdIo, RefusesLyingTruncatedDetachedAndUnknownSpaces) {
  const auto read = [](const std::string& header, std::size_t data_bytes) {
    const std::vector<std::uint8_t> data(data_bytes, 1);
    return medmesh::volume::read_volume(nrrd_bytes(header, data), medmesh::volume::VolumeFormat::Nrrd);
  };
  const std::string base =
      "NRRD0004\ntype: unsigned char\ndimension: 3\nspace: left-posterior-superior\n"
      "space directions: (1,0,0) (0,1,0) (0,0,1)\nencoding: raw\n";
  EXPECT_NO_THROW(read(base + "sizes: 4 4 4\n\n", 64));
  EXPECT_EQ(medmesh::test::thrown_kind([&] { read(base + "sizes: 4 4 4\n\n", 63); }), ErrorKind::InvalidInput);
  EXPECT_EQ(medmesh::test::thrown_kind([&] { read(base + "sizes: 10000 10000 10000\n\n", 64); }), ErrorKind::TooLarge);
  EXPECT_EQ(medmesh::test::thrown_kind([&] { read(base + "sizes: 4 4 4\ndata file: /etc/passwd\n\n", 0); }),
            ErrorKind::UnsupportedFormat);
  const std::string scanner =
      "NRRD0004\ntype: unsigned char\ndimension: 3\nspace: scanner-xyz\n"
      "space directions: (1,0,0) (0,1,0) (0,0,1)\nencoding: raw\nsizes: 2 2 2\n\n";
  EXPECT_EQ(medmesh::test::thrown_kind([&] { read(scanner, 8); }), ErrorKind::UnsupportedFormat);
  EXPECT_EQ(medmesh::test::thrown_kind([&] { read("NRRD0004\nthis is not a header\n\n", 8); }),
            ErrorKind::InvalidInput);
  EXPECT_EQ(medmesh::test::thrown_kind([&] { read("NRRD0004\ntype: unsigned char\n", 0); }), ErrorKind::InvalidInput);
  const std::string gz = base + "sizes: 4 4 4\n\n";
  std::vector<std::uint8_t> bad(gz.begin(), gz.end());
  bad[bad.size() - 20] = 'Z';  // corrupt the header keys
  EXPECT_NE(medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(bad, std::nullopt); }), ErrorKind::Internal);
}

}  // namespace

namespace {

// Regression tests of the reliability campaign's findings on volume input (each failed before:
// a remote abort, a local file read, silent corruption, patient data left on disk, lax magic).
const std::string kNrrdFields =
    "type: unsigned char\ndimension: 3\nspace: left-posterior-superior\nsizes: 4 4 4\n"
    "space directions: (1,0,0) (0,1,0) (0,0,1)\n";

std::string with_line_ends(std::string text, const std::string& eol) {
  std::string out;
  for (const char c : text) out += c == '\n' ? eol : std::string(1, c);
  return out;
}

TEST(VolumeHardening, NrrdAsciiEncodingIsRefusedBeforeTeemScansIt) {
  // teem 1.11's ASCII reader scans each token into a fixed stack buffer: a 2000-byte token
  // aborted the process. Text encodings are refused from the header.
  const std::string token(2000, '1');
  for (const std::string encoding : {"ascii", "text", "txt", "hex", "bzip2"}) {
    SCOPED_TRACE(encoding);
    const std::string header = "NRRD0004\n" + kNrrdFields + "encoding: " + encoding + "\n\n";
    const std::vector<std::uint8_t> data(token.begin(), token.end());
    EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(nrrd_bytes(header, data), std::nullopt); }),
              ErrorKind::UnsupportedFormat);
  }
}

TEST(VolumeHardening, NrrdDataFileIsRefusedWhateverTheLineEnds) {
  const std::vector<std::uint8_t> voxels(64, 1);
  for (const std::string eol : {"\n", "\r\n", "\r"}) {
    SCOPED_TRACE(eol == "\r" ? "CR" : eol == "\n" ? "LF" : "CRLF");
    const std::string good = with_line_ends("NRRD0004\n" + kNrrdFields + "encoding: raw\n\n", eol);
    EXPECT_EQ(medmesh::volume::read_volume(nrrd_bytes(good, voxels), std::nullopt).labels.size(), 64u);
    for (const std::string field : {"data file: /etc/passwd", "datafile: /etc/passwd", "DATA  FILE : /etc/hostname",
                                    "byte skip: 12", "line skip: 1"}) {
      SCOPED_TRACE(field);
      const std::string header = with_line_ends("NRRD0004\n" + kNrrdFields + field + "\nencoding: raw\n\n", eol);
      EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(nrrd_bytes(header, {}), std::nullopt); }),
                ErrorKind::UnsupportedFormat);
    }
  }
}

TEST(VolumeHardening, CorruptGzipAndTrailingBytesAreRefused) {
  std::vector<std::uint8_t> voxels(64);
  for (std::size_t n = 0; n < voxels.size(); ++n) voxels[n] = static_cast<std::uint8_t>(n % 2);
  const std::string header = "NRRD0004\n" + kNrrdFields + "encoding: gzip\n\n";
  const std::vector<std::uint8_t> z = gzip(voxels);
  EXPECT_EQ(medmesh::volume::read_volume(nrrd_bytes(header, z), std::nullopt).labels,
            std::vector<std::int32_t>(voxels.begin(), voxels.end()));
  std::vector<std::uint8_t> crc = z;
  crc[crc.size() - 6] ^= 0x01;  // inside the CRC-32 of the gzip trailer
  std::vector<std::uint8_t> flipped = z;
  flipped[z.size() / 2] ^= 0x10;  // inside the deflate data
  std::vector<std::uint8_t> dropped(z.begin(), z.end() - 1);
  std::vector<std::uint8_t> junk = z;
  junk.push_back('x');
  for (const std::vector<std::uint8_t>* bad : {&crc, &flipped, &dropped, &junk})
    EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(nrrd_bytes(header, *bad), std::nullopt); }),
              ErrorKind::InvalidInput);
  std::vector<std::uint8_t> raw_junk = voxels;
  raw_junk.push_back(0);
  EXPECT_EQ(medmesh::test::thrown_kind([&] {
              medmesh::volume::read_volume(nrrd_bytes("NRRD0004\n" + kNrrdFields + "encoding: raw\n\n", raw_junk),
                                           std::nullopt);
            }),
            ErrorKind::InvalidInput);

  const MaskVolume v = test_volume(1);
  const auto path = medmesh::test::temp_dir() / "junk.nii";
  medmesh::volume::write_nifti_file(v, path);
  std::vector<std::uint8_t> nii = file_bytes(path);
  nii.push_back(7);
  EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(nii, std::nullopt); }),
            ErrorKind::InvalidInput);
  nii.pop_back();
  std::vector<std::uint8_t> niigz = gzip(nii);
  niigz[niigz.size() - 6] ^= 0x01;
  EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(niigz, std::nullopt); }),
            ErrorKind::InvalidInput);
}

TEST(VolumeHardening, NiftiMagicMustBeASingleFileImage) {
  const MaskVolume v = test_volume(1);
  const auto path = medmesh::test::temp_dir() / "magic.nii";
  medmesh::volume::write_nifti_file(v, path);
  const std::vector<std::uint8_t> good = file_bytes(path);
  for (const char* magic : {"XXXX", "ni1", "n+1"}) {
    std::vector<std::uint8_t> bytes = good;
    std::memcpy(bytes.data() + 344, magic, 4);
    const ErrorKind want = std::string(magic) == "n+1"   ? ErrorKind::Internal  // no error: it reads
                           : std::string(magic) == "ni1" ? ErrorKind::UnsupportedFormat
                                                         : ErrorKind::InvalidInput;
    EXPECT_EQ(
        medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(bytes, medmesh::volume::VolumeFormat::Nifti); }),
        want)
        << magic;
  }
}

// Fuzzer find (read_volume_fuzzer, amplification): a few gzip bytes whose header put vox_offset
// gigabytes past the header made the reader allocate and zero all of it before finding the data
// missing. A vox_offset past 16 MiB is refused from the header; below it, the inflate buffer grows
// with the bytes that arrive.
TEST(VolumeHardening, NiftiVoxOffsetFarPastTheHeaderIsRefusedFromTheHeader) {
  const MaskVolume v = test_volume(1);
  const auto path = medmesh::test::temp_dir() / "offset.nii";
  medmesh::volume::write_nifti_file(v, path);
  std::vector<std::uint8_t> nii = file_bytes(path);
  const float offset = 2e9f;  // vox_offset is a float at byte 108 of a NIfTI-1 header
  std::memcpy(nii.data() + 108, &offset, 4);
  std::string message;
  EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(gzip(nii), std::nullopt); }, &message),
            ErrorKind::InvalidInput);
  EXPECT_NE(message.find("vox_offset"), std::string::npos) << message;
  EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(nii, std::nullopt); }),
            ErrorKind::InvalidInput);
}

// read_volume_fuzzer (a stack overflow in nifti_clib): a NIfTI-2 dim[0] of 0x7474747474747474 made
// nifti_convert_n2hdr2nim loop over dim[1..dim[0]] of its stack copy of the header. dim[0] is now
// checked, in both byte orders, before the library sees the header (NIfTI-1 likewise).
TEST(VolumeHardening, NiftiDimensionCountIsCheckedBeforeTheLibrary) {
  const MaskVolume v = test_volume(1);
  for (const int version : {1, 2}) {
    const auto path = medmesh::test::temp_dir() / ("dims" + std::to_string(version) + ".nii");
    medmesh::volume::NiftiWriteOptions options;
    options.version = version;
    medmesh::volume::write_nifti_file(v, path, options);
    std::vector<std::uint8_t> nii = file_bytes(path);
    ASSERT_NO_THROW(medmesh::volume::read_volume(nii, std::nullopt));
    std::vector<std::uint8_t> lying = nii;
    const std::size_t dim0_at = version == 1 ? 40 : 16;  // short dim[8] / int64 dim[8]
    std::memset(lying.data() + dim0_at, 0x74, version == 1 ? 2 : 8);
    std::string message;
    EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(lying, std::nullopt); }, &message),
              ErrorKind::InvalidInput)
        << "NIfTI-" << version;
    EXPECT_NE(message.find("dim[0] outside 1..7"), std::string::npos) << message;
    // A big-endian header (sizeof_hdr swapped) whose dim[0] reads 4 only in little-endian order: the
    // library swaps it to 2^58 (NIfTI-2) or 1024 (NIfTI-1), read_volume_fuzzer's third find.
    std::vector<std::uint8_t> big = nii;
    std::reverse(big.begin(), big.begin() + 4);
    std::fill(big.begin() + std::ptrdiff_t(dim0_at), big.begin() + std::ptrdiff_t(dim0_at) + (version == 1 ? 2 : 8), 0);
    big[dim0_at] = 4;
    EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(big, std::nullopt); }, &message),
              ErrorKind::InvalidInput)
        << "NIfTI-" << version << " big-endian";
    EXPECT_NE(message.find("dim[0] outside 1..7"), std::string::npos) << message;
  }
}

TEST(VolumeHardening, NiftiIsDecodedWithoutTemporaryFiles) {
  // The decompressed upload used to go to $TMPDIR/medmesh-volume-*/upload.nii, which a SIGKILL
  // left behind. With TMPDIR pointing nowhere, reading must still work.
  const MaskVolume v = test_volume(3);
  const auto path = medmesh::test::temp_dir() / "notmp.nii.gz";
  medmesh::volume::write_nifti_file(v, path);
  const std::vector<std::uint8_t> bytes = file_bytes(path);
  const char* old = std::getenv("TMPDIR");
  const std::string saved = old ? old : "";
  setenv("TMPDIR", "/nonexistent/medmesh-no-tmp", 1);
  for (const bool sandboxed : {false, true}) {
    medmesh::DecodeOptions options;
    options.sandboxed = sandboxed;
    EXPECT_EQ(medmesh::volume::read_volume(bytes, std::nullopt, {}, options).labels, v.labels) << sandboxed;
  }
  if (old)
    setenv("TMPDIR", saved.c_str(), 1);
  else
    unsetenv("TMPDIR");
}

// A NIfTI-1 file in big-endian byte order (as written on SPARC/PowerPC): every numeric header
// field of the 348-byte header and the int16 voxels swapped.
std::vector<std::uint8_t> big_endian_nifti1(std::vector<std::uint8_t> le) {
  const auto swap = [&](std::size_t offset, std::size_t size, std::size_t count) {
    for (std::size_t n = 0; n < count; ++n)
      std::reverse(le.begin() + offset + n * size, le.begin() + offset + (n + 1) * size);
  };
  swap(0, 4, 1);     // sizeof_hdr
  swap(32, 4, 1);    // extents
  swap(36, 2, 1);    // session_error
  swap(40, 2, 8);    // dim
  swap(56, 4, 3);    // intent_p1..3
  swap(68, 2, 4);    // intent_code, datatype, bitpix, slice_start
  swap(76, 4, 11);   // pixdim[8], vox_offset, scl_slope, scl_inter
  swap(120, 2, 1);   // slice_end
  swap(124, 4, 6);   // cal_max, cal_min, slice_duration, toffset, glmax, glmin
  swap(252, 2, 2);   // qform_code, sform_code
  swap(256, 4, 18);  // quatern_b..d, qoffset_x..z, srow_x/y/z
  std::int16_t datatype;
  std::memcpy(&datatype, le.data() + 70, 2);
  std::reverse(reinterpret_cast<std::uint8_t*>(&datatype), reinterpret_cast<std::uint8_t*>(&datatype) + 2);
  EXPECT_EQ(datatype, 4) << "the fixture must be int16";
  swap(352, 2, (le.size() - 352) / 2);
  return le;
}

TEST(VolumeHardening, BigEndianNiftiReadsLikeLittleEndian) {
  const MaskVolume v = test_volume(300);  // int16 labels
  const auto path = medmesh::test::temp_dir() / "le.nii";
  medmesh::volume::write_nifti_file(v, path);
  const std::vector<std::uint8_t> le = file_bytes(path);
  const MaskVolume a = medmesh::volume::read_volume(le, std::nullopt);
  const MaskVolume b = medmesh::volume::read_volume(big_endian_nifti1(le), std::nullopt);
  EXPECT_EQ(b.labels, v.labels);
  EXPECT_EQ(b.dims, v.dims);
  EXPECT_LT((b.voxel_to_world - a.voxel_to_world).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(VolumeHardening, SandboxedAndInProcessDecodesAgree) {
  const MaskVolume v = test_volume(5);
  const auto path = medmesh::test::temp_dir() / "agree.nii";
  medmesh::volume::write_nifti_file(v, path);
  const std::vector<std::uint8_t> bytes = file_bytes(path);
  medmesh::DecodeOptions in_process;
  in_process.sandboxed = false;
  const MaskVolume a = medmesh::volume::read_volume(bytes, std::nullopt, {}, in_process);
  const MaskVolume b = medmesh::volume::read_volume(bytes, std::nullopt);
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_EQ(a.dims, b.dims);
  EXPECT_EQ(a.voxel_to_world, b.voxel_to_world);
  EXPECT_EQ(a.frame, b.frame);
  EXPECT_EQ(a.source_type, b.source_type);
  // A decoder error crosses the sandbox with its kind.
  std::vector<std::uint8_t> bad = bytes;
  std::memcpy(bad.data() + 344, "XXXX", 4);
  EXPECT_EQ(
      medmesh::test::thrown_kind([&] { medmesh::volume::read_volume(bad, medmesh::volume::VolumeFormat::Nifti); }),
      ErrorKind::InvalidInput);
}

}  // namespace
