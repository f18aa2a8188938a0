// The sparse-map paper's node map file (section 4.1) and a compact binary form for the API.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "core/reloc/semantic_map.h"

namespace digmap::reloc {

// Text form, one line per environment node (paper, section 4.1):
//
//   Category, x, y: d1, d2, ..., dn
//
// x, y: world position [m], written in the shortest form that reads back exactly;
// d1..dn: distances [m] to every node of the file, in file order, with 3 decimals
// (so d_i on line i is 0). Lines end with '\n'. An empty map is an empty file.
[[nodiscard]] std::string ExportMapText(const NodeMap& map);

struct MapImportParams {
  // Allowed |d_ij - d_ji|, |d_ii| and |d_ij - |p_i - p_j|| [m]; the default covers the
  // exporter's 3-decimal rounding and files written with centimetre distances.
  double distance_tolerance_m = 0.02;
};

// Parses the text form. Blank lines and lines starting with '#' are skipped; spaces around
// fields are ignored. INVALID_ARGUMENT naming the line (1-based, counting every line) and
// the reason for: a line without exactly one ':' or without exactly 3 comma-separated fields
// before it; a bad category name; a coordinate or distance that is not a finite number; a
// negative distance; a distance count different from the number of nodes; a nonzero
// diagonal; an asymmetric pair; a distance that disagrees with the two positions; no nodes.
[[nodiscard]] absl::StatusOr<NodeMap> ImportMapText(std::string_view text,
                                                    const MapImportParams& params = {});

// Compact binary form for the API: positions and categories only (distances are recomputed
// from positions on demand). Layout, little-endian:
//   "DGRM" | u8 version=1 | u16 num_categories | per category: u8 length, bytes |
//   u32 num_nodes | per node: u16 category, f64 x, f64 y   (18 bytes per node)
[[nodiscard]] std::string EncodeMapBinary(const NodeMap& map);

// INVALID_ARGUMENT (with the byte offset) for a truncated or malformed buffer, an unknown
// version, a bad category name, a category id out of range or a non-finite position.
[[nodiscard]] absl::StatusOr<NodeMap> DecodeMapBinary(std::string_view bytes);

}  // namespace digmap::reloc
