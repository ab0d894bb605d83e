#pragma once
// DICOM Segmentation fixtures written with DCMTK's dcmseg writer, for the volume and server tests.
// DCMTK 3.6.7 pads every BINARY frame to a whole byte (wrong when rows × columns is not a multiple
// of 8, upstream #1132), so the Pixel Data is replaced by the standard packing (PS3.5 8.1.1: one
// bit stream, LSB first, frames back to back); checked against pydicom 2.3's unpacking.
#include <array>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dcmtk/config/osconfig.h"
#include "dcmtk/dcmdata/dcdeftag.h"
#include "dcmtk/dcmdata/dcfilefo.h"
#include "dcmtk/dcmdata/dcrleerg.h"
#include "dcmtk/dcmdata/dcuid.h"
#include "dcmtk/dcmfg/fgfracon.h"
#include "dcmtk/dcmfg/fgpixmsr.h"
#include "dcmtk/dcmfg/fgplanor.h"
#include "dcmtk/dcmfg/fgplanpo.h"
#include "dcmtk/dcmiod/iodmacro.h"
#include "dcmtk/dcmseg/segdoc.h"
#include "dcmtk/dcmseg/segment.h"

#include "medmesh/mesh.hpp"
#include "test_support.hpp"

namespace medmesh::test {

// Decimal strings that DS holds exactly (≤ 16 characters).
inline std::string ds(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

struct SegFrame {
  std::uint16_t segment = 1;
  int slice = 0;                                     // position = origin + slice * step * normal
  std::vector<std::uint8_t> pixels;                  // rows * columns, row by row; BINARY: 0 / non-zero
  std::optional<std::array<double, 6>> orientation;  // overrides the stack's (per-frame groups)
};

struct SegFixture {
  std::uint16_t rows = 47, columns = 83;
  // Row direction (0.6, 0.8, 0) and column direction (-0.224, 0.168, 0.96): exact decimals,
  // orthonormal, normal (0.768, -0.576, 0.28).
  std::array<double, 6> orientation{0.6, 0.8, 0.0, -0.224, 0.168, 0.96};
  double row_spacing = 0.9, column_spacing = 0.7;  // Pixel Spacing [0], [1]
  double step = 2.5;                               // between slice planes, mm
  std::optional<double> spacing_between_slices;
  Vec3 origin{-20.5, 10.25, 33.75};  // Image Position (Patient) of slice 0
  bool fractional = false;
  std::uint16_t max_fractional = 255;
  int segments = 1;
  std::vector<SegFrame> frames;
  bool dcmtk_packing = false;  // keep DCMTK's Pixel Data (right only when rows × columns % 8 == 0)
  E_TransferSyntax transfer = EXS_LittleEndianExplicit;  // RLE: FRACTIONAL only (8-bit pixels)

  Vec3 row() const { return {orientation[0], orientation[1], orientation[2]}; }
  Vec3 column() const { return {orientation[3], orientation[4], orientation[5]}; }
  Vec3 normal() const { return row().cross(column()); }
  // Image Position (Patient) of a slice, as parsed back from its DS strings.
  Vec3 position(int slice) const {
    const Vec3 p = origin + slice * step * normal();
    return {std::stod(ds(p.x())), std::stod(ds(p.y())), std::stod(ds(p.z()))};
  }
  // World centre of pixel (column i, row j) on a slice.
  Vec3 world(int i, int j, int slice) const {
    return position(slice) + i * column_spacing * row() + j * row_spacing * column();
  }
  // Adds one frame per slice in [first, last] of `segment` from inside(i, j, slice); empty frames
  // are omitted, as SEG writers do.
  void add_segment(std::uint16_t segment, int first, int last,
                   const std::function<std::uint8_t(int, int, int)>& value) {
    segments = std::max<int>(segments, segment);
    for (int k = first; k <= last; ++k) {
      SegFrame f;
      f.segment = segment;
      f.slice = k;
      f.pixels.resize(std::size_t(rows) * columns);
      bool any = false;
      for (int j = 0; j < rows; ++j)
        for (int i = 0; i < columns; ++i) any |= (f.pixels[std::size_t(j) * columns + i] = value(i, j, k)) != 0;
      if (any) frames.push_back(std::move(f));
    }
  }
};

// Standard BINARY packing of frames in order.
inline std::vector<Uint8> pack_binary(const std::vector<SegFrame>& frames, std::size_t plane) {
  const std::size_t bits = frames.size() * plane;
  std::vector<Uint8> packed(((bits + 7) / 8 + 1) & ~std::size_t(1), 0);  // DICOM values have even length
  std::size_t bit = 0;
  for (const SegFrame& f : frames)
    for (const std::uint8_t v : f.pixels) {
      if (v) packed[bit >> 3] |= Uint8(1u << (bit & 7));
      ++bit;
    }
  return packed;
}

inline std::string read_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// `edit` may change the dataset after DCMTK wrote it (drop sequences, for malformed inputs).
inline std::string write_seg(const SegFixture& fx, const std::function<void(DcmDataset&)>& edit = {}) {
  IODGeneralEquipmentModule::EquipmentInfo equipment("medmesh", "tests", "1", "0");
  ContentIdentificationMacro content("1", "TEST", "medmesh fixture", "medmesh");
  DcmSegmentation* created = nullptr;
  OFCondition c =
      fx.fractional
          ? DcmSegmentation::createFractionalSegmentation(created, fx.rows, fx.columns, DcmSegTypes::SFT_PROBABILITY,
                                                          fx.max_fractional, equipment, content)
          : DcmSegmentation::createBinarySegmentation(created, fx.rows, fx.columns, equipment, content);
  std::unique_ptr<DcmSegmentation> seg(created);
  if (c.bad()) throw std::runtime_error(std::string("fixture: create: ") + c.text());
  for (int s = 1; s <= fx.segments; ++s) {
    DcmSegment* segment = nullptr;
    DcmSegment::create(segment, "segment " + OFString(std::to_string(s).c_str()),
                       CodeSequenceMacro("91723000", "SCT", "Anatomical Structure"),
                       CodeSequenceMacro("12738006", "SCT", "Brain"), DcmSegTypes::SAT_MANUAL);
    Uint16 number = 0;
    if (!segment || seg->addSegment(segment, number).bad()) throw std::runtime_error("fixture: addSegment");
  }
  FGPixelMeasures measures;
  measures.setPixelSpacing((ds(fx.row_spacing) + "\\" + ds(fx.column_spacing)).c_str());
  measures.setSliceThickness("1.25");  // deliberately not the spacing: readers must not use it
  if (fx.spacing_between_slices) measures.setSpacingBetweenSlices(ds(*fx.spacing_between_slices).c_str());
  seg->addForAllFrames(measures);
  const auto orientation_group = [](const std::array<double, 6>& o) {
    return std::unique_ptr<FGPlaneOrientationPatient>(FGPlaneOrientationPatient::createMinimal(
        ds(o[0]).c_str(), ds(o[1]).c_str(), ds(o[2]).c_str(), ds(o[3]).c_str(), ds(o[4]).c_str(), ds(o[5]).c_str()));
  };
  bool per_frame_orientation = false;
  for (const SegFrame& f : fx.frames) per_frame_orientation |= f.orientation.has_value();
  if (!per_frame_orientation) seg->addForAllFrames(*orientation_group(fx.orientation));
  seg->getDimensions().addDimensionIndex(DCM_ReferencedSegmentNumber, "1.2.826.0.1.3680043.10.1",
                                         DCM_SegmentIdentificationSequence, "Segment");
  seg->getDimensions().addDimensionIndex(DCM_ImagePositionPatient, "1.2.826.0.1.3680043.10.1",
                                         DCM_PlanePositionSequence, "Position");
  for (std::size_t n = 0; n < fx.frames.size(); ++n) {
    const SegFrame& f = fx.frames[n];
    const Vec3 p = fx.origin + f.slice * fx.step * fx.normal();
    std::unique_ptr<FGPlanePosPatient> position(
        FGPlanePosPatient::createMinimal(ds(p.x()).c_str(), ds(p.y()).c_str(), ds(p.z()).c_str()));
    FGFrameContent frame_content;
    frame_content.setDimensionIndexValues(f.segment, 0);
    frame_content.setDimensionIndexValues(static_cast<Uint32>(f.slice + 1000), 1);
    OFVector<FGBase*> groups;
    groups.push_back(position.get());
    groups.push_back(&frame_content);
    std::unique_ptr<FGPlaneOrientationPatient> orientation;
    if (per_frame_orientation) {
      orientation = orientation_group(f.orientation.value_or(fx.orientation));
      groups.push_back(orientation.get());
    }
    std::vector<Uint8> pixels = f.pixels;
    if (seg->addFrame(pixels.data(), f.segment, groups).bad()) throw std::runtime_error("fixture: addFrame");
  }
  seg->getSegmentationSeriesModule().setSeriesNumber("1");
  seg->getStudy().setStudyInstanceUID("1.2.826.0.1.3680043.10.2");
  seg->getFrameOfReference().setFrameOfReferenceUID("1.2.826.0.1.3680043.10.3");
  seg->getPatient().setPatientName("Fixture^Patient");
  seg->getPatient().setPatientID("FIXTURE-PATIENT-ID");
  DcmFileFormat file;
  if ((c = seg->writeDataset(*file.getDataset())).bad())
    throw std::runtime_error(std::string("fixture: write: ") + c.text());
  DcmDataset& dataset = *file.getDataset();
  if (!fx.fractional && !fx.dcmtk_packing) {
    const std::vector<Uint8> packed = pack_binary(fx.frames, std::size_t(fx.rows) * fx.columns);
    dataset.putAndInsertUint8Array(DCM_PixelData, packed.data(), static_cast<unsigned long>(packed.size()));
  }
  if (edit) edit(dataset);
  if (fx.transfer == EXS_RLELossless) {
    DcmRLEEncoderRegistration::registerCodecs();
    if ((c = dataset.chooseRepresentation(EXS_RLELossless, nullptr)).bad())
      throw std::runtime_error(std::string("fixture: RLE: ") + c.text());
  }
  static int counter = 0;
  const std::filesystem::path path = temp_dir() / ("seg" + std::to_string(counter++) + ".dcm");
  if ((c = file.saveFile(path.c_str(), fx.transfer)).bad())
    throw std::runtime_error(std::string("fixture: save: ") + c.text());
  return read_bytes(path);
}

// A CT-like image (CT Image Storage, 16-bit pixels): a DICOM file that is no Segmentation.
inline std::string write_ct_like() {
  DcmFileFormat file;
  DcmDataset& d = *file.getDataset();
  d.putAndInsertString(DCM_SOPClassUID, UID_CTImageStorage);
  d.putAndInsertString(DCM_SOPInstanceUID, "1.2.826.0.1.3680043.10.4");
  d.putAndInsertString(DCM_Modality, "CT");
  d.putAndInsertString(DCM_ImagePositionPatient, "0\\0\\0");
  d.putAndInsertString(DCM_ImageOrientationPatient, "1\\0\\0\\0\\1\\0");
  d.putAndInsertString(DCM_PixelSpacing, "1\\1");
  d.putAndInsertUint16(DCM_Rows, 4);
  d.putAndInsertUint16(DCM_Columns, 4);
  d.putAndInsertUint16(DCM_BitsAllocated, 16);
  d.putAndInsertUint16(DCM_BitsStored, 16);
  d.putAndInsertUint16(DCM_HighBit, 15);
  d.putAndInsertUint16(DCM_SamplesPerPixel, 1);
  d.putAndInsertString(DCM_PhotometricInterpretation, "MONOCHROME2");
  const std::vector<Uint16> pixels(16, 100);
  d.putAndInsertUint16Array(DCM_PixelData, pixels.data(), 16);
  const std::filesystem::path path = temp_dir() / "ct.dcm";
  if (file.saveFile(path.c_str(), EXS_LittleEndianExplicit).bad()) throw std::runtime_error("fixture: save CT");
  return read_bytes(path);
}

}  // namespace medmesh::test
