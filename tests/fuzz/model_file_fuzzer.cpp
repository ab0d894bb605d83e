// libFuzzer target for medmesh::cascade::parse_model: model files are trusted less than code (a
// --models folder may be shared), so any bytes must give a model or a medmesh::Error. Without a
// valid checksum a mutated file stops at the checksum check; the fuzzer therefore checksums what
// it is given first, so the parser behind it (settings, stages, slice prior) is reached too. Run e.g.
//   ./model_file_fuzzer -max_len=65536 -dict=tests/fuzz/model.dict corpus/   (seed: models/*.mmodel.json)
#include <cstddef>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "medmesh/byte_encoding.hpp"
#include "medmesh/cascade/cascade_model.hpp"
#include "medmesh/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    (void)medmesh::cascade::parse_model(text);
  } catch (const medmesh::Error&) {}
  // The same document re-checksummed by the file format's rule (SHA-256 of the compact body without
  // "checksum"): the body's checks run whatever the mutation did. A model that loads must write.
  nlohmann::json doc = nlohmann::json::parse(text, nullptr, false);
  if (!doc.is_object()) return 0;
  doc.erase("checksum");
  doc["checksum"] = "sha256:" + medmesh::to_hex(medmesh::sha256_digest(doc.dump()));
  try {
    medmesh::cascade::CascadeModel model = medmesh::cascade::parse_model(doc.dump());
    (void)medmesh::cascade::serialize_model(model);
  } catch (const medmesh::Error&) {}
  return 0;
}
