// DICOM Segmentation reading (PS3.3 A.51 Segmentation IOD, C.8.20; PS3.5 8.1.1 bit packing) with
// DCMTK's dcmseg from memory; BINARY, and FRACTIONAL thresholded at half the Maximum Fractional Value.
#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <string>

#include "dcmtk/config/osconfig.h"  // must come first among DCMTK headers
#include "dcmtk/dcmdata/dcdeftag.h"
#include "dcmtk/dcmdata/dcfilefo.h"
#include "dcmtk/dcmdata/dcistrmb.h"
#include "dcmtk/dcmdata/dcuid.h"
#include "dcmtk/dcmdata/dcxfer.h"
#include "dcmtk/dcmfg/fgpixmsr.h"
#include "dcmtk/dcmfg/fgplanor.h"
#include "dcmtk/dcmfg/fgplanpo.h"
#include "dcmtk/dcmfg/fgseg.h"
#include "dcmtk/dcmseg/segdoc.h"
#include "dcmtk/dcmseg/segment.h"
#include "dcmtk/oflog/oflog.h"

#include "medmesh/volume/dicom_element_lengths.hpp"
#include "medmesh/volume/volume_io_internal.hpp"

namespace medmesh::volume {
namespace {

// Geometry tolerances, as fractions of the in-plane pixel spacing: DS strings carry ~6-16
// significant digits, so positions of one grid agree far better than this; a real shift does not.
struct SegGridTolerance {
  double orientation = 1e-4;  // component difference of unit direction cosines
  double position = 1e-2;     // in-plane offset and slice position, × pixel spacing
  double spacing = 1e-2;      // slice gaps as multiples of the slice spacing
};

// DCMTK logs to stderr through oflog; its messages can quote attribute values (PHI), and the
// service's stderr carries JSON logs only.
void silence_dcmtk() {
  static std::once_flag once;
  std::call_once(once, [] { OFLog::configure(OFLogger::OFF_LOG_LEVEL); });
}

// dcmseg 3.6.7's DcmSegmentation::loadDataset leaks the whole object when reading fails (it
// returns NULL without deleting it); owning the object and calling read() ourselves does not.
class OwnedSegmentation : public DcmSegmentation {
 public:
  OFCondition load(DcmItem& dataset) { return read(dataset); }
};

[[noreturn]] void fail(ErrorKind kind, const std::string& what) { throw Error(kind, "dicom seg: " + what); }

// One frame's plane: where it lies and what it holds.
struct FrameInfo {
  Vec3 position;     // Image Position (Patient): centre of the first transmitted pixel, mm
  Vec3 row, column;  // Image Orientation (Patient): direction of increasing column / row index
  double row_spacing = 0, column_spacing = 0;  // Pixel Spacing [0] (between rows), [1] (between columns)
  double slice_spacing = 0;                    // Spacing Between Slices when given, else 0
  double slice_thickness = 0;
  std::uint16_t segment = 0;
  std::int64_t slice = 0;  // index along the normal, set once the grid is known
};

FrameInfo frame_info(FGInterface& fg, std::size_t f) {
  FrameInfo info;
  const auto frame = static_cast<Uint32>(f);
  const std::string which = "frame " + std::to_string(f + 1) + ": ";
  auto* pos = dynamic_cast<FGPlanePosPatient*>(fg.get(frame, DcmFGTypes::EFG_PLANEPOSPATIENT));
  Float64 x = 0, y = 0, z = 0;
  if (!pos || pos->getImagePositionPatient(x, y, z).bad())
    fail(ErrorKind::InvalidInput, which + "no Plane Position (Patient) / Image Position (Patient)");
  info.position = Vec3(x, y, z);
  auto* ori = dynamic_cast<FGPlaneOrientationPatient*>(fg.get(frame, DcmFGTypes::EFG_PLANEORIENTPATIENT));
  Float64 rx = 0, ry = 0, rz = 0, cx = 0, cy = 0, cz = 0;
  if (!ori || ori->getImageOrientationPatient(rx, ry, rz, cx, cy, cz).bad())
    fail(ErrorKind::InvalidInput, which + "no Plane Orientation (Patient) / Image Orientation (Patient)");
  info.row = Vec3(rx, ry, rz);
  info.column = Vec3(cx, cy, cz);
  auto* measures = dynamic_cast<FGPixelMeasures*>(fg.get(frame, DcmFGTypes::EFG_PIXELMEASURES));
  Float64 dr = 0, dc = 0;
  if (!measures || measures->getPixelSpacing(dr, 0).bad() || measures->getPixelSpacing(dc, 1).bad())
    fail(ErrorKind::InvalidInput, which + "no Pixel Measures / Pixel Spacing");
  info.row_spacing = dr;
  info.column_spacing = dc;
  Float64 v = 0;
  if (measures->getSpacingBetweenSlices(v).good() && std::isfinite(v) && v > 0) info.slice_spacing = v;
  if (measures->getSliceThickness(v).good() && std::isfinite(v) && v > 0) info.slice_thickness = v;
  auto* ident = dynamic_cast<FGSegmentation*>(fg.get(frame, DcmFGTypes::EFG_SEGMENTATION));
  Uint16 number = 0;
  if (!ident || ident->getReferencedSegmentNumber(number).bad() || number == 0)
    fail(ErrorKind::InvalidInput, which + "no Segment Identification / Referenced Segment Number");
  info.segment = number;
  if (!info.position.allFinite() || !info.row.allFinite() || !info.column.allFinite() || !std::isfinite(dr) ||
      !std::isfinite(dc) || dr <= 0 || dc <= 0)
    fail(ErrorKind::InvalidInput, which + "non-finite or non-positive geometry");
  return info;
}

// The voxel grid shared by all frames: LPS affine and slice count; sets each frame's slice index.
struct Grid {
  Eigen::Matrix4d affine = Eigen::Matrix4d::Identity();
  std::int64_t slices = 0;
};

Grid build_grid(std::vector<FrameInfo>& frames, const InputLimits& limits, std::uint64_t pixels_per_frame,
                const SegGridTolerance& tol = {}) {
  const FrameInfo& first = frames.front();
  const double pixel = std::min(first.row_spacing, first.column_spacing);
  if (std::abs(first.row.norm() - 1) > 1e-3 || std::abs(first.column.norm() - 1) > 1e-3 ||
      std::abs(first.row.dot(first.column)) > 1e-3)
    fail(ErrorKind::InvalidInput, "Image Orientation (Patient) is not two orthogonal unit vectors");
  for (const FrameInfo& f : frames) {
    if ((f.row - first.row).cwiseAbs().maxCoeff() > tol.orientation ||
        (f.column - first.column).cwiseAbs().maxCoeff() > tol.orientation)
      fail(ErrorKind::UnsupportedFormat,
           "frames have different orientations (not one stack of parallel planes); "
           "resampling is not supported");
    if (std::abs(f.row_spacing - first.row_spacing) > 1e-6 * first.row_spacing ||
        std::abs(f.column_spacing - first.column_spacing) > 1e-6 * first.column_spacing)
      fail(ErrorKind::UnsupportedFormat, "frames have different pixel spacings (segments on different grids)");
  }
  const Vec3 row = first.row.normalized(), column = first.column.normalized();
  const Vec3 normal = row.cross(column).normalized();

  // Positions along the normal; all frames must share one in-plane origin.
  std::vector<double> along(frames.size());
  const Vec3 offset0 = first.position - normal.dot(first.position) * normal;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    along[f] = normal.dot(frames[f].position);
    const Vec3 offset = frames[f].position - along[f] * normal;
    if ((offset - offset0).norm() > tol.position * pixel)
      fail(ErrorKind::UnsupportedFormat, "frames are shifted within their plane by " +
                                             std::to_string((offset - offset0).norm()) +
                                             " mm (segments on different grids); resampling is not supported");
  }
  std::vector<double> unique = along;
  std::sort(unique.begin(), unique.end());
  std::size_t kept = 0;
  for (std::size_t i = 0; i < unique.size(); ++i)
    if (kept == 0 || unique[i] - unique[kept - 1] > tol.position * pixel) unique[kept++] = unique[i];
  unique.resize(kept);

