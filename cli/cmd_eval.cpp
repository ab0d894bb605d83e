// `medmesh eval RESULT REFERENCE`: every quality metric of docs/algorithms.md, "Metrics" (distances in mm)
// as a table, or as exactly one JSON object on stdout with --json.
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>

#include "commands.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/metrics/evaluate.hpp"
#include "medmesh/metrics/slice_consistency.hpp"
#include "medmesh/metrics/slice_error_bins.hpp"
#include "medmesh/volume/volume_io.hpp"

namespace {

struct EvalOptions {
  std::string result, reference, input, slices;
  bool json = false;
  std::size_t samples = medmesh::metrics::SurfaceDistanceParams{}.samples;
  std::uint64_t seed = medmesh::metrics::SurfaceDistanceParams{}.seed;
  bool same_connectivity = false;
  bool no_self_intersections = false;
};

void print_table(const medmesh::metrics::EvalReport& r) {
  const auto& d = r.distance;
  auto row = [](const char* name, double value, const char* unit) {
    std::printf("  %-34s %14.6g %s\n", name, value, unit);
  };
  std::printf("meshes\n  result     %zu vertices, %zu faces\n  reference  %zu vertices, %zu faces\n", r.result_vertices,
              r.result_faces, r.reference_vertices, r.reference_faces);
  std::printf("surface distance (vertices + samples)     symmetric    result->ref    ref->result\n");
  auto dist = [](const char* name, double s, double a, double b) {
    std::printf("  %-36s %12.6g %14.6g %14.6g mm\n", name, s, a, b);
  };
  dist("mean", d.symmetric.mean, d.result_to_reference.mean, d.reference_to_result.mean);
  dist("rms", d.symmetric.rms, d.result_to_reference.rms, d.reference_to_result.rms);
  dist("p95", d.symmetric.p95, d.result_to_reference.p95, d.reference_to_result.p95);
  dist("hausdorff", d.symmetric.max, d.result_to_reference.max, d.reference_to_result.max);
  row("E_v (Sun 2007)", d.e_v, "mm");
  std::printf("  vertex distance histogram (result vertices)\n");
  for (std::size_t b = 0; b < d.vertex_histogram.percent.size(); ++b)
    std::printf("    [%9.4g, %9.4g%c %7.3f %%\n", d.vertex_histogram.edges[b], d.vertex_histogram.edges[b + 1],
                b + 1 == d.vertex_histogram.percent.size() ? ']' : ')', d.vertex_histogram.percent[b]);
  std::printf("volume\n");
  row("result", r.volume.result_signed, "mm^3 (signed)");
  row("reference", r.volume.reference_signed, "mm^3 (signed)");
  row("ratio |result| / |reference|", r.volume.ratio, "");
  std::printf("normals (nearest reference face)\n");
  row("mean angular error", r.normals.mean_deg, "deg");
  row("rms angular error", r.normals.rms_deg, "deg");
  if (r.normals_same_connectivity) {
    row("mean error, same connectivity", r.normals_same_connectivity->mean_deg, "deg");
    row("rms error, same connectivity", r.normals_same_connectivity->rms_deg, "deg");
  }
  std::printf("triangle quality of the result (q = 2r/R)\n");
  row("mean q", r.aspect.mean_q, "");
  row("min q", r.aspect.min_q, "");
  row("share q < 0.2", r.aspect.share_below_0_2, "");
  row("mean q' = 4sqrt3 A / sum l^2", r.aspect.mean_q_prime, "");
  std::printf("  q histogram (%%):");
  for (double p : r.aspect.histogram_percent) std::printf(" %.2f", p);
  std::printf("\nsmoothness (RMS mean curvature)\n");
  row("result", r.smoothness, "1/mm");
  row("reference", r.reference_smoothness, "1/mm");
  std::printf("defects of the result\n");
  if (!r.self_intersections)
    std::printf("  self-intersecting face pairs       not computed\n");
  else if (r.self_intersections->skipped)
    std::printf("  self-intersecting face pairs       skipped (mesh above the face cap)\n");
  else
    std::printf(
        "  self-intersecting face pairs       %zu%s%s\n", r.self_intersections->pairs,
        r.self_intersections->capped ? " (capped)" : "",
        r.self_intersections->faces_not_tested
            ? (" (" + std::to_string(r.self_intersections->faces_not_tested) + " non-manifold faces not tested)")
                  .c_str()
            : "");
  if (r.flipped_faces) std::printf("  flipped faces against the input   %zu\n", *r.flipped_faces);
}

void print_bins(const medmesh::metrics::SliceErrorBins& b) {
  using medmesh::metrics::SliceErrorBins;
  std::printf("reference->result distance by height between kept slices (0 = on a slice, 0.5 = half-way)\n");
  for (std::size_t i = 0; i < SliceErrorBins::kHeightBins; ++i)
    std::printf("  t [%.1f, %.1f)  %12.6g mm  (%zu vertices)\n", 0.5 * double(i) / SliceErrorBins::kHeightBins,
                0.5 * double(i + 1) / SliceErrorBins::kHeightBins, b.height_mean[i], b.height_count[i]);
  std::printf("reference->result distance by |n.d| (0 = wall, 1 = cap)\n");
  for (std::size_t i = 0; i < 4; ++i)
    std::printf("  |n.d| [%.1f, %.1f)  %12.6g mm  (%zu vertices)\n", SliceErrorBins::kOrientationEdges[i],
                SliceErrorBins::kOrientationEdges[i + 1], b.orientation_mean[i], b.orientation_count[i]);
}

const medmesh::cli::CommandRegistration eval_command{
    "eval", "Quality metrics of a result mesh against a reference mesh (mm, degrees)", [](CLI::App& app) {
      auto options = std::make_shared<EvalOptions>();
      app.add_option("RESULT", options->result, "mesh to evaluate")->required()->check(CLI::ExistingFile);
      app.add_option("REFERENCE", options->reference, "reference mesh, same world frame")
          ->required()
          ->check(CLI::ExistingFile);
      app.add_flag("--json", options->json, "print one JSON object on stdout");
      app.add_option("--samples", options->samples, "area-uniform samples per mesh, besides vertices")
          ->capture_default_str();
      app.add_option("--seed", options->seed, "sampling seed")->capture_default_str();
      app.add_option("--input", options->input, "mesh the result was computed from (same faces): counts flipped faces")
          ->check(CLI::ExistingFile);
      app.add_flag("--same-connectivity", options->same_connectivity,
                   "also compare normals face by face when the face counts match");
      app.add_flag("--no-self-intersections", options->no_self_intersections, "skip the slowest metric");
      app.add_option(
             "--slices", options->slices,
             "thick-slice mask the result was reconstructed from: also bin the reference-to-result "
             "distance by height between its kept slices and by |n.d| (walls to caps), and count the kept-slice "
             "pixel centres on the wrong side of the result")
          ->check(CLI::ExistingFile);
      return [options] {
        const auto result = medmesh::io::read_mesh_file(options->result);
        const auto reference = medmesh::io::read_mesh_file(options->reference);
        std::optional<medmesh::Mesh> input;
        if (!options->input.empty()) input = medmesh::io::read_mesh_file(options->input);
        medmesh::metrics::EvalParams params;
        params.distance.samples = options->samples;
        params.distance.seed = options->seed;
        params.same_connectivity_normals = options->same_connectivity;
        params.self_intersections = !options->no_self_intersections;
        const medmesh::Progress progress([](std::string_view stage, double fraction) {
          medmesh::cli::print_progress(stage, fraction);
          return true;
        });
        const auto report = medmesh::metrics::evaluate(result, reference, params, input ? &*input : nullptr, progress);
        std::optional<medmesh::metrics::SliceErrorBins> bins;
        std::optional<medmesh::metrics::SliceConsistency> consistency;
        if (!options->slices.empty()) {
          const medmesh::MaskVolume mask = medmesh::volume::read_volume_file(options->slices);
          const medmesh::metrics::TriangleIndex index(result);
          bins = medmesh::metrics::slice_error_bins(index, reference, medmesh::metrics::slice_grid(mask));
          consistency = medmesh::metrics::slice_consistency(index, result, mask);
        }
        if (options->json) {
          nlohmann::json j = medmesh::metrics::to_json(report);
          if (bins) j["slice_bins"] = medmesh::metrics::to_json(*bins);
          if (consistency) j["slice_consistency"] = medmesh::metrics::to_json(*consistency);
          std::cout << j.dump(2) << "\n";
        } else {
          print_table(report);
          if (bins) print_bins(*bins);
          if (consistency)
            std::printf(
                "slice consistency\n  interior pixels on the wrong side   %zu of %zu\n"
                "  boundary pixels agreeing with the mask  %zu of %zu\n",
                consistency->interior_wrong, consistency->interior_pixels, consistency->boundary_agree,
                consistency->boundary_pixels);
        }
      };
    }};

}  // namespace
