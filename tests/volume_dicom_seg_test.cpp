// DICOM SEG reading: voxel-exact masks and LPS world geometry on an oblique, anisotropic 47 × 83
// grid (frames start mid-byte), fractional thresholding, deflate, overlapping segments kept apart,
// omitted empty frames, and the refusals (no per-frame groups, truncated, not a SEG, mixed
// orientations, another grid, RLE, voxel limit before allocation, random corruption).
#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "dcmtk/config/osconfig.h"
#include "dcmtk/dcmdata/dcxfer.h"

#include "dicom_seg_fixture.hpp"
#include "medmesh/error.hpp"
#include "medmesh/volume/dicom_element_lengths.hpp"
#include "medmesh/volume/label_surfaces.hpp"
#include "medmesh/volume/marching_cubes.hpp"
#include "medmesh/volume/volume_io.hpp"
#include "test_support.hpp"

namespace medmesh {
namespace {

using test::SegFixture;

std::span<const std::uint8_t> bytes_of(const std::string& s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

// Ball of radius r around the world point centre, sampled at pixel centres.
std::function<std::uint8_t(int, int, int)> ball(const SegFixture& fx, const Vec3& centre, double r,
                                                std::uint8_t value = 1) {
  return [&fx, centre, r, value](int i, int j, int k) -> std::uint8_t {
    return (fx.world(i, j, k) - centre).norm() <= r ? value : 0;
  };
}

Vec3 grid_centre(const SegFixture& fx, int slices) { return fx.world(fx.columns / 2, fx.rows / 2, slices / 2); }

ErrorKind kind_of(const std::string& bytes, const InputLimits& limits = {}, std::string* message = nullptr) {
  return test::thrown_kind([&] { volume::read_volume_layers(bytes_of(bytes), volume::VolumeFormat::DicomSeg, limits); },
                           message);
}

TEST(DicomSeg, ObliqueAnisotropicMaskIsVoxelExactInLps) {
  SegFixture fx;
  const int slices = 11;
  const Vec3 centre = grid_centre(fx, slices);
  // Slices 0 and 10 hold nothing: their frames are omitted, as are those of a gap (slices 4-5).
  const auto inside = ball(fx, centre, 11.0);
  fx.add_segment(1, 0, slices - 1,
                 [&](int i, int j, int k) -> std::uint8_t { return k == 4 || k == 5 ? 0 : inside(i, j, k); });
  ASSERT_EQ(fx.frames.front().slice, 1);
  ASSERT_EQ(fx.frames.back().slice, 9);
  ASSERT_LT(fx.frames.size(), 9u);
  const std::string bytes = test::write_seg(fx);
  ASSERT_EQ(volume::sniff_volume_format(bytes_of(bytes)), volume::VolumeFormat::DicomSeg);

  const volume::LabelLayers layers = volume::read_volume_layers(bytes_of(bytes), std::nullopt);
  EXPECT_TRUE(layers.per_segment);
  ASSERT_EQ(layers.layers.size(), 1u);
  const MaskVolume& v = layers.layers.front();
  EXPECT_EQ(v.frame, WorldFrame::LPS);
  ASSERT_EQ(v.dims[0], 83);
  ASSERT_EQ(v.dims[1], 47);
  ASSERT_EQ(v.dims[2], 9);  // slices 1..9: the gap is filled, the empty ends are not stored
  EXPECT_EQ(layers.present_labels(), std::vector<std::int32_t>{1});
  std::size_t mismatches = 0, inside_count = 0;
  double worst = 0;
  for (int k = 0; k < 9; ++k)
    for (int j = 0; j < 47; ++j)
      for (int i = 0; i < 83; ++i) {
        const int slice = k + 1;
        const std::uint8_t want = slice == 4 || slice == 5 ? 0 : inside(i, j, slice);
        mismatches += (v.at(i, j, k) != 0) != (want != 0);
        inside_count += want != 0;
        const Vec3 world = (v.voxel_to_world * Eigen::Vector4d(i, j, k, 1)).head<3>();
        worst = std::max(worst, (world - fx.world(i, j, slice)).norm());
      }
  EXPECT_EQ(mismatches, 0u);
  EXPECT_GT(inside_count, 1000u);
  EXPECT_LT(worst, 1e-6) << "voxel centres must sit where Image Position/Orientation (Patient) put them";
  EXPECT_NEAR(v.spacing()[0], 0.7, 1e-9);
  EXPECT_NEAR(v.spacing()[1], 0.9, 1e-9);
  EXPECT_NEAR(v.spacing()[2], 2.5, 1e-9);  // from the positions, not Slice Thickness (1.25)
  EXPECT_TRUE(v.slice_direction().isApprox(fx.normal(), 1e-9));
  // read_volume and the file reader agree.
  EXPECT_EQ(volume::read_volume(bytes_of(bytes), std::nullopt).labels, v.labels);
}

TEST(DicomSeg, MarchingCubesLandsAtTheBallInWorldSpace) {
  SegFixture fx;
  const int slices = 13;
  const Vec3 centre = grid_centre(fx, slices) + Vec3(0.3, -0.2, 0.1);
  const double r = 12.0;
  fx.add_segment(1, 0, slices - 1, ball(fx, centre, r));
  const MaskVolume v = volume::read_volume(bytes_of(test::write_seg(fx)), std::nullopt);
  const Mesh mesh = volume::marching_cubes(v);
  EXPECT_EQ(mesh.frame, WorldFrame::LPS);
  const double voxel_volume = 0.7 * 0.9 * 2.5;
  std::size_t voxels = 0;
  for (const auto l : v.labels) voxels += l != 0;
  const double sphere = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  EXPECT_NEAR(signed_volume(mesh), sphere, 0.08 * sphere);
  EXPECT_NEAR(voxels * voxel_volume, sphere, 0.05 * sphere);
  EXPECT_LT((test::solid_centroid(mesh) - centre).norm(), 0.5) << test::solid_centroid(mesh).transpose();
}

TEST(DicomSeg, FractionalIsThresholdedAtHalfTheMaximum) {
  SegFixture fx;
  fx.fractional = true;
  fx.max_fractional = 200;
  const int slices = 7;
  const Vec3 centre = grid_centre(fx, slices);
  // Core 200, rim 100 (exactly half: inside), halo 99 (outside).
  fx.add_segment(1, 0, slices - 1, [&](int i, int j, int k) -> std::uint8_t {
    const double d = (fx.world(i, j, k) - centre).norm();
    return d <= 6 ? 200 : d <= 8 ? 100 : d <= 10 ? 99 : 0;
  });
  const MaskVolume v = volume::read_volume(bytes_of(test::write_seg(fx)), std::nullopt);
  ASSERT_EQ(v.dims[2], 7);  // the halo reaches the first and last slices: all planes present
  // Deflate is a stream encoding: read; RLE compresses the Pixel Data itself: refused by name.
  fx.transfer = EXS_DeflatedLittleEndianExplicit;
  EXPECT_EQ(volume::read_volume(bytes_of(test::write_seg(fx)), std::nullopt).labels, v.labels);
  fx.transfer = EXS_RLELossless;
  std::string message;
  EXPECT_EQ(kind_of(test::write_seg(fx), {}, &message), ErrorKind::UnsupportedFormat);
  EXPECT_NE(message.find("RLE"), std::string::npos) << message;
  std::size_t mismatches = 0;
  for (int k = 0; k < 7; ++k)
    for (int j = 0; j < 47; ++j)
      for (int i = 0; i < 83; ++i) mismatches += (v.at(i, j, k) != 0) != ((fx.world(i, j, k) - centre).norm() <= 8);
  EXPECT_EQ(mismatches, 0u);
}

TEST(DicomSeg, OverlappingSegmentsStaySeparateSurfaces) {
  SegFixture fx;
  const int slices = 13;
  const Vec3 centre = grid_centre(fx, slices);
  fx.add_segment(1, 0, slices - 1, ball(fx, centre, 13.0));                   // "head"
  fx.add_segment(2, 0, slices - 1, ball(fx, centre, 7.0));                    // "brain", inside the head
  fx.add_segment(3, 0, slices - 1, ball(fx, centre + 22.0 * fx.row(), 5.0));  // beside: no overlap
  const volume::LabelLayers layers = volume::read_volume_layers(bytes_of(test::write_seg(fx)), std::nullopt);
  ASSERT_EQ(layers.layers.size(), 2u);
  EXPECT_EQ(layers.present_labels(), (std::vector<std::int32_t>{1, 2, 3}));
  EXPECT_EQ(&layers.layer_of(1), &layers.layers[0]);
  EXPECT_EQ(&layers.layer_of(3), &layers.layers[0]);
  EXPECT_EQ(&layers.layer_of(2), &layers.layers[1]);
  EXPECT_THROW(
      try { layers.layer_of(9); } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Unusable);
        throw;
      },
      Error);