  // Slice spacing from the positions, never from Slice Thickness: the declared Spacing Between
  // Slices when every gap is a whole multiple of it (frames omitted where a segment is empty),
  // else the smallest gap. A single plane has no gap: the declared values are all there is.
  const auto whole_multiples = [&](double step) {
    for (std::size_t i = 1; i < unique.size(); ++i) {
      const double m = (unique[i] - unique[i - 1]) / step;
      if (m < 1 - tol.spacing || std::abs(m - std::nearbyint(m)) > tol.spacing) return false;
    }
    return true;
  };
  double step = 0;
  if (unique.size() == 1) {
    step = first.slice_spacing > 0 ? first.slice_spacing : first.slice_thickness > 0 ? first.slice_thickness : pixel;
  } else {
    double smallest = unique[1] - unique[0];
    for (std::size_t i = 2; i < unique.size(); ++i) smallest = std::min(smallest, unique[i] - unique[i - 1]);
    step = first.slice_spacing > 0 && whole_multiples(first.slice_spacing) ? first.slice_spacing : smallest;
    if (!whole_multiples(step))
      fail(ErrorKind::UnsupportedFormat,
           "frame positions along the slice normal are not on a regular grid "
           "(irregular slice spacing); resampling is not supported");
    const double span = (unique.back() - unique.front()) / step;
    if (!(span < static_cast<double>(limits.max_voxels)))
      fail(ErrorKind::TooLarge, "the frames span more slices than the voxel limit allows");
    step = (unique.back() - unique.front()) / std::nearbyint(span);  // least-squares step of the grid
  }
  Grid grid;
  grid.slices = static_cast<std::int64_t>(std::nearbyint((unique.back() - unique.front()) / step)) + 1;
  std::uint64_t voxels = 0;
  if (!detail::checked_mul(pixels_per_frame, static_cast<std::uint64_t>(grid.slices), voxels) ||
      voxels > limits.max_voxels)
    fail(ErrorKind::TooLarge, std::to_string(pixels_per_frame) + " pixels x " + std::to_string(grid.slices) +
                                  " slices exceed the limit of " + std::to_string(limits.max_voxels) + " voxels");
  for (std::size_t f = 0; f < frames.size(); ++f)
    frames[f].slice = static_cast<std::int64_t>(std::nearbyint((along[f] - unique.front()) / step));

