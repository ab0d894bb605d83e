#include "medmesh/smoothing/smoothing_registry.hpp"

#include <cmath>
#include <functional>
#include <sstream>

#include "medmesh/error.hpp"
#include "medmesh/filters/bilateral_normal_filter.hpp"
#include "medmesh/filters/hc_smoothing.hpp"
#include "medmesh/filters/laplacian_smoothing.hpp"
#include "medmesh/filters/taubin_smoothing.hpp"
#include "medmesh/filters/unilateral_normal_filter.hpp"
#include "medmesh/filters/windowed_sinc.hpp"
#include "medmesh/staircase/detect_staircases.hpp"
#include "medmesh/staircase/staircase_laplacian.hpp"

namespace medmesh::smoothing {

using namespace medmesh::filters;  // the filter functions this table names

namespace {

// Admissible values of one parameter: [min, max] (or open ends), optionally integral.
struct ParamSpec {
  double value;
  double min, max;
  bool integral = false;
  bool open_min = false, open_max = false;
};

ParamSpec count(double value) { return {value, 0, 100000, true}; }
ParamSpec flag(double value) { return {value, 0, 1, true}; }

using Values = std::map<std::string, double>;
using Runner = std::function<void(Mesh&, const MeshTopology&, const Values&, const Progress&, const std::string&)>;

struct Entry {
  std::string name, description;
  std::map<std::string, ParamSpec> params;
  Runner run;
};

int as_int(const Values& v, const char* key) { return static_cast<int>(std::lround(v.at(key))); }
bool as_bool(const Values& v, const char* key) { return v.at(key) != 0.0; }

Entry laplacian_entry(bool cot) {
  const LaplacianParams d;
  std::map<std::string, ParamSpec> params = {{"iterations", count(d.iterations)},
                                             {"lambda", {d.lambda, 0, 1, false, true}},
                                             {"fix_boundary", flag(d.fix_boundary)}};
  if (cot) params["c_max"] = {d.cot.c_max, 0, 1e6, false, true};
  return {cot ? "laplacian-cot" : "laplacian",
          cot ? "Laplacian smoothing, clamped cotangent weights (the paper's eq. 4-6)"
              : "Laplacian smoothing, uniform weights",
          params, [cot](Mesh& m, const MeshTopology& t, const Values& v, const Progress& p, const std::string& stage) {
            LaplacianParams q;
            q.iterations = as_int(v, "iterations");
            q.lambda = v.at("lambda");
            q.fix_boundary = as_bool(v, "fix_boundary");
            if (cot) {
              q.weighting = LaplacianWeighting::Cotangent;
              q.cot.c_max = v.at("c_max");
            }
            laplacian_smoothing(m, t, q, {}, p, stage);
          }};
}

Entry taubin_entry() {
  const TaubinParams d;
  return {"taubin",
          "Taubin 1995 lambda|mu smoothing, uniform weights (iterations = pairs)",
          {{"iterations", count(d.iterations)},
           {"lambda", {d.lambda, 0, 1, false, true}},
           {"mu", {d.mu, -1, 0, false, false, true}},
           {"fix_boundary", flag(d.fix_boundary)}},
          [](Mesh& m, const MeshTopology& t, const Values& v, const Progress& p, const std::string& stage) {
            TaubinParams q;
            q.iterations = as_int(v, "iterations");
            q.lambda = v.at("lambda");
            q.mu = v.at("mu");
            q.fix_boundary = as_bool(v, "fix_boundary");
            taubin_smoothing(m, t, q, {}, p, stage);
          }};
}

Entry hc_entry(bool cot) {
  const HcParams d;
  std::map<std::string, ParamSpec> params = {{"iterations", count(d.iterations)},
                                             {"alpha", {d.alpha, 0, 1}},
                                             {"beta", {d.beta, 0, 1}},
                                             {"fix_boundary", flag(d.fix_boundary)}};
  if (cot) params["c_max"] = {d.cot.c_max, 0, 1e6, false, true};
  return {cot ? "hc-cot" : "hc",
          cot ? "HC-Laplacian (Vollmer 1999), clamped cotangent weights; diverges on MC meshes"
              : "HC-Laplacian (Vollmer 1999), uniform weights",
          params, [cot](Mesh& m, const MeshTopology& t, const Values& v, const Progress& p, const std::string& stage) {
            HcParams q;
            q.iterations = as_int(v, "iterations");
            q.alpha = v.at("alpha");
            q.beta = v.at("beta");
            q.fix_boundary = as_bool(v, "fix_boundary");
            if (cot) {
              q.weighting = LaplacianWeighting::Cotangent;
              q.cot.c_max = v.at("c_max");
            }
            hc_smoothing(m, t, q, {}, p, stage);
          }};
}

Entry unilateral_entry() {
  const UnilateralDenoisingParams d;
  return {"unilateral",
          "Sun et al. 2007: unilateral normal filter, then vertex update (iterations = normal)",
          {{"iterations", count(d.normal.iterations)},
           {"threshold", {d.normal.threshold, -1, 1, false, true, true}},
           {"vertex_iterations", count(d.vertex.iterations)},
           {"fix_boundary", flag(d.vertex.fix_boundary)}},
          [](Mesh& m, const MeshTopology& t, const Values& v, const Progress& p, const std::string& stage) {
            UnilateralDenoisingParams q;
            q.normal.iterations = as_int(v, "iterations");
            q.normal.threshold = v.at("threshold");
            q.vertex.iterations = as_int(v, "vertex_iterations");
            q.vertex.fix_boundary = as_bool(v, "fix_boundary");
            unilateral_denoising(m, t, q, p, stage);
          }};
}

Entry bilateral_entry() {
  const BilateralDenoisingParams d;
  return {"bilateral",
          "Zheng et al. 2011 local bilateral normal filter, then vertex update (iterations = n1)",
          {{"iterations", count(d.normal.iterations)},
           {"sigma_s", {d.normal.sigma_s, 0, 10, false, true}},
           {"sigma_c_multiplier", {d.normal.sigma_c_multiplier, 0, 100, false, true}},
           {"vertex_iterations", count(d.vertex.iterations)},
           {"fix_boundary", flag(d.vertex.fix_boundary)}},
          [](Mesh& m, const MeshTopology& t, const Values& v, const Progress& p, const std::string& stage) {
            BilateralDenoisingParams q;
            q.normal.iterations = as_int(v, "iterations");
            q.normal.sigma_s = v.at("sigma_s");
            q.normal.sigma_c_multiplier = v.at("sigma_c_multiplier");
            q.vertex.iterations = as_int(v, "vertex_iterations");
            q.vertex.fix_boundary = as_bool(v, "fix_boundary");
            bilateral_denoising(m, t, q, p, stage);
          }};
}

Entry windowed_sinc_entry() {
  const WindowedSincParams d;
  return {"windowed-sinc",
          "Taubin-Zhang-Golub 1996 windowed sinc as VTK / 3D Slicer (Nuttall window)",
          {{"iterations", count(d.iterations)},
           {"pass_band", {d.pass_band, 0, 2, false, true, true}},
           {"normalize_coordinates", flag(d.normalize_coordinates)},
           {"boundary_smoothing", flag(d.boundary_smoothing)},
           {"hamming_window", flag(d.window == SincWindow::Hamming)}},
          [](Mesh& m, const MeshTopology& t, const Values& v, const Progress& p, const std::string& stage) {
            WindowedSincParams q;
            q.iterations = as_int(v, "iterations");
            q.pass_band = v.at("pass_band");
            q.normalize_coordinates = as_bool(v, "normalize_coordinates");
            q.boundary_smoothing = as_bool(v, "boundary_smoothing");
            q.window = as_bool(v, "hamming_window") ? SincWindow::Hamming : SincWindow::Nuttall;
            windowed_sinc(m, t, q, p, stage);
          }};
}

// Staircase detection (the paper's §4.1) on the mesh, then the staircase-sensitive Laplacian (eq. 4-7).
// The slice direction is the mesh's own (from its mask) when known, else estimated.
Entry staircase_laplacian_entry() {
  const staircase::StaircaseLaplacianParams d;
  return {"staircase-laplacian",
          "Wei et al. 2018 staircase-sensitive cotangent Laplacian after staircase detection",
          {{"iterations", count(d.iterations)},
           {"c_max", {d.cot.c_max, 0, 1e6, false, true}},
           {"local_falloff", flag(d.falloff == staircase::StaircaseFalloff::Local)},
           {"local_radius_mm", {d.local_radius_mm, 0, 1e4, false, true}},
           {"local_floor", {d.local_floor, 0, 1}},
           {"restore_volume", flag(d.restore_volume)},
           {"fix_boundary", flag(d.fix_boundary)}},
          [](Mesh& m, const MeshTopology& t, const Values& v, const Progress& p, const std::string& stage) {
            staircase::StaircaseLaplacianParams q;
            q.iterations = as_int(v, "iterations");
            q.cot.c_max = v.at("c_max");
            q.falloff =
                as_bool(v, "local_falloff") ? staircase::StaircaseFalloff::Local : staircase::StaircaseFalloff::Global;
            q.local_radius_mm = v.at("local_radius_mm");
            q.local_floor = v.at("local_floor");
            q.restore_volume = as_bool(v, "restore_volume");
            q.fix_boundary = as_bool(v, "fix_boundary");
            // Both halves report under this method's own name, as every other entry does.
            const auto half = [&p, &stage](double begin) {
              return Progress([&p, &stage, begin](std::string_view, double fraction) {
                p.report(stage, begin + 0.5 * fraction);
                return true;
              });
            };
            const auto detection = staircase::detect_staircases(m, t, {}, half(0.0));
            staircase::staircase_laplacian(m, t, q, detection.staircase, half(0.5));
            p.report(stage, 1.0);  // also when no staircase vertex left the Laplacian nothing to do
          }};
}

const std::vector<Entry>& entries() {
  static const std::vector<Entry> table = {laplacian_entry(false), laplacian_entry(true), taubin_entry(),
                                           hc_entry(false),        hc_entry(true),        unilateral_entry(),
                                           bilateral_entry(),      windowed_sinc_entry(), staircase_laplacian_entry()};
  return table;
}

std::string describe_range(const ParamSpec& s) {
  std::ostringstream out;
  out << (s.open_min ? "(" : "[") << s.min << ", " << s.max << (s.open_max ? ")" : "]");
  if (s.integral) out << " (integer)";
  return out.str();
}

void check_value(const std::string& filter, const std::string& key, const ParamSpec& s, double value) {
  const bool ok = std::isfinite(value) && (s.open_min ? value > s.min : value >= s.min) &&
                  (s.open_max ? value < s.max : value <= s.max) && (!s.integral || value == std::round(value));
  if (!ok) {
    std::ostringstream out;
    out << "filter '" << filter << "': " << key << " = " << value << " is outside " << describe_range(s);
    throw Error(ErrorKind::InvalidArgument, out.str());
  }
}

}  // namespace

const std::vector<FilterInfo>& available_filters() {
  static const std::vector<FilterInfo> infos = [] {
    std::vector<FilterInfo> out;
    for (const auto& e : entries()) {
      FilterInfo info{e.name, e.description, {}};
      for (const auto& [key, spec] : e.params) info.defaults[key] = spec.value;
      out.push_back(std::move(info));
    }
    return out;
  }();
  return infos;
}

void apply_filter(Mesh& mesh, const std::string& name, const FilterOverrides& overrides, const Progress& progress) {
  const auto& table = entries();
  const auto it = std::find_if(table.begin(), table.end(), [&](const Entry& e) { return e.name == name; });
  if (it == table.end()) {
    std::string known;
    for (const auto& e : table) known += (known.empty() ? "" : ", ") + e.name;
    throw Error(ErrorKind::InvalidArgument, "unknown filter '" + name + "' (known: " + known + ")");
  }
  Values values;
  for (const auto& [key, spec] : it->params) values[key] = spec.value;
  for (const auto& [key, value] : overrides) {
    const auto spec = it->params.find(key);
    if (spec == it->params.end()) {
      std::string known;
      for (const auto& [k, s] : it->params) known += (known.empty() ? "" : ", ") + k;
      throw Error(ErrorKind::InvalidArgument,
                  "filter '" + name + "' has no parameter '" + key + "' (it has: " + known + ")");
    }
    check_value(name, key, spec->second, value);
    values[key] = value;
  }
  if (mesh.empty()) throw Error(ErrorKind::Unusable, "filter '" + name + "': the mesh has no faces");
  const auto nv = static_cast<std::int32_t>(mesh.num_vertices());
  if (mesh.faces.size() > 0 && (mesh.faces.minCoeff() < 0 || mesh.faces.maxCoeff() >= nv))
    throw Error(ErrorKind::InvalidInput, "filter '" + name + "': a face refers to a missing vertex");
  progress.report(name, 0.0);
  const MeshTopology topo = MeshTopology::build(mesh);
  it->run(mesh, topo, values, progress, name);
}

}  // namespace medmesh::smoothing
