#include "medmesh/volume/dicom_element_lengths.hpp"

#include <array>
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>

#include "dcmtk/config/osconfig.h"  // must come first among DCMTK headers
#include "dcmtk/dcmdata/dctag.h"

#include "medmesh/error.hpp"

namespace medmesh::volume {
namespace {

constexpr std::uint32_t kUndefinedLength = 0xFFFFFFFFu;
constexpr std::uint16_t kItemGroup = 0xFFFE;
constexpr std::uint16_t kItem = 0xE000, kItemEnd = 0xE00D, kSequenceEnd = 0xE0DD;

struct Syntax {
  bool explicit_vr = true;
  bool little_endian = true;
};

// Explicit VRs whose length field is 4 bytes after 2 reserved ones (PS3.5 table 7.1-1).
bool has_long_length(std::string_view vr) {
  static constexpr std::array<std::string_view, 13> kLong{"OB", "OD", "OF", "OL", "OV", "OW", "SQ",
                                                          "SV", "UC", "UN", "UR", "UT", "UV"};
  for (const auto v : kLong)
    if (v == vr) return true;
  return false;
}

bool looks_like_vr(const std::uint8_t* p) { return p[0] >= 'A' && p[0] <= 'Z' && p[1] >= 'A' && p[1] <= 'Z'; }

std::string tag_text(std::uint16_t group, std::uint16_t element) {
  char text[16];
  std::snprintf(text, sizeof text, "(%04X,%04X)", group, element);
  return text;
}

class ElementWalk {
 public:
  ElementWalk(std::span<const std::uint8_t> bytes, const DicomElementLimits& limits) : bytes_(bytes), limits_(limits) {}

  void run() {
    std::size_t pos =
        bytes_.size() >= 132 && std::string_view(reinterpret_cast<const char*>(bytes_.data()) + 128, 4) == "DICM" ? 132
                                                                                                                  : 0;
    // The file meta information (group 0002) is little endian and should be explicit VR; DCMTK also
    // reads it in implicit VR when the first element has no VR, and so does this walk.
    std::optional<std::string> transfer_syntax;
    const Syntax meta{pos + 6 <= bytes_.size() && looks_like_vr(bytes_.data() + pos + 4), true};
    while (pos + 8 <= bytes_.size() && read16(pos, meta) == 0x0002) {
      const auto header = element_header(pos, meta);
      if (!header) return;
      require_fits(*header, pos, bytes_.size());
      if (header->length == kUndefinedLength)
        corrupt("the file meta element " + tag_text(header->group, header->element) + " has no defined length");
      if (header->element == 0x0010) {
        std::string uid(reinterpret_cast<const char*>(bytes_.data()) + pos, header->length);
        while (!uid.empty() && (uid.back() == '\0' || uid.back() == ' ')) uid.pop_back();
        transfer_syntax = uid;
      }
      pos += header->length;
    }
    Syntax syntax;
    if (transfer_syntax) {
      if (*transfer_syntax == "1.2.840.10008.1.2.1.99") return;  // deflated: not walkable as bytes
      if (*transfer_syntax == "1.2.840.10008.1.2") syntax.explicit_vr = false;
      if (*transfer_syntax == "1.2.840.10008.1.2.2") syntax.little_endian = false;
    } else if (pos + 6 <= bytes_.size()) {
      syntax.explicit_vr = looks_like_vr(bytes_.data() + pos + 4);  // as DCMTK guesses without meta
    }
    walk_data_set(pos, bytes_.size(), syntax, 0, false);
  }

 private:
  struct Header {
    std::uint16_t group = 0, element = 0;
    std::string_view vr;  // empty in implicit VR
    std::uint32_t length = 0;
  };

  std::uint16_t read16(std::size_t pos, const Syntax& s) const {
    const std::uint8_t* p = bytes_.data() + pos;
    return s.little_endian ? std::uint16_t(p[0] | p[1] << 8) : std::uint16_t(p[0] << 8 | p[1]);
  }
  std::uint32_t read32(std::size_t pos, const Syntax& s) const {
    const std::uint8_t* p = bytes_.data() + pos;
    return s.little_endian
               ? std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24
               : std::uint32_t(p[0]) << 24 | std::uint32_t(p[1]) << 16 | std::uint32_t(p[2]) << 8 | std::uint32_t(p[3]);
  }

  // Reads a tag and its length at pos and moves pos to the value; nullopt when the header is cut off.
  std::optional<Header> element_header(std::size_t& pos, const Syntax& s) const {
    if (pos + 8 > bytes_.size()) return std::nullopt;
    Header h;
    h.group = read16(pos, s);
    h.element = read16(pos + 2, s);
    if (h.group == kItemGroup || !s.explicit_vr) {  // items and delimiters never carry a VR
      h.length = read32(pos + 4, s);
      pos += 8;
      return h;
    }
    h.vr = std::string_view(reinterpret_cast<const char*>(bytes_.data()) + pos + 4, 2);
    if (has_long_length(h.vr)) {
      if (pos + 12 > bytes_.size()) return std::nullopt;
      h.length = read32(pos + 8, s);
      pos += 12;
    } else {
      h.length = read16(pos + 6, s);
      pos += 8;
    }
    return h;
  }

