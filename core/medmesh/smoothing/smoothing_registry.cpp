#include "medmesh/smoothing/smoothing_registry.hpp"

#include <cmath>
#include <functional>
#include <sstream>
#include <type_traits>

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
struct Range {
  double min, max;
  bool integral = false;
  bool open_min = false, open_max = false;
};

struct ParamSpec {
  double value;  // the default
  Range range;
};

constexpr Range kCount{0, 100000, true};
constexpr Range kFlag{0, 1, true};

using Values = std::map<std::string, double>;
using Runner = std::function<void(Mesh&, const MeshTopology&, const Values&, const Progress&, const std::string&)>;

struct Entry {
  std::string name, description;
  std::map<std::string, ParamSpec> params;
  Runner run;
  // Whether the filter reads the faces' neighbourhoods (MeshTopology::build); the others need only
  // the vertex rings, a third of the topology's cost on 1M faces.
  bool face_adjacency = false;
};

Entry with_face_adjacency(Entry e) {
  e.face_adjacency = true;
  return e;
}

// One field of a filter's parameter struct P, written once: its name, its range, and how to read
// and write it as a number (ints round, bools are 0/1, a two-valued enum is a 0/1 choice).
template <class P>
struct Field {
  std::string name;
  Range range;
  std::function<double(P)> get;
  std::function<void(P&, double)> set;
};

template <class P, class Access>
Field<P> number(std::string name, Access access, Range range) {
  return {std::move(name), range, [access](P p) { return static_cast<double>(access(p)); },
          [access](P& p, double v) {
            using T = std::remove_reference_t<decltype(access(p))>;
            if constexpr (std::is_same_v<T, bool>)
              access(p) = v != 0.0;
            else if constexpr (std::is_integral_v<T>)
              access(p) = static_cast<T>(std::lround(v));
            else
              access(p) = v;
          }};
}

template <class P, class Access, class E>
Field<P> choice(std::string name, Access access, E off, E on) {
  return {std::move(name), kFlag, [access, on](P p) { return access(p) == on ? 1.0 : 0.0; },
          [access, off, on](P& p, double v) { access(p) = v != 0.0 ? on : off; }};
}

// An entry from its parameter struct's defaults and field table: the table gives the listed
// defaults and ranges and fills a copy of `defaults` from the checked values before `run`.
template <class P>
Entry entry(std::string name, std::string description, const P& defaults, std::vector<Field<P>> fields,
            std::function<void(Mesh&, const MeshTopology&, const P&, const Progress&, const std::string&)> run) {
  std::map<std::string, ParamSpec> params;
  for (const auto& f : fields) params[f.name] = {f.get(defaults), f.range};
  return {std::move(name), std::move(description), std::move(params),
          [defaults, fields = std::move(fields), run = std::move(run)](Mesh& m, const MeshTopology& t, const Values& v,
                                                                       const Progress& p, const std::string& stage) {
            P q = defaults;
            for (const auto& f : fields) f.set(q, v.at(f.name));
            run(m, t, q, p, stage);
          }};
}

#define MEDMESH_FIELD_ACCESS(member) ([](auto& q) -> auto& { return q.member; })

Entry laplacian_entry(bool cot) {
  LaplacianParams d;
  std::vector<Field<LaplacianParams>> fields = {
      number<LaplacianParams>("iterations", MEDMESH_FIELD_ACCESS(iterations), kCount),
      number<LaplacianParams>("lambda", MEDMESH_FIELD_ACCESS(lambda), {0, 1, false, true}),
      number<LaplacianParams>("fix_boundary", MEDMESH_FIELD_ACCESS(fix_boundary), kFlag)};
  if (cot) {
    d.weighting = LaplacianWeighting::Cotangent;
    fields.push_back(number<LaplacianParams>("c_max", MEDMESH_FIELD_ACCESS(cot.c_max), {0, 1e6, false, true}));
  }
  return entry<LaplacianParams>(cot ? "laplacian-cot" : "laplacian",
                                cot ? "Laplacian smoothing, clamped cotangent weights (the paper's eq. 4-6)"
                                    : "Laplacian smoothing, uniform weights",
                                d, std::move(fields),
                                [](Mesh& m, const MeshTopology& t, const LaplacianParams& q, const Progress& p,
                                   const std::string& stage) { laplacian_smoothing(m, t, q, {}, p, stage); });
}