  std::vector<Mesh> parts;
  const std::vector<std::int32_t> labels = layers.present_labels();
  for (const std::int32_t l : labels) {
    volume::MarchingCubesParams p;
    p.label = l;
    parts.push_back(volume::marching_cubes(layers.layer_of(l), p));
  }
  const double head = 4.0 / 3.0 * std::numbers::pi * 13 * 13 * 13, brain = 4.0 / 3.0 * std::numbers::pi * 7 * 7 * 7;
  EXPECT_NEAR(signed_volume(parts[0]), head, 0.08 * head);  // the whole head, brain not cut out
  EXPECT_NEAR(signed_volume(parts[1]), brain, 0.12 * brain);
  std::vector<std::int32_t> vertex_labels;
  const Mesh merged = volume::merge_label_surfaces(parts, labels, vertex_labels);
  ASSERT_EQ(vertex_labels.size(), merged.num_vertices());
  EXPECT_EQ(merged.num_faces(), parts[0].num_faces() + parts[1].num_faces() + parts[2].num_faces());
  EXPECT_EQ(std::count(vertex_labels.begin(), vertex_labels.end(), 2), static_cast<long>(parts[1].num_vertices()));
  EXPECT_NEAR(signed_volume(merged), signed_volume(parts[0]) + signed_volume(parts[1]) + signed_volume(parts[2]), 1e-6);
  // One label map cannot hold them.
  EXPECT_THROW(volume::read_volume(bytes_of(test::write_seg(fx)), std::nullopt), Error);
}

TEST(DicomSeg, ByteAlignedFramesMatchDcmtksOwnPacking) {
  // 48 × 80: every frame starts on a byte, where DCMTK's writer is right; its Pixel Data is kept.
  SegFixture fx;
  fx.rows = 48;
  fx.columns = 80;
  fx.spacing_between_slices = 2.5;
  const Vec3 centre = grid_centre(fx, 5);
  fx.add_segment(1, 0, 4, ball(fx, centre, 9.0));
  const MaskVolume ours = volume::read_volume(bytes_of(test::write_seg(fx)), std::nullopt);
  fx.dcmtk_packing = true;
  const MaskVolume dcmtk = volume::read_volume(bytes_of(test::write_seg(fx)), std::nullopt);
  EXPECT_EQ(dcmtk.labels, ours.labels);
  EXPECT_GT(std::count(ours.labels.begin(), ours.labels.end(), 1), 500);
}

TEST(DicomSeg, MalformedInputsAreRefusedWithTheirKind) {
  SegFixture fx;
  const Vec3 centre = grid_centre(fx, 5);
  fx.add_segment(1, 0, 4, ball(fx, centre, 9.0));
  std::string message;

  // No Per-frame Functional Groups: dcmseg itself accepts this and reports 0 frames.
  const std::string no_groups =
      test::write_seg(fx, [](DcmDataset& d) { d.findAndDeleteElement(DCM_PerFrameFunctionalGroupsSequence); });
  EXPECT_EQ(kind_of(no_groups, {}, &message), ErrorKind::InvalidInput);
  EXPECT_NE(message.find("Per-frame Functional Groups"), std::string::npos) << message;

  const std::string good = test::write_seg(fx);
  EXPECT_EQ(kind_of(good.substr(0, good.size() - 700), {}, &message), ErrorKind::InvalidInput) << message;
  EXPECT_EQ(kind_of(good.substr(0, good.size() / 2), {}, &message), ErrorKind::InvalidInput) << message;

  EXPECT_EQ(kind_of(test::write_ct_like(), {}, &message), ErrorKind::UnsupportedFormat);
  EXPECT_NE(message.find("CTImageStorage (1.2.840.10008.5.1.4.1.1.2)"), std::string::npos) << message;
  EXPECT_NE(message.find("not a Segmentation"), std::string::npos) << message;

  SegFixture tilted = fx;
  tilted.frames[2].orientation = std::array<double, 6>{1, 0, 0, 0, 1, 0};
  EXPECT_EQ(kind_of(test::write_seg(tilted), {}, &message), ErrorKind::UnsupportedFormat);
  EXPECT_NE(message.find("orientation"), std::string::npos) << message;

  SegFixture per_frame = fx;  // the same orientation given per frame is one stack
  per_frame.frames[1].orientation = fx.orientation;
  EXPECT_NO_THROW(volume::read_volume_layers(bytes_of(test::write_seg(per_frame)), std::nullopt));
  // One frame off the stack's in-plane origin: another grid.
  std::string moved = test::write_seg(fx, [](DcmDataset& d) {
    DcmItem* item = nullptr;
    d.findAndGetSequenceItem(DCM_PerFrameFunctionalGroupsSequence, item, 1);
    DcmItem* plane = nullptr;
    item->findAndGetSequenceItem(DCM_PlanePositionSequence, plane);
    plane->putAndInsertString(DCM_ImagePositionPatient, "5\\5\\5");
  });
  EXPECT_EQ(kind_of(moved, {}, &message), ErrorKind::UnsupportedFormat);
  EXPECT_NE(message.find("different grids"), std::string::npos) << message;

  SegFixture twice = fx;
  twice.frames.push_back(twice.frames[1]);
  EXPECT_EQ(kind_of(test::write_seg(twice), {}, &message), ErrorKind::InvalidInput);
  EXPECT_NE(message.find("two frames in one plane"), std::string::npos) << message;

  // Two planes 10 m apart on a 0.0025 mm step: 1.6e10 voxels (62 GB of labels), refused from the
  // geometry alone, before anything is allocated.
  SegFixture far = fx;
  far.frames.resize(2);
  far.frames[1].slice = 4'000'000;
  far.step = 0.0025;
  far.spacing_between_slices = 0.0025;
  EXPECT_EQ(kind_of(test::write_seg(far), {}, &message), ErrorKind::TooLarge);
  EXPECT_NE(message.find("voxel"), std::string::npos) << message;
  InputLimits small;
  small.max_voxels = 83 * 47 * 4;
  EXPECT_EQ(kind_of(good, small, &message), ErrorKind::TooLarge) << message;
}

// Flipped bytes anywhere after the magic, and truncations: a medmesh::Error or a volume, nothing else.
// Fuzzer input (read_volume_fuzzer): 96 bytes read as DICOM whose first element declares a value of
// about 3.5 GB. DCMTK reserves the declared length before it reads; in the decode sandbox that is
// address space only, so the upload is refused as unreadable and nothing else happens.
TEST(DicomSeg, AnElementDeclaringGigabytesIsRefusedAsUnreadable) {
  const std::vector<std::uint8_t> bytes{
      0x04, 0x52, 0x5c, 0x04, 0x52, 0xbc, 0xcf, 0xcf, 0xcf, 0x34, 0x0a, 0x74, 0x79, 0x70, 0x65, 0x6e,
      0x61, 0x6e, 0x3a, 0x20, 0x75, 0x69, 0x6e, 0x74, 0x01, 0x00, 0x00, 0x00, 0x80, 0x00, 0x00, 0x00,
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x38, 0x0a, 0x64, 0x69, 0x6d, 0x73, 0x70,
      0x61, 0x63, 0x65, 0x3a, 0x20, 0x65, 0x6e, 0x74, 0x73, 0x69, 0x6f, 0x6e, 0x3a, 0x20, 0x33, 0x0a,
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x03, 0x00, 0x04, 0x00, 0x03, 0x00, 0x02, 0x00, 0x01, 0x00};
  std::string message;
  EXPECT_EQ(test::thrown_kind([&] { volume::read_volume_layers(bytes, volume::VolumeFormat::DicomSeg); }, &message),
            ErrorKind::InvalidInput);
  // Refused from the element header itself, before DCMTK sees the file (implicit VR: no meta group).
  EXPECT_NE(message.find("DICOM element (5204,045C) declares 3486497874 bytes where only 88 remain in its file"),
            std::string::npos)
      << message;
}

// Hand-written DICOM (PS3.10 preamble, a meta group naming explicit VR little endian, then the data
// set given as bytes): the element-length pass over nested items and sequences.
std::string le16(unsigned v) { return {char(v & 0xFF), char(v >> 8 & 0xFF)}; }
std::string le32(std::uint32_t v) { return le16(v & 0xFFFF) + le16(v >> 16); }
std::string tag(unsigned group, unsigned element) { return le16(group) + le16(element); }
std::string short_element(unsigned group, unsigned element, const std::string& vr, const std::string& value) {
  return tag(group, element) + vr + le16(unsigned(value.size())) + value;
}
std::string sequence(const std::string& items, std::uint32_t length) {  // (0040,A730) Content Sequence
  return tag(0x0040, 0xA730) + "SQ" + le16(0) + le32(length) + items;
}
std::string item(const std::string& data_set, std::uint32_t length) {
  return tag(0xFFFE, 0xE000) + le32(length) + data_set;
}
const std::string kItemEnd = tag(0xFFFE, 0xE00D) + le32(0);
const std::string kSequenceEnd = tag(0xFFFE, 0xE0DD) + le32(0);
constexpr std::uint32_t kUndefined = 0xFFFFFFFF;
// A sequence of one item, both of undefined length (as DCMTK writes them).
std::string undefined_sequence(const std::string& data_set) {
  return sequence(item(data_set, kUndefined) + kItemEnd, kUndefined) + kSequenceEnd;
}

std::string dicom_file(const std::string& data_set) {
  return std::string(128, '\0') + "DICM" + short_element(0x0002, 0x0010, "UI", "1.2.840.10008.1.2.1\0") + data_set;
}

std::string walk_message(const std::string& file) {
  std::string message;
  EXPECT_EQ(test::thrown_kind([&] { volume::check_dicom_element_lengths(bytes_of(file)); }, &message),
            ErrorKind::InvalidInput);
  return message;
}

TEST(DicomElementLengths, AnElementPastTheEndOfItsItemOrFileIsRefused) {
  const std::string label = short_element(0x0070, 0x0080, "CS", "LIVER ");
  // Within a defined-length item: the label claims 40 bytes of a 14-byte item.
  const std::string lying_label = tag(0x0070, 0x0080) + "CS" + le16(40) + "LIVER ";
  const std::string defined = dicom_file(sequence(item(lying_label, 14), 22) + label);
  EXPECT_NE(walk_message(defined).find("(0070,0080) declares 40 bytes where only 6 remain in its item or sequence"),
            std::string::npos)
      << walk_message(defined);
  // Undefined lengths all the way down: the item's end is the file's.
  const std::string huge_value = tag(0x0042, 0x0011) + "OB" + le16(0) + le32(0xC0000000u) + "%PDF";
  const std::string undefined = dicom_file(undefined_sequence(undefined_sequence(huge_value)));
  EXPECT_NE(walk_message(undefined).find("(0042,0011) declares 3221225472 bytes"), std::string::npos)
      << walk_message(undefined);
  // The same shapes with honest lengths pass.
  const std::string honest = dicom_file(sequence(item(label, 14), 22) + label + undefined_sequence(label));
  EXPECT_NO_THROW(volume::check_dicom_element_lengths(bytes_of(honest)));
}

// read_volume_fuzzer's two finds (timeouts under ASan, each input cut to its first 16 bytes here):
// a meta group without VRs, which DCMTK reads as implicit VR, whose first element claims 1.8 GB (the
// walk once left such a group to DCMTK), and a meta element of undefined length (once walked as a
// sequence, which gave up at its first non-item and left the rest to DCMTK).
TEST(DicomElementLengths, TheFuzzersFindsAreRefusedFromTheirHeaders) {
  const std::pair<std::string, std::string> finds[] = {
      {std::string("\x02\x00\x73\x73"
                   "encoding:(0,",
                   16),
       "DICOM element (0002,7373) declares 1868787301 bytes where only 8 remain"},
      {std::string("\x02\x00\x73\x75OD"
                   "do\xff\xff\xff\xff\xff\xff\xff\xff",
                   16),
       "the file meta element (0002,7573) has no defined length"}};
  for (const auto& [bytes, refusal] : finds)
    EXPECT_NE(walk_message(bytes).find(refusal), std::string::npos) << walk_message(bytes);
}

// A file that ends inside an element header is cut short; within a sequence the walk says so (at
// the top level DCMTK reports it).
TEST(DicomElementLengths, AFileCutInsideANestedHeaderIsRefused) {
  const std::string label = short_element(0x0070, 0x0080, "CS", "LIVER ");
  const std::string whole = dicom_file(undefined_sequence(label));
  const std::string cut = whole.substr(0, whole.size() - kSequenceEnd.size() - 3);  // into the item's end
  EXPECT_NE(walk_message(cut).find("the file ends inside an element header within a sequence (5 bytes left"),
            std::string::npos)
      << walk_message(cut);
  // An undefined-length UN holds implicit VR: its item's end header cut in half.
  const std::string implicit_label = tag(0x0070, 0x0080) + le32(6) + "LIVER ";
  const std::string un =
      dicom_file(tag(0x0009, 0x1010) + "UN" + le16(0) + le32(kUndefined) + item(implicit_label, kUndefined) + kItemEnd);
  EXPECT_NE(walk_message(un.substr(0, un.size() - 4)).find("the file ends inside an element header"), std::string::npos)
      << walk_message(un.substr(0, un.size() - 4));
  EXPECT_NO_THROW(volume::check_dicom_element_lengths(bytes_of(whole)));
  // At the top level a cut header is DCMTK's to report.
  EXPECT_NO_THROW(volume::check_dicom_element_lengths(bytes_of(dicom_file(label + tag(0x0070, 0x0081)))));
}

// Structures no valid file has are refused by name.
TEST(DicomElementLengths, StrayItemsAndNonItemsInSequencesAreRefused) {
  const std::string label = short_element(0x0070, 0x0080, "CS", "LIVER ");
  EXPECT_NE(walk_message(dicom_file(label + kItemEnd)).find("an item tag (FFFE,E00D) stands among the elements"),
            std::string::npos);
  EXPECT_NE(walk_message(dicom_file(sequence(label, kUndefined) + kSequenceEnd))
                .find("a sequence holds (0070,0080) where an item or its end belongs"),
            std::string::npos);
  const std::string fragments = tag(0x7FE0, 0x0010) + "OB" + le16(0) + le32(kUndefined) + item("", kUndefined);
  EXPECT_NE(walk_message(dicom_file(fragments)).find("a Pixel Data fragment has no defined length"), std::string::npos);
}

TEST(DicomElementLengths, NestingIsBounded) {
  std::string nested = short_element(0x0070, 0x0080, "CS", "LIVER ");
  for (int depth = 0; depth < 40; ++depth) nested = undefined_sequence(nested);
  EXPECT_NE(walk_message(dicom_file(nested)).find("nest more than 32 deep"), std::string::npos);
  std::string shallow = short_element(0x0070, 0x0080, "CS", "LIVER ");
  for (int depth = 0; depth < 6; ++depth) shallow = undefined_sequence(shallow);
  EXPECT_NO_THROW(volume::check_dicom_element_lengths(bytes_of(dicom_file(shallow))));
}

// Segmentations DCMTK writes in every transfer syntax the reader takes pass the walk untouched, and
// one whose nested Segment Label (in an undefined-length item of the Segment Sequence) is made to
// declare 64 KB is refused by it.
TEST(DicomElementLengths, RealSegmentationsPassInEverySyntax) {
  SegFixture fx;
  fx.add_segment(1, 0, 4, ball(fx, grid_centre(fx, 5), 9.0));
  for (const E_TransferSyntax transfer :
       {EXS_LittleEndianExplicit, EXS_LittleEndianImplicit, EXS_BigEndianExplicit, EXS_DeflatedLittleEndianExplicit}) {
    fx.transfer = transfer;
    const std::string file = test::write_seg(fx);
    EXPECT_NO_THROW(volume::check_dicom_element_lengths(bytes_of(file))) << DcmXfer(transfer).getXferName();
    EXPECT_NO_THROW(volume::read_volume_layers(bytes_of(file), volume::VolumeFormat::DicomSeg))
        << DcmXfer(transfer).getXferName();
  }
  fx.transfer = EXS_LittleEndianExplicit;
  std::string file = test::write_seg(fx, [](DcmDataset& d) {
    DcmItem* segment = nullptr;
    d.findAndGetSequenceItem(DCM_SegmentSequence, segment, 0);
    segment->putAndInsertString(DCM_SegmentLabel, "UNIQUELABEL1");
  });
  const std::string header = tag(0x0062, 0x0005) + "LO" + le16(12);
  const auto at = file.find(header + "UNIQUELABEL1");
  ASSERT_NE(at, std::string::npos);
  file.replace(at + 6, 2, le16(0xFFFF));
  EXPECT_NE(walk_message(file).find("(0062,0005) declares 65535 bytes"), std::string::npos) << walk_message(file);
}

TEST(DicomSeg, CorruptedBytesOnlyEverThrowErrors) {
  SegFixture fx;
  fx.add_segment(1, 0, 4, ball(fx, grid_centre(fx, 5), 9.0));
  fx.add_segment(2, 0, 4, ball(fx, grid_centre(fx, 5), 4.0));
  const std::string good = test::write_seg(fx);
  std::mt19937 rng(7);
  std::size_t refused = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::string bad = good;
    if (trial % 3 == 0) {
      bad.resize(132 + rng() % (good.size() - 132));
    } else {
      for (int n = 1 + int(rng() % 8); n > 0; --n) bad[132 + rng() % (good.size() - 132)] = char(rng());
    }
    try {
      const volume::LabelLayers layers = volume::read_volume_layers(bytes_of(bad), std::nullopt);
      EXPECT_FALSE(layers.layers.empty());
    } catch (const Error&) {
      ++refused;
    }
  }
  EXPECT_GT(refused, 100u);
}

}  // namespace
}  // namespace medmesh