  void require_fits(const Header& h, std::size_t pos, std::size_t end) const {
    if (h.length != kUndefinedLength && h.length > end - pos)
      throw Error(ErrorKind::InvalidInput,
                  "DICOM element " + tag_text(h.group, h.element) + " declares " + std::to_string(h.length) +
                      " bytes where only " + std::to_string(end - pos) + " remain in its " +
                      (end == bytes_.size() ? "file" : "item or sequence") + "; the file is corrupt or forged");
  }

  [[noreturn]] static void corrupt(const std::string& what) {
    throw Error(ErrorKind::InvalidInput, "not a well-formed DICOM file: " + what);
  }

  [[noreturn]] void cut_off(std::size_t pos) const {
    corrupt("the file ends inside an element header within a sequence (" + std::to_string(bytes_.size() - pos) +
            " bytes left at offset " + std::to_string(pos) + ")");
  }

  void require_depth(int depth) const {
    if (depth > limits_.max_nesting)
      throw Error(ErrorKind::InvalidInput, "DICOM sequences nest more than " + std::to_string(limits_.max_nesting) +
                                               " deep; the file is corrupt or forged");
  }

  bool is_sequence(const Header& h, const Syntax& s) const {
    if (s.explicit_vr && h.group != kItemGroup) return h.vr == "SQ";
    return DcmTag(h.group, h.element).getEVR() == EVR_SQ;  // implicit VR: the data dictionary's
  }

  // Elements in [pos, end) up to an item delimiter when in_undefined_item; returns the position after.
  // depth: the sequences this data set lies in.
  std::size_t walk_data_set(std::size_t pos, std::size_t end, const Syntax& s, int depth, bool in_undefined_item) {
    while (pos < end) {
      const auto header = element_header(pos, s);
      if (!header) {
        // A top-level cut is left to DCMTK, which reports the truncation (and some writers pad
        // the file's end); inside a sequence it is always a file cut short.
        if (depth > 0) cut_off(pos);
        return end;
      }
      if (pos > end)
        corrupt("the header of " + tag_text(header->group, header->element) + " crosses the end of its item");
      if (header->group == kItemGroup) {
        if (header->element == kItemEnd && in_undefined_item) return pos;
        corrupt("an item tag " + tag_text(header->group, header->element) + " stands among the elements of a data set");
      }
      require_fits(*header, pos, end);
      if (header->length == kUndefinedLength) {
        // A sequence, an undefined-length UN (its content is implicit VR little endian, PS3.5 6.2.2),
        // or encapsulated Pixel Data (fragments as items).
        const bool un = s.explicit_vr && header->vr == "UN";
        const Syntax inner = un ? Syntax{false, true} : s;
        const bool fragments = header->group == 0x7FE0 && header->element == 0x0010;
        pos = walk_items(pos, end, inner, depth + 1, fragments);
        continue;
      }
      if (is_sequence(*header, s)) walk_items(pos, pos + header->length, s, depth + 1, false);
      pos += header->length;
    }
    return end;
  }

  // Items of a sequence (the depth-th one down) in [pos, end) up to the sequence delimiter; returns
  // the position after it.
  std::size_t walk_items(std::size_t pos, std::size_t end, const Syntax& s, int depth, bool fragments) {
    require_depth(depth);
    while (pos < end) {
      const auto header = element_header(pos, s);
      if (!header) cut_off(pos);
      if (pos > end)
        corrupt("the header of " + tag_text(header->group, header->element) + " crosses the end of its sequence");
      if (header->group != kItemGroup || (header->element != kItem && header->element != kSequenceEnd))
        corrupt("a sequence holds " + tag_text(header->group, header->element) + " where an item or its end belongs");
      if (header->element == kSequenceEnd) return pos;
      require_fits(*header, pos, end);
      if (header->length == kUndefinedLength) {
        if (fragments) corrupt("a Pixel Data fragment has no defined length");
        pos = walk_data_set(pos, end, s, depth, true);
        continue;
      }
      if (!fragments) walk_data_set(pos, pos + header->length, s, depth, false);
      pos += header->length;
    }
    return end;
  }

  std::span<const std::uint8_t> bytes_;
  DicomElementLimits limits_;
};

}  // namespace

void check_dicom_element_lengths(std::span<const std::uint8_t> bytes, const DicomElementLimits& limits) {
  ElementWalk(bytes, limits).run();
}

}  // namespace medmesh::volume