  grid.affine.block<3, 1>(0, 0) = first.column_spacing * row;
  grid.affine.block<3, 1>(0, 1) = first.row_spacing * column;
  grid.affine.block<3, 1>(0, 2) = step * normal;
  grid.affine.block<3, 1>(0, 3) = offset0 + unique.front() * normal;
  return grid;
}

// Frame pixels as stored: BINARY frames are bit-packed back to back, LSB first, a frame starting
// mid-byte when rows × columns is not a multiple of 8 (DCMTK 3.6.7 gets this wrong, upstream #1132).
struct PixelSource {
  const Uint8* data = nullptr;
  std::size_t pixels_per_frame = 0;
  bool binary = true;
  unsigned threshold = 1;  // FRACTIONAL: value ≥ threshold is inside

  bool set(std::size_t frame, std::size_t pixel) const {
    const std::size_t i = frame * pixels_per_frame + pixel;
    if (binary) return (data[i >> 3] >> (i & 7)) & 1u;
    return data[i] >= threshold;
  }
};

// Greedy layering: a segment joins the first layer where none of its voxels is taken.
void place_segment(const std::vector<std::size_t>& frames, std::uint16_t number, const std::vector<FrameInfo>& info,
                   const PixelSource& pixels, const MaskVolume& geometry, std::vector<MaskVolume>& layers,
                   const InputLimits& limits) {
  const std::size_t plane = pixels.pixels_per_frame;
  const auto for_each_voxel = [&](auto&& visit) {
    for (const std::size_t f : frames) {
      const std::size_t base = static_cast<std::size_t>(info[f].slice) * plane;
      for (std::size_t p = 0; p < plane; ++p)
        if (pixels.set(f, p) && !visit(base + p)) return false;
    }
    return true;
  };
  const bool empty = for_each_voxel([](std::size_t) { return false; });  // stops at the first voxel
  if (empty) return;
  for (MaskVolume& layer : layers) {
    if (!for_each_voxel([&](std::size_t v) { return layer.labels[v] == 0; })) continue;
    for_each_voxel([&](std::size_t v) { return (layer.labels[v] = number), true; });
    return;
  }
  if ((layers.size() + 1) * geometry.num_voxels() > limits.max_voxels)
    fail(ErrorKind::TooLarge,
         "overlapping segments need " + std::to_string(layers.size() + 1) + " label layers, over the voxel limit");
  MaskVolume layer = geometry;
  layer.labels.assign(geometry.num_voxels(), 0);
  for_each_voxel([&](std::size_t v) { return (layer.labels[v] = number), true; });
  layers.push_back(std::move(layer));
}

}  // namespace

