// `medmesh synth`: training and test pairs (coarse stair-stepped MC mesh + staircase-free
// reference) from seeded analytic phantoms or from real high-resolution masks (--from-mask).
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "medmesh/error.hpp"
#include "medmesh/parameter_text.hpp"
#include "medmesh/synth/random.hpp"
#include "medmesh/synth/synth_pair.hpp"
#include "medmesh/volume/volume_io.hpp"

namespace {

using namespace medmesh;

// --k: "4", a range "2..6" (drawn per pair) or a list "2,3,5" (cycled over the pairs).
struct SliceSteps {
  std::vector<int> values;
  bool range = false;

  static SliceSteps parse(const std::string& text) {
    SliceSteps steps;
    auto to_int = [&](const std::string& part) {
      const auto value = parse_number(part);
      if (!value || *value != std::floor(*value) || *value < 1 || *value > 16)
        throw Error(ErrorKind::InvalidArgument,
                    "--k expects 1..16, a range like 2..6 or a list like 2,4; got '" + text + "'");
      return static_cast<int>(*value);
    };
    if (const auto dots = text.find(".."); dots != std::string::npos) {
      steps.range = true;
      steps.values = {to_int(text.substr(0, dots)), to_int(text.substr(dots + 2))};
      if (steps.values[0] > steps.values[1]) throw Error(ErrorKind::InvalidArgument, "--k range is empty: " + text);
      return steps;
    }
    std::stringstream list(text);
    for (std::string part; std::getline(list, part, ',');) steps.values.push_back(to_int(part));
    if (steps.values.empty()) throw Error(ErrorKind::InvalidArgument, "--k is empty");
    return steps;
  }
  int pick(std::size_t index, synth::Rng& rng) const {
    return range ? rng.uniform_int(values[0], values[1]) : values[index % values.size()];
  }
};

std::vector<synth::PhantomKind> parse_kinds(const std::string& text) {
  std::vector<synth::PhantomKind> kinds;
  std::stringstream list(text);
  for (std::string part; std::getline(list, part, ',');)
    if (!part.empty()) kinds.push_back(synth::parse_phantom_kind(part));
  if (kinds.empty()) throw Error(ErrorKind::InvalidArgument, "--kinds is empty");
  return kinds;
}

struct Options {
  std::string outdir;
  int count = 5;
  std::uint64_t seed = 1;
  std::string kinds = "blob,vessels,bone,sheet,torus";
  std::string k = "4";
  std::string axis = "auto";
  double hr_spacing = synth::PairParams{}.hr_spacing;
  double ref_spacing = synth::PairParams{}.ref_spacing;
  double noise = 0.0;
  double blur_sigma = synth::PairParams{}.blur_sigma_voxels;
  bool rotate = false;
  std::vector<std::string> masks;
  std::string name;
  bool json = false;
};

// nullopt: the mask's own slice axis (masks) or z (phantoms); "random" draws per pair.
std::optional<int> pick_axis(const std::string& axis, synth::Rng& rng) {
  if (axis == "x") return 0;
  if (axis == "y") return 1;
  if (axis == "z") return 2;
  if (axis == "random") return rng.uniform_int(0, 2);
  if (axis == "auto") return std::nullopt;
  throw Error(ErrorKind::InvalidArgument, "--axis expects x, y, z, random or auto; got '" + axis + "'");
}

std::string zero_padded(std::size_t value, int width) {
  std::ostringstream s;
  s << std::setw(width) << std::setfill('0') << value;
  return s.str();
}

void run(const Options& o) {
  if (o.count < 1 || o.count > 100000) throw Error(ErrorKind::InvalidArgument, "--count must be in 1..100000");
  const SliceSteps steps = SliceSteps::parse(o.k);
  const std::vector<synth::PhantomKind> kinds = parse_kinds(o.kinds);
  const std::filesystem::path outdir(o.outdir);
  const bool from_masks = !o.masks.empty();
  const std::size_t total = from_masks ? o.masks.size() : static_cast<std::size_t>(o.count);
  nlohmann::json summary = {{"outdir", outdir.string()}, {"seed", o.seed}, {"pairs", nlohmann::json::array()}};

  for (std::size_t i = 0; i < total; ++i) {
    const auto start = std::chrono::steady_clock::now();
    // Every per-pair choice comes from a stream derived from (seed, index): pairs are
    // reproducible one by one, whatever --count is.
    synth::Rng rng = synth::Rng::derived(o.seed, i);
    const std::uint64_t pair_seed = rng.next();
    synth::PairParams params;
    params.k = steps.pick(i, rng);
    params.axis = pick_axis(o.axis, rng);
    params.hr_spacing = o.hr_spacing;
    params.ref_spacing = o.ref_spacing;
    params.blur_sigma_voxels = o.blur_sigma;
    params.noise.amplitude_voxels = o.noise;
    params.noise.seed = pair_seed;
    const Progress progress([&](std::string_view stage, double fraction) {
      cli::print_progress(stage, (static_cast<double>(i) + std::min(fraction, 0.999)) / static_cast<double>(total));
      return true;
    });

    synth::SynthPair pair;
    std::string name, kind;
    if (from_masks) {
      const std::filesystem::path mask_path(o.masks[i]);
      const MaskVolume hr = volume::read_volume_file(mask_path);
      pair = synth::make_mask_pair(hr, params, progress);
      std::string stem = o.name.empty() ? mask_path.parent_path().filename().string() : o.name;
      if (stem.empty()) stem = "mask";
      if (!o.name.empty() && total > 1) stem += "_" + zero_padded(i, 3);
      name = stem + "_k" + std::to_string(params.k) + pair.meta["axis"].get<std::string>();
      kind = "mask";
      pair.meta["source_mask"] = std::filesystem::absolute(mask_path).string();
    } else {
      const synth::PhantomKind phantom_kind = kinds[i % kinds.size()];
      std::unique_ptr<synth::Phantom> phantom = synth::make_phantom(phantom_kind, pair_seed);
      if (o.rotate) phantom = synth::rotate_phantom(std::move(phantom), rng.rotation());
      pair = synth::make_phantom_pair(*phantom, params, progress);
      kind = synth::to_string(phantom_kind);
      name = (o.name.empty() ? std::string("synth") : o.name) + "_" + kind + "_" + zero_padded(i, 3);
    }
    pair.meta["name"] = name;
    pair.meta["seed"] = pair_seed;
    pair.meta["base_seed"] = o.seed;
    pair.meta["index"] = i;
    const std::filesystem::path dir = outdir / name;
    synth::write_pair(pair, dir);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    summary["pairs"].push_back({{"name", name},
                                {"path", dir.string()},
                                {"kind", kind},
                                {"seed", pair_seed},
                                {"k", params.k},
                                {"axis", pair.meta["axis"]},
                                {"coarse_faces", pair.coarse.num_faces()},
                                {"reference_faces", pair.reference.num_faces()},
                                {"volumes_mm3", pair.meta["volumes_mm3"]},
                                {"seconds", seconds}});
  }
  cli::print_progress("synth", 1.0);

  if (o.json) {
    std::cout << summary.dump(2) << "\n";
    return;
  }
  for (const auto& p : summary["pairs"])
    std::cout << p["name"].get<std::string>() << "  " << p["kind"].get<std::string>() << "  k=" << p["k"]
              << " axis=" << p["axis"].get<std::string>() << "  coarse " << p["coarse_faces"] << " faces, reference "
              << p["reference_faces"] << " faces  " << std::fixed << std::setprecision(2) << p["seconds"].get<double>()
              << " s  -> " << p["path"].get<std::string>() << "\n";
}

const cli::CommandRegistration synth_command{
    "synth", "Generate coarse/reference training pairs from phantoms or real HR masks", [](CLI::App& app) {
      auto options = std::make_shared<Options>();
      app.add_option("outdir", options->outdir, "Output folder; one sub-folder per pair")->required();
      app.add_option("--count", options->count, "Number of phantom pairs")->capture_default_str();
      app.add_option("--seed", options->seed, "Base seed; same seed, same files")->capture_default_str();
      app.add_option("--kinds", options->kinds, "Phantom kinds, cycled: blob,vessels,bone,sheet,torus,sphere")
          ->capture_default_str();
      app.add_option("--k", options->k, "Keep every k-th slice: 4, a range 2..6 (drawn) or a list 2,3,5 (cycled)")
          ->capture_default_str();
      app.add_option("--axis", options->axis,
                     "Slice axis x|y|z|random|auto (auto: z for phantoms, the largest-spacing axis for masks)")
          ->capture_default_str();
      app.add_option("--hr-spacing", options->hr_spacing, "Phantom HR mask spacing (mm)")->capture_default_str();
      app.add_option("--ref-spacing", options->ref_spacing, "Phantom reference grid spacing (mm)")
          ->capture_default_str();
      app.add_option("--noise", options->noise, "In-slice contour noise amplitude (voxels)")->capture_default_str();
      app.add_option("--blur-sigma", options->blur_sigma, "Mask pairs: blur of the HR indicator (voxels)")
          ->capture_default_str();
      app.add_flag("--rotate", options->rotate, "Randomly rotate each phantom (oblique slice axis)");
      app.add_option("--from-mask", options->masks, "Real HR mask (NIfTI/NRRD); repeatable; one pair each")
          ->check(CLI::ExistingFile);
      app.add_option("--name", options->name, "Case-name prefix");
      app.add_flag("--json", options->json, "Summary as one JSON object on stdout");
      return [options] { run(*options); };
    }};

}  // namespace
