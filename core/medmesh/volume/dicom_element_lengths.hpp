#pragma once
// A pass over a DICOM file's element headers (PS3.5 section 7: tag, VR, value length; items and
// delimiters of sequences and of encapsulated Pixel Data) before DCMTK parses it. DCMTK reserves an
// element's declared length before it reads the value, so a few hundred bytes could make it reserve
// gigabytes; here every defined length must fit in the bytes that remain of its file, item or
// sequence, and nesting is bounded. Written by hand because no DICOM library offers the check.
#include <cstdint>
#include <span>

namespace medmesh::volume {

struct DicomElementLimits {
  int max_nesting = 32;  // sequences within sequences; real Segmentations nest 3-4 deep
};

// Throws Error(InvalidInput) naming the first element whose declared length passes the end of its
// container, the nesting depth, or a structure no valid file has (an item tag among elements, a
// non-item in a sequence, a meta element or fragment without a length). A file cut off inside a
// header and a deflated data set (not walkable without inflating; the decode sandbox's caps bound
// it) are left for DCMTK to judge.
void check_dicom_element_lengths(std::span<const std::uint8_t> bytes, const DicomElementLimits& limits = {});

}  // namespace medmesh::volume
