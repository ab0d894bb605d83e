// libFuzzer target for medmesh::volume::read_volume_layers, in process (sandbox off: the fuzzer is
// the sandbox): NIfTI through nifti_clib, NRRD through teem (after medmesh's own header scan),
// DICOM SEG through DCMTK. The first byte picks the format (or sniffing), the rest is the file.
// Any exception other than medmesh::Error, and any crash or sanitizer report, is a finding. Run e.g.
//   ./read_volume_fuzzer -rss_limit_mb=2048 -max_len=65536 -dict=tests/fuzz/volume.dict corpus/
#include <cstddef>
#include <cstdint>

#include "medmesh/error.hpp"
#include "medmesh/volume/volume_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  using medmesh::volume::VolumeFormat;
  constexpr VolumeFormat formats[] = {VolumeFormat::Nifti, VolumeFormat::NiftiGz, VolumeFormat::Nrrd,
                                      VolumeFormat::DicomSeg};
  const std::uint8_t selector = data[0] % 5;
  const std::optional<VolumeFormat> format =
      selector < 4 ? std::optional<VolumeFormat>(formats[selector]) : std::nullopt;
  medmesh::InputLimits limits;
  limits.max_input_bytes = 1 << 20;
  limits.max_voxels = 1 << 18;  // small grids decode fast; larger claims still reach the size checks
  try {
    const medmesh::volume::LabelLayers layers = medmesh::volume::read_volume_layers(
        {data + 1, size - 1}, format, limits, medmesh::DecodeOptions{.sandboxed = false});
    (void)layers.present_labels();  // a decoded volume must be safe to read
  } catch (const medmesh::Error&) {}
  return 0;
}