Entry taubin_entry() {
  return entry<TaubinParams>("taubin", "Taubin 1995 lambda|mu smoothing, uniform weights (iterations = pairs)", {},
                             {number<TaubinParams>("iterations", MEDMESH_FIELD_ACCESS(iterations), kCount),
                              number<TaubinParams>("lambda", MEDMESH_FIELD_ACCESS(lambda), {0, 1, false, true}),
                              number<TaubinParams>("mu", MEDMESH_FIELD_ACCESS(mu), {-1, 0, false, false, true}),
                              number<TaubinParams>("fix_boundary", MEDMESH_FIELD_ACCESS(fix_boundary), kFlag)},
                             [](Mesh& m, const MeshTopology& t, const TaubinParams& q, const Progress& p,
                                const std::string& stage) { taubin_smoothing(m, t, q, {}, p, stage); });
}

Entry hc_entry(bool cot) {
  HcParams d;
  std::vector<Field<HcParams>> fields = {number<HcParams>("iterations", MEDMESH_FIELD_ACCESS(iterations), kCount),
                                         number<HcParams>("alpha", MEDMESH_FIELD_ACCESS(alpha), {0, 1}),
                                         number<HcParams>("beta", MEDMESH_FIELD_ACCESS(beta), {0, 1}),
                                         number<HcParams>("fix_boundary", MEDMESH_FIELD_ACCESS(fix_boundary), kFlag)};
  if (cot) {
    d.weighting = LaplacianWeighting::Cotangent;
    fields.push_back(number<HcParams>("c_max", MEDMESH_FIELD_ACCESS(cot.c_max), {0, 1e6, false, true}));
  }
  return entry<HcParams>(cot ? "hc-cot" : "hc",
                         cot ? "HC-Laplacian (Vollmer 1999), clamped cotangent weights; diverges on MC meshes"
                             : "HC-Laplacian (Vollmer 1999), uniform weights",
                         d, std::move(fields),
                         [](Mesh& m, const MeshTopology& t, const HcParams& q, const Progress& p,
                            const std::string& stage) { hc_smoothing(m, t, q, {}, p, stage); });
}

Entry unilateral_entry() {
  using P = UnilateralDenoisingParams;
  return entry<P>("unilateral", "Sun et al. 2007: unilateral normal filter, then vertex update (iterations = normal)",
                  {},
                  {number<P>("iterations", MEDMESH_FIELD_ACCESS(normal.iterations), kCount),
                   number<P>("threshold", MEDMESH_FIELD_ACCESS(normal.threshold), {-1, 1, false, true, true}),
                   number<P>("vertex_iterations", MEDMESH_FIELD_ACCESS(vertex.iterations), kCount),
                   number<P>("fix_boundary", MEDMESH_FIELD_ACCESS(vertex.fix_boundary), kFlag)},
                  [](Mesh& m, const MeshTopology& t, const P& q, const Progress& p, const std::string& stage) {
                    unilateral_denoising(m, t, q, p, stage);
                  });
}

Entry bilateral_entry() {
  using P = BilateralDenoisingParams;
  return entry<P>(
      "bilateral", "Zheng et al. 2011 local bilateral normal filter, then vertex update (iterations = n1)", {},
      {number<P>("iterations", MEDMESH_FIELD_ACCESS(normal.iterations), kCount),
       number<P>("sigma_s", MEDMESH_FIELD_ACCESS(normal.sigma_s), {0, 10, false, true}),
       number<P>("sigma_c_multiplier", MEDMESH_FIELD_ACCESS(normal.sigma_c_multiplier), {0, 100, false, true}),
       number<P>("vertex_iterations", MEDMESH_FIELD_ACCESS(vertex.iterations), kCount),
       number<P>("fix_boundary", MEDMESH_FIELD_ACCESS(vertex.fix_boundary), kFlag)},
      [](Mesh& m, const MeshTopology& t, const P& q, const Progress& p, const std::string& stage) {
        bilateral_denoising(m, t, q, p, stage);
      });
}

