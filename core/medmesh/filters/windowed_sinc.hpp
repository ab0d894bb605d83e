#pragma once
// Taubin, Zhang, Golub 1996 windowed sinc low pass: Chebyshev polynomial of the uniform Laplacian,
// like vtkWindowedSincPolyDataFilter: 20 iterations, pass band 0.1, Nuttall window (VTK 9.4).
#include <string_view>
#include <vector>

#include "medmesh/mesh.hpp"
#include "medmesh/progress.hpp"

namespace medmesh::filters {

enum class SincWindow { Nuttall, Hamming };

struct WindowedSincParams {
  int iterations = 20;                      // degree of the Chebyshev expansion = Laplacian applications
  double pass_band = 0.1;                   // k_PB in (0, 2); 3D Slicer passes 10^(−4·factor), 0.01 by default
  SincWindow window = SincWindow::Nuttall;  // Hamming changed the overall size by up to 1 %
  bool normalize_coordinates = true;        // as Slicer: centre on the bounding box, divide by diagonal
  // Off (as Slicer): boundary vertices stay fixed. On (VTK's default): a boundary vertex with two
  // boundary edges turning by less than edge_angle_degrees moves along its boundary neighbours.
  bool boundary_smoothing = false;
  double edge_angle_degrees = 15.0;
};

// Filter coefficients c_0..c_N (window included) after VTK's Newton search on the offset σ that
// makes the transfer function 1 at the pass band; exposed for tests.
std::vector<double> windowed_sinc_coefficients(const WindowedSincParams& params);

void windowed_sinc(Mesh& mesh, const MeshTopology& topo, const WindowedSincParams& params,
                   const Progress& progress = {}, std::string_view stage = "windowed-sinc");

}  // namespace medmesh::filters
