// Draco .drc through libdraco 1.5.5 (docs/architecture.md, "Third-party libraries"): positions (plus optional
// per-vertex labels), Edgebreaker set explicitly (speed 10 would silently pick sequential), 16-bit positions.
#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <draco/metadata/geometry_metadata.h>

#include <new>

#include "medmesh/error.hpp"
#include "medmesh/io/codecs.hpp"

namespace medmesh::io::detail {
namespace {

// The few fields of a Draco 2.2 stream ahead of its connectivity (Draco bitstream specification:
// header, metadata, sequential / edgebreaker connectivity data). Draco sizes its corner table
// from the declared face count before it reads a face (google/draco#1169: a 50-byte stream asked
// for 11 GB in tests/fuzz), and no decoder option bounds it, so the counts are read and held to
// the limits here first.
class DracoHeaderReader {
 public:
  explicit DracoHeaderReader(std::span<const std::uint8_t> bytes) : bytes_(bytes) {}
  std::uint8_t byte() {
    if (at_ >= bytes_.size()) truncated();
    return bytes_[at_++];
  }
  std::uint64_t varint() {  // LEB128, at most 5 bytes for a uint32 as Draco decodes it
    std::uint64_t value = 0;
    for (int shift = 0; shift < 35; shift += 7) {
      const std::uint8_t b = byte();
      value |= static_cast<std::uint64_t>(b & 0x7f) << shift;
      if (!(b & 0x80)) return value;
    }
    throw Error(ErrorKind::InvalidInput, "malformed Draco header: a count longer than 5 bytes");
  }
  void skip(std::uint64_t n) {
    if (n > bytes_.size() - at_) truncated();
    at_ += static_cast<std::size_t>(n);
  }
  // Attribute and geometry metadata: entries (name, value) and named sub-metadata, any depth.
  void skip_metadata() {
    const std::uint64_t attribute_metadata = varint();
    for (std::uint64_t i = 0; i <= attribute_metadata; ++i) {  // the last one is the geometry's
      if (i < attribute_metadata) varint();                    // attribute unique id
      for (std::uint64_t pending = 1, named = 0; pending > 0; --pending, named = 1) {
        if (named) skip(byte());
        for (std::uint64_t entries = varint(); entries > 0; --entries) {
          skip(byte());
          skip(varint());
        }
        const std::uint64_t children = varint();
        if (children > bytes_.size() - at_) truncated();
        pending += children;
      }
    }
  }

