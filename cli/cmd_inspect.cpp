// `medmesh inspect IN [--json]`: counts, bounding box, area and volume, and what mesh cleaning
// finds (duplicates, degenerate faces, boundary, non-manifold edges/vertices, components).
#include <iostream>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/topology/mesh_cleaning.hpp"

namespace {

nlohmann::json inspect(const std::string& path) {
  const medmesh::Mesh mesh = medmesh::io::read_mesh_file(path);
  medmesh::Mesh cleaned = mesh;
  const medmesh::topology::CleaningReport r = medmesh::topology::clean_mesh(cleaned);
  const medmesh::Vec3 lo = mesh.vertices.colwise().minCoeff(), hi = mesh.vertices.colwise().maxCoeff();
  const auto format = medmesh::io::mesh_format_from_path(path);
  nlohmann::json j;
  j["file"] = path;
  j["format"] = format ? medmesh::io::to_string(*format) : "sniffed";
  j["vertices"] = mesh.num_vertices();
  j["faces"] = mesh.num_faces();
  j["bbox_min_mm"] = {lo.x(), lo.y(), lo.z()};
  j["bbox_max_mm"] = {hi.x(), hi.y(), hi.z()};
  j["bbox_extent_mm"] = {hi.x() - lo.x(), hi.y() - lo.y(), hi.z() - lo.z()};
  j["area_mm2"] = medmesh::surface_area(cleaned);
  // Of the cleaned, outward-oriented mesh; meaningful when closed.
  j["volume_mm3"] = medmesh::signed_volume(cleaned);
  j["cleaning"] = {{"merged_vertices", r.merged_vertices},
                   {"removed_degenerate_faces", r.removed_degenerate_faces},
                   {"removed_duplicate_faces", r.removed_duplicate_faces},
                   {"removed_unreferenced_vertices", r.removed_unreferenced_vertices},
                   {"flipped_faces", r.flipped_faces},
                   {"non_manifold_edges", r.non_manifold_edges},
                   {"non_manifold_vertices", r.non_manifold_vertices},
                   {"boundary_edges", r.boundary_edges},
                   {"components", r.components},
                   {"closed", r.closed},
                   {"orientable", r.orientable},
                   {"clean_vertices", cleaned.num_vertices()},
                   {"clean_faces", cleaned.num_faces()}};
  return j;
}

void print_text(const nlohmann::json& j) {
  auto triple = [](const nlohmann::json& a) { return a[0].dump() + " " + a[1].dump() + " " + a[2].dump(); };
  std::cout << j["file"].get<std::string>() << "\n"
            << "  vertices " << j["vertices"] << ", faces " << j["faces"] << "\n"
            << "  bbox min " << triple(j["bbox_min_mm"]) << " mm, max " << triple(j["bbox_max_mm"]) << " mm\n"
            << "  area " << j["area_mm2"] << " mm^2, volume " << j["volume_mm3"] << " mm^3\n";
  for (const auto& [key, value] : j["cleaning"].items()) std::cout << "  " << key << " " << value << "\n";
}

const medmesh::cli::CommandRegistration inspect_command{
    "inspect", "Print counts, bounding box, area, volume and topology defects of a mesh", [](CLI::App& app) {
      auto path = std::make_shared<std::string>();
      auto json = std::make_shared<bool>(false);
      app.add_option("IN", *path, "mesh file")->required()->check(CLI::ExistingFile);
      app.add_flag("--json", *json, "one JSON object on stdout");
      return [path, json] {
        const nlohmann::json j = inspect(*path);
        if (*json)
          std::cout << j.dump() << "\n";
        else
          print_text(j);
      };
    }};

}  // namespace
