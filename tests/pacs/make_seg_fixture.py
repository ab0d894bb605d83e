#!/usr/bin/python3
"""Writes a small binary DICOM SEG of two known shapes, for the PACS hook test.

Written with pydicom, independent of the C++ reader: an axial LPS grid (0.8 mm pixels, 2.5 mm
slices, so the surface has staircases), segment 1 a sphere, segment 2 a box; empty frames omitted,
frames bit-packed back to back as the standard says. Prints the shapes' voxel centroids (LPS), volumes and
the UIDs as JSON so the test knows the right answer.
usage: make_seg_fixture.py OUT.dcm [--without-per-frame-groups]
(the flag writes a malformed SEG: no Per-frame Functional Groups, so no frame geometry)
"""
import json
import sys

import numpy as np
import pydicom
from pydicom.dataset import Dataset, FileDataset, FileMetaDataset
from pydicom.sequence import Sequence
from pydicom.uid import ExplicitVRLittleEndian, generate_uid

SEG_SOP_CLASS = "1.2.840.10008.5.1.4.1.1.66.4"
ROWS, COLS, SLICES = 83, 47, 24
PIXEL = 0.8        # mm, rows and columns
SLICE = 2.5        # mm between slices
ORIGIN = np.array([-20.0, -30.0, 100.0])  # LPS mm of the first voxel's centre
SPHERE_CENTRE, SPHERE_RADIUS = np.array([-2.0, 4.0, 130.0]), 14.0
BOX_LO, BOX_HI = np.array([-16.0, -26.0, 110.0]), np.array([-8.0, -14.0, 122.0])


def code(value, scheme, meaning):
    item = Dataset()
    item.CodeValue, item.CodingSchemeDesignator, item.CodeMeaning = value, scheme, meaning
    return Sequence([item])


def world_grid():
    k, j, i = np.meshgrid(np.arange(SLICES), np.arange(ROWS), np.arange(COLS), indexing="ij")
    # Row direction (along columns index i) is +x, column direction (along rows j) is +y: axial LPS.
    return ORIGIN[0] + i * PIXEL, ORIGIN[1] + j * PIXEL, ORIGIN[2] + k * SLICE