Entry windowed_sinc_entry() {
  using P = WindowedSincParams;
  return entry<P>("windowed-sinc", "Taubin-Zhang-Golub 1996 windowed sinc as VTK / 3D Slicer (Nuttall window)", {},
                  {number<P>("iterations", MEDMESH_FIELD_ACCESS(iterations), kCount),
                   number<P>("pass_band", MEDMESH_FIELD_ACCESS(pass_band), {0, 2, false, true, true}),
                   number<P>("normalize_coordinates", MEDMESH_FIELD_ACCESS(normalize_coordinates), kFlag),
                   number<P>("boundary_smoothing", MEDMESH_FIELD_ACCESS(boundary_smoothing), kFlag),
                   choice<P>("hamming_window", MEDMESH_FIELD_ACCESS(window), SincWindow::Nuttall, SincWindow::Hamming)},
                  [](Mesh& m, const MeshTopology& t, const P& q, const Progress& p, const std::string& stage) {
                    windowed_sinc(m, t, q, p, stage);
                  });
}

// Staircase detection (the paper's §4.1) on the mesh, then the staircase-sensitive Laplacian (eq. 4-7).
// The slice direction is the mesh's own (from its mask) when known, else estimated.
Entry staircase_laplacian_entry() {
  using P = staircase::StaircaseLaplacianParams;
  using staircase::StaircaseFalloff;
  return entry<P>(
      "staircase-laplacian", "Wei et al. 2018 staircase-sensitive cotangent Laplacian after staircase detection", {},
      {number<P>("iterations", MEDMESH_FIELD_ACCESS(iterations), kCount),
       number<P>("c_max", MEDMESH_FIELD_ACCESS(cot.c_max), {0, 1e6, false, true}),
       choice<P>("local_falloff", MEDMESH_FIELD_ACCESS(falloff), StaircaseFalloff::Global, StaircaseFalloff::Local),
       number<P>("local_radius_mm", MEDMESH_FIELD_ACCESS(local_radius_mm), {0, 1e4, false, true}),
       number<P>("local_floor", MEDMESH_FIELD_ACCESS(local_floor), {0, 1}),
       number<P>("restore_volume", MEDMESH_FIELD_ACCESS(restore_volume), kFlag),
       number<P>("fix_boundary", MEDMESH_FIELD_ACCESS(fix_boundary), kFlag)},
      [](Mesh& m, const MeshTopology& t, const P& q, const Progress& p, const std::string& stage) {
        // Both halves report under this method's own name, as every other entry does.
        const auto half = [&p, &stage](double begin) {
          return Progress([&p, &stage, begin](std::string_view, double fraction) {
            p.report(stage, begin + 0.5 * fraction);
            return true;
          });
        };
        const auto detection = staircase::detect_staircases(m, t, staircase::staircase_flags_only({}), half(0.0));
        staircase::staircase_laplacian(m, t, q, detection.staircase, half(0.5));
        p.report(stage, 1.0);  // also when no staircase vertex left the Laplacian nothing to do
      });
}

#undef MEDMESH_FIELD_ACCESS

const std::vector<Entry>& entries() {
  static const std::vector<Entry> table = {laplacian_entry(false),
                                           laplacian_entry(true),
                                           taubin_entry(),
                                           hc_entry(false),
                                           hc_entry(true),
                                           with_face_adjacency(unilateral_entry()),
                                           with_face_adjacency(bilateral_entry()),
                                           windowed_sinc_entry(),
                                           with_face_adjacency(staircase_laplacian_entry())};
  return table;
}

std::string describe_range(const Range& s) {
  std::ostringstream out;
  out << (s.open_min ? "(" : "[") << s.min << ", " << s.max << (s.open_max ? ")" : "]");
  if (s.integral) out << " (integer)";
  return out.str();
}

void check_value(const std::string& filter, const std::string& key, const Range& s, double value) {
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
    check_value(name, key, spec->second.range, value);
    values[key] = value;
  }
  if (mesh.empty()) throw Error(ErrorKind::Unusable, "filter '" + name + "': the mesh has no faces");
  const auto nv = static_cast<std::int32_t>(mesh.num_vertices());
  if (mesh.faces.size() > 0 && (mesh.faces.minCoeff() < 0 || mesh.faces.maxCoeff() >= nv))
    throw Error(ErrorKind::InvalidInput, "filter '" + name + "': a face refers to a missing vertex");
  progress.report(name, 0.0);
  const MeshTopology topo = it->face_adjacency ? MeshTopology::build(mesh) : MeshTopology::build_vertex_rings(mesh);
  it->run(mesh, topo, values, progress, name);
}

}  // namespace medmesh::smoothing