namespace detail {

LabelLayers read_dicom_seg(std::span<const std::uint8_t> bytes, const InputLimits& limits) {
  silence_dcmtk();
  check_dicom_element_lengths(bytes);  // before DCMTK reserves what the headers declare
  DcmInputBufferStream stream;
  stream.setBuffer(bytes.data(), static_cast<offile_off_t>(bytes.size()));
  stream.setEos();
  DcmFileFormat file;
  file.transferInit();
  const OFCondition parsed = file.read(stream, EXS_Unknown, EGL_noChange, DCM_MaxReadLength);
  file.transferEnd();
  if (parsed.bad())
    fail(ErrorKind::InvalidInput, std::string("not a readable DICOM file (truncated?): ") + parsed.text());
  DcmDataset& dataset = *file.getDataset();

  OFString sop_class;
  dataset.findAndGetOFString(DCM_SOPClassUID, sop_class);
  if (sop_class != UID_SegmentationStorage)
    fail(ErrorKind::UnsupportedFormat,
         "the DICOM object is " +
             (sop_class.empty()
                  ? std::string("without a SOP Class UID")
                  : std::string(dcmFindNameOfUID(sop_class.c_str(), "of SOP class")) + " (" + sop_class.c_str() + ")") +
             ", not a Segmentation (SegmentationStorage, " UID_SegmentationStorage ")");
  Uint16 rows = 0, columns = 0, bits = 0;
  Sint32 declared_frames = 0;
  dataset.findAndGetUint16(DCM_Rows, rows);
  dataset.findAndGetUint16(DCM_Columns, columns);
  dataset.findAndGetUint16(DCM_BitsAllocated, bits);
  dataset.findAndGetSint32(DCM_NumberOfFrames, declared_frames);
  if (rows == 0 || columns == 0 || declared_frames <= 0)
    fail(ErrorKind::InvalidInput, "Rows, Columns or Number of Frames missing or zero");
  const std::size_t plane = std::size_t(rows) * columns;
  const std::size_t frames = static_cast<std::size_t>(declared_frames);
  std::uint64_t stored = 0;  // pixels in all frames
  if (!checked_mul(plane, frames, stored)) fail(ErrorKind::InvalidInput, "Rows x Columns x Number of Frames overflows");

  if (DcmXfer(dataset.getOriginalXfer()).isEncapsulated())
    fail(ErrorKind::UnsupportedFormat, std::string("compressed Pixel Data (") +
                                           DcmXfer(dataset.getOriginalXfer()).getXferName() +
                                           ") is not supported; send an uncompressed transfer syntax");
  const auto seg = std::make_unique<OwnedSegmentation>();
  const OFCondition read = seg->load(dataset);
  if (read.bad()) fail(ErrorKind::InvalidInput, std::string("not a valid Segmentation: ") + read.text());
  const DcmSegTypes::E_SegmentationType type = seg->getSegmentationType();
  if (type != DcmSegTypes::ST_BINARY && type != DcmSegTypes::ST_FRACTIONAL)
    fail(ErrorKind::UnsupportedFormat, "Segmentation Type must be BINARY or FRACTIONAL");
  // dcmseg accepts a file without Per-frame Functional Groups and then reports 0 frames.
  if (seg->getNumberOfFrames() != frames)
    fail(ErrorKind::InvalidInput, "Number of Frames is " + std::to_string(frames) +
                                      " but the Per-frame Functional "
                                      "Groups Sequence describes " +
                                      std::to_string(seg->getNumberOfFrames()) + " (frame positions unknown)");

  PixelSource pixels;
  pixels.pixels_per_frame = plane;
  pixels.binary = type == DcmSegTypes::ST_BINARY;
  if (bits != (pixels.binary ? 1 : 8))
    fail(ErrorKind::InvalidInput, "Bits Allocated " + std::to_string(bits) + " does not fit the Segmentation Type");
  if (!pixels.binary) {
    Uint16 max_value = 0;
    if (dataset.findAndGetUint16(DCM_MaximumFractionalValue, max_value).bad() || max_value == 0)
      fail(ErrorKind::InvalidInput, "FRACTIONAL segmentation without a Maximum Fractional Value");
    pixels.threshold = (max_value + 1u) / 2u;  // value ≥ half of the maximum
  }
  const Uint8* data = nullptr;
  unsigned long length = 0;
  if (dataset.findAndGetUint8Array(DCM_PixelData, data, &length).bad() || !data)
    fail(ErrorKind::InvalidInput, "no Pixel Data");
  const std::uint64_t needed = pixels.binary ? (stored + 7) / 8 : stored;
  if (length < needed)
    fail(ErrorKind::InvalidInput, "Pixel Data holds " + std::to_string(length) + " bytes, " + std::to_string(frames) +
                                      " frames need " + std::to_string(needed));
  pixels.data = data;

  std::vector<FrameInfo> info;
  info.reserve(frames);
  for (std::size_t f = 0; f < frames; ++f) {
    info.push_back(frame_info(seg->getFunctionalGroups(), f));
    if (!seg->getSegment(info.back().segment))
      fail(ErrorKind::InvalidInput, "frame " + std::to_string(f + 1) + " references segment " +
                                        std::to_string(info.back().segment) + ", absent from the Segment Sequence");
  }
  const Grid grid = build_grid(info, limits, plane);

  MaskVolume geometry;
  geometry.dims = {columns, rows, grid.slices};
  geometry.voxel_to_world = grid.affine;
  geometry.frame = WorldFrame::LPS;
  geometry.source_type = VoxelType::UInt8;

  // Frames grouped by segment (ascending numbers), each slice at most once per segment.
  std::vector<std::size_t> order(frames);
  for (std::size_t f = 0; f < frames; ++f) order[f] = f;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return info[a].segment != info[b].segment ? info[a].segment < info[b].segment : info[a].slice < info[b].slice;
  });
  LabelLayers out;
  out.per_segment = true;
  for (std::size_t begin = 0; begin < frames;) {
    const std::uint16_t number = info[order[begin]].segment;
    std::size_t end = begin + 1;
    for (; end < frames && info[order[end]].segment == number; ++end)
      if (info[order[end]].slice == info[order[end - 1]].slice)
        fail(ErrorKind::InvalidInput, "segment " + std::to_string(number) + " has two frames in one plane");
    place_segment(std::vector<std::size_t>(order.begin() + std::ptrdiff_t(begin), order.begin() + std::ptrdiff_t(end)),
                  number, info, pixels, geometry, out.layers, limits);
    begin = end;
  }
  if (out.layers.empty()) {  // every segment empty: the grid still tells where nothing is
    geometry.labels.assign(geometry.num_voxels(), 0);
    out.layers.push_back(std::move(geometry));
  }
  return out;
}

}  // namespace detail
}  // namespace medmesh::volume