 private:
  [[noreturn]] static void truncated() { throw Error(ErrorKind::InvalidInput, "Draco stream truncated in its header"); }
  std::span<const std::uint8_t> bytes_;
  std::size_t at_ = 0;
};

void check_declared_counts(std::span<const std::uint8_t> bytes, const InputLimits& limits) {
  DracoHeaderReader in(bytes);
  in.skip(5);  // "DRACO", checked by Draco
  const int major = in.byte(), minor = in.byte();
  const int geometry = in.byte(), method = in.byte();
  const int flags = in.byte() | (in.byte() << 8);
  if (major < 2 || (major == 2 && minor < 2))
    throw Error(ErrorKind::UnsupportedFormat,
                "Draco bitstream " + std::to_string(major) + "." + std::to_string(minor) +
                    " predates bitstream 2.2 (Draco 1.3, 2018); re-encode it with a current Draco");
  if (major > 2 || minor > 2 || geometry != 1) return;  // Draco refuses these itself
  if (flags & 0x8000) in.skip_metadata();
  std::uint64_t faces = 0, vertices = 0;
  if (method == 1) {  // edgebreaker
    in.byte();        // traversal
    vertices = in.varint();
    faces = in.varint();
    in.byte();  // attribute data
    const std::uint64_t symbols = in.varint(), split_symbols = in.varint();
    if (symbols > faces || split_symbols > symbols)
      throw Error(ErrorKind::InvalidInput, "malformed Draco header: more traversal symbols than faces");
  } else if (method == 0) {  // sequential
    faces = in.varint();
    vertices = in.varint();
  } else {
    return;
  }
  if (faces > limits.max_faces || vertices > limits.max_vertices)
    throw Error(ErrorKind::TooLarge, "Draco header declares " + std::to_string(vertices) + " vertices and " +
                                         std::to_string(faces) + " faces, over the limits (" +
                                         std::to_string(limits.max_vertices) + " vertices, " +
                                         std::to_string(limits.max_faces) + " faces)");
}

}  // namespace

Mesh decode_draco(std::span<const std::uint8_t> bytes, const InputLimits& limits) {
  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  std::unique_ptr<draco::Mesh> dm;
  try {
    auto type = draco::Decoder::GetEncodedGeometryType(&buffer);
    if (!type.ok()) throw Error(ErrorKind::InvalidInput, "not a Draco stream: " + type.status().error_msg_string());
    if (type.value() != draco::TRIANGULAR_MESH)
      throw Error(ErrorKind::Unusable, "Draco stream holds a point cloud, not a triangle mesh");
    check_declared_counts(bytes, limits);
    draco::Decoder decoder;
    auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
    if (!decoded.ok())
      throw Error(ErrorKind::InvalidInput, "Draco decode failed: " + decoded.status().error_msg_string());
    dm = std::move(decoded).value();
    if (buffer.remaining_size() != 0)
      throw Error(ErrorKind::InvalidInput,
                  std::to_string(buffer.remaining_size()) + " bytes follow the Draco stream (junk or two files)");
  } catch (const std::bad_alloc&) {
    throw Error(ErrorKind::TooLarge, "out of memory while decoding Draco");
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(ErrorKind::InvalidInput, std::string("malformed Draco: ") + e.what());
  }
  const draco::PointAttribute* pos = dm->GetNamedAttribute(draco::GeometryAttribute::POSITION);
  if (pos == nullptr || pos->num_components() != 3)
    throw Error(ErrorKind::InvalidInput, "Draco mesh has no 3-component position attribute");
  // Converting bool storage loads arbitrary bytes as bool (undefined behaviour, found by
  // tests/fuzz); positions must be numbers.
  const draco::DataType type = pos->data_type();
  if (type == draco::DT_BOOL || type == draco::DT_INVALID || type >= draco::DT_TYPES_COUNT)
    throw Error(ErrorKind::InvalidInput, "Draco position attribute is not numeric");
  Mesh mesh;
  mesh.faces.resize(0, 3);
  // Counts first, so a decoded-but-huge mesh is refused before we allocate arrays for it.
  mesh.vertices.resize(0, 3);
  if (dm->num_points() > limits.max_vertices || dm->num_faces() > limits.max_faces)
    throw Error(ErrorKind::TooLarge, "Draco mesh has " + std::to_string(dm->num_points()) + " vertices and " +
                                         std::to_string(dm->num_faces()) + " faces, over the limits");
  mesh.vertices.resize(dm->num_points(), 3);
  for (draco::PointIndex i(0); i < dm->num_points(); ++i) {
    double xyz[3];
    if (!pos->ConvertValue<double, 3>(pos->mapped_index(i), xyz))
      throw Error(ErrorKind::InvalidInput, "Draco position attribute cannot be read as 3 numbers");
    mesh.vertices.row(i.value()) << xyz[0], xyz[1], xyz[2];
  }
  mesh.faces.resize(dm->num_faces(), 3);
  for (draco::FaceIndex f(0); f < dm->num_faces(); ++f)
    for (int k = 0; k < 3; ++k) mesh.faces(f.value(), k) = static_cast<std::int32_t>(dm->face(f)[k].value());
  check_decoded(mesh, limits, "Draco");
  return mesh;
}

std::vector<std::uint8_t> encode_draco(const Mesh& mesh, const MeshWriteOptions& options) {
  if (options.draco_position_bits < 1 || options.draco_position_bits > 30)
    throw Error(ErrorKind::InvalidArgument,
                "Draco position bits must be in [1, 30], got " + std::to_string(options.draco_position_bits));
  for (int speed : {options.draco_encoding_speed, options.draco_decoding_speed})
    if (speed < 0 || speed > 10)
      throw Error(ErrorKind::InvalidArgument, "Draco speed must be in [0, 10], got " + std::to_string(speed));
  draco::Mesh dm;
  const auto nv = static_cast<std::uint32_t>(mesh.num_vertices());
  dm.set_num_points(nv);
  draco::GeometryAttribute ga;
  ga.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false, sizeof(float) * 3, 0);
  const int att = dm.AddAttribute(ga, /*identity_mapping=*/true, nv);
  draco::PointAttribute* pos = dm.attribute(att);
  for (std::uint32_t i = 0; i < nv; ++i) {
    const float xyz[3] = {static_cast<float>(mesh.vertices(i, 0)), static_cast<float>(mesh.vertices(i, 1)),
                          static_cast<float>(mesh.vertices(i, 2))};
    pos->SetAttributeValue(draco::AttributeValueIndex(i), xyz);
  }
  if (!options.vertex_labels.empty()) {
    draco::GeometryAttribute la;
    la.Init(draco::GeometryAttribute::GENERIC, nullptr, 1, draco::DT_INT32, false, sizeof(std::int32_t), 0);
    const int label_att = dm.AddAttribute(la, /*identity_mapping=*/true, nv);
    draco::PointAttribute* labels = dm.attribute(label_att);
    for (std::uint32_t i = 0; i < nv; ++i)
      labels->SetAttributeValue(draco::AttributeValueIndex(i), &options.vertex_labels[i]);
    // Readers find the attribute by this name (three.js: attributeIDs by unique id or metadata).
    auto metadata = std::make_unique<draco::AttributeMetadata>();
    metadata->AddEntryString("name", "label");
    dm.AddAttributeMetadata(label_att, std::move(metadata));
  }
  dm.SetNumFaces(mesh.num_faces());
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    const auto row = static_cast<Eigen::Index>(f);
    dm.SetFace(draco::FaceIndex(static_cast<std::uint32_t>(f)),
               {draco::PointIndex(static_cast<std::uint32_t>(mesh.faces(row, 0))),
                draco::PointIndex(static_cast<std::uint32_t>(mesh.faces(row, 1))),
                draco::PointIndex(static_cast<std::uint32_t>(mesh.faces(row, 2)))});
  }
  draco::Encoder encoder;
  encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, options.draco_position_bits);
  encoder.SetSpeedOptions(options.draco_encoding_speed, options.draco_decoding_speed);
  encoder.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
  draco::EncoderBuffer out;
  const draco::Status status = encoder.EncodeMeshToBuffer(dm, &out);
  if (!status.ok()) throw Error(ErrorKind::Internal, "Draco encode failed: " + status.error_msg_string());
  return {reinterpret_cast<const std::uint8_t*>(out.data()),
          reinterpret_cast<const std::uint8_t*>(out.data()) + out.size()};
}

}  // namespace medmesh::io::detail