def main(out, malformed):
    x, y, z = world_grid()
    sphere = (x - SPHERE_CENTRE[0]) ** 2 + (y - SPHERE_CENTRE[1]) ** 2 + (z - SPHERE_CENTRE[2]) ** 2 <= SPHERE_RADIUS ** 2
    box = (x >= BOX_LO[0]) & (x <= BOX_HI[0]) & (y >= BOX_LO[1]) & (y <= BOX_HI[1]) & (z >= BOX_LO[2]) & (z <= BOX_HI[2])
    segments = [(1, "sphere", sphere), (2, "box", box)]

    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = SEG_SOP_CLASS
    meta.MediaStorageSOPInstanceUID = generate_uid()
    meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds = FileDataset(out, {}, file_meta=meta, preamble=b"\0" * 128)
    ds.is_little_endian, ds.is_implicit_VR = True, False
    ds.SOPClassUID, ds.SOPInstanceUID = SEG_SOP_CLASS, meta.MediaStorageSOPInstanceUID
    ds.PatientName, ds.PatientID, ds.PatientBirthDate, ds.PatientSex = "Phantom^Test", "MEDMESH-PHANTOM", "", ""
    ds.StudyInstanceUID, ds.SeriesInstanceUID, ds.FrameOfReferenceUID = generate_uid(), generate_uid(), generate_uid()
    ds.StudyDate = ds.SeriesDate = ds.ContentDate = "20261213"
    ds.StudyTime = ds.SeriesTime = ds.ContentTime = "120000"
    ds.ReferringPhysicianName, ds.StudyID, ds.AccessionNumber = "", "1", ""
    ds.Modality, ds.SeriesNumber, ds.InstanceNumber = "SEG", 300, 1
    ds.PositionReferenceIndicator = ""
    ds.Manufacturer, ds.ManufacturerModelName = "medmesh tests", "make_seg_fixture"
    ds.DeviceSerialNumber, ds.SoftwareVersions = "1", "1"
    ds.ImageType = ["DERIVED", "PRIMARY"]
    ds.ContentLabel, ds.ContentDescription, ds.ContentCreatorName = "PHANTOM", "sphere and box", "medmesh"
    ds.SamplesPerPixel, ds.PhotometricInterpretation = 1, "MONOCHROME2"
    ds.Rows, ds.Columns = ROWS, COLS
    ds.BitsAllocated, ds.BitsStored, ds.HighBit, ds.PixelRepresentation = 1, 1, 0, 0
    ds.LossyImageCompression = "00"
    ds.SegmentationType, ds.SegmentsOverlap = "BINARY", "NO"

    items = []
    for number, label, _ in segments:
        s = Dataset()
        s.SegmentNumber, s.SegmentLabel, s.SegmentAlgorithmType = number, label, "MANUAL"
        s.SegmentedPropertyCategoryCodeSequence = code("T-D0050", "SRT", "Tissue")
        s.SegmentedPropertyTypeCodeSequence = code("T-D0050", "SRT", "Tissue")
        items.append(s)
    ds.SegmentSequence = Sequence(items)

    dim_uid = generate_uid()
    organisation = Dataset()
    organisation.DimensionOrganizationUID = dim_uid
    ds.DimensionOrganizationSequence = Sequence([organisation])
    seg_index, pos_index = Dataset(), Dataset()
    seg_index.DimensionOrganizationUID = pos_index.DimensionOrganizationUID = dim_uid
    seg_index.DimensionIndexPointer, seg_index.FunctionalGroupPointer = 0x0062000B, 0x0062000A
    pos_index.DimensionIndexPointer, pos_index.FunctionalGroupPointer = 0x00200032, 0x00209113
    ds.DimensionIndexSequence = Sequence([seg_index, pos_index])

    measures, orientation, shared = Dataset(), Dataset(), Dataset()
    measures.PixelSpacing = [PIXEL, PIXEL]
    measures.SliceThickness = measures.SpacingBetweenSlices = SLICE
    orientation.ImageOrientationPatient = [1, 0, 0, 0, 1, 0]
    shared.PixelMeasuresSequence = Sequence([measures])
    shared.PlaneOrientationSequence = Sequence([orientation])
    ds.SharedFunctionalGroupsSequence = Sequence([shared])

    frames, per_frame = [], []
    for number, _, mask in segments:
        for k in range(SLICES):
            if not mask[k].any():
                continue  # SEG writers omit empty frames; readers must fill them
            frame = Dataset()
            content, position, ident = Dataset(), Dataset(), Dataset()
            content.DimensionIndexValues = [number, k + 1]
            position.ImagePositionPatient = [float(v) for v in ORIGIN + [0, 0, k * SLICE]]
            ident.ReferencedSegmentNumber = number
            frame.FrameContentSequence = Sequence([content])
            frame.PlanePositionSequence = Sequence([position])
            frame.SegmentIdentificationSequence = Sequence([ident])
            per_frame.append(frame)
            frames.append(mask[k].reshape(-1))
    if not malformed:
        ds.PerFrameFunctionalGroupsSequence = Sequence(per_frame)
    ds.NumberOfFrames = len(frames)
    bits = np.concatenate(frames).astype(np.uint8)  # back to back, no padding between frames
    packed = np.packbits(bits, bitorder="little").tobytes()
    ds.PixelData = packed + (b"\0" if len(packed) % 2 else b"")
    ds["PixelData"].VR = "OB"
    ds.save_as(out, write_like_original=False)

    voxel = PIXEL * PIXEL * SLICE

    def centre(mask):  # of the voxels, which is where a surface of them is centred
        return [float(c[mask].mean()) for c in (x, y, z)]
    print(json.dumps({
        "study_uid": ds.StudyInstanceUID, "series_uid": ds.SeriesInstanceUID,
        "frame_of_reference_uid": ds.FrameOfReferenceUID,
        "segments": {
            "1": {"centre_lps": centre(sphere), "voxel_volume": float(sphere.sum() * voxel),
                  "exact_volume": 4.0 / 3.0 * np.pi * SPHERE_RADIUS ** 3},
            "2": {"centre_lps": centre(box), "voxel_volume": float(box.sum() * voxel)},
        },
    }))


if __name__ == "__main__":
    if len(sys.argv) not in (2, 3) or sys.argv[2:] not in ([], ["--without-per-frame-groups"]):
        sys.exit(__doc__)
    main(sys.argv[1], len(sys.argv) == 3)
