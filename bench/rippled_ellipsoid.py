"""Writes the rippled-ellipsoid mask of the VTK comparison benchmarks as NIfTI (VTK's writer) and
prints nothing: usage `python3 bench/rippled_ellipsoid.py OUT.nii NZ DZ` for a 512 x 512 x NZ mask
of 0.7 x 0.7 x DZ mm voxels (bench/mc_vs_vtk.sh, bench/mesh_upload_vs_vtk.sh)."""
import sys

import numpy as np
from vtkmodules.util import numpy_support
from vtkmodules.vtkCommonDataModel import vtkImageData
from vtkmodules.vtkIOImage import vtkNIFTIImageWriter


def rippled_ellipsoid(nz, dz):
    dims, spacing = np.array([512, 512, nz]), np.array([0.7, 0.7, dz])
    extent = dims * spacing
    k, j, i = np.meshgrid(np.arange(nz), np.arange(512), np.arange(512), indexing="ij")
    p = np.stack([i * spacing[0], j * spacing[1], k * spacing[2]], axis=-1) - extent / 2
    q = p / (extent / extent.min())
    r = 0.4 * extent.min()
    rr = r * (1 + 0.15 * np.sin(3 * np.arctan2(q[..., 1], q[..., 0])) * np.cos(2 * q[..., 2] / r))
    labels = (np.linalg.norm(q, axis=-1) < rr).astype(np.uint8)  # z-major, x fastest: VTK's order
    image = vtkImageData()
    image.SetDimensions(*dims.tolist())
    image.SetSpacing(*spacing.tolist())
    image.GetPointData().SetScalars(numpy_support.numpy_to_vtk(labels.ravel(), deep=True))
    return image


def write_nifti(image, path):
    writer = vtkNIFTIImageWriter()
    writer.SetFileName(path)
    writer.SetInputData(image)
    writer.Write()


if __name__ == "__main__":
    write_nifti(rippled_ellipsoid(int(sys.argv[2]), float(sys.argv[3])), sys.argv[1])
