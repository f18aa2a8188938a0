// Lossless compressed tiles of float layers (zlib over byte-shuffled float32).
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/grid/layer.h"

namespace digmap::server {

inline constexpr int kTileSize = 256;  // cells per tile side

// Compresses the tile at (tile_row, tile_col) of `layer` (edge tiles are smaller).
[[nodiscard]] std::vector<std::uint8_t> EncodeTile(const Layer& layer, int tile_row, int tile_col);

// Writes a tile produced by EncodeTile back into `layer`. DATA_LOSS for corrupt bytes or a
// size that does not match the tile's place in the layer.
[[nodiscard]] absl::Status DecodeTile(const std::vector<std::uint8_t>& bytes, int tile_row,
                                      int tile_col, Layer& layer);

}  // namespace digmap::server
