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

// Tiles per column and per row of `layer`.
[[nodiscard]] inline int TileRows(const Layer& layer) { return (layer.rows() + kTileSize - 1) / kTileSize; }
[[nodiscard]] inline int TileCols(const Layer& layer) { return (layer.cols() + kTileSize - 1) / kTileSize; }

// Every tile of `layer` (EncodeTile), row-major by tile: index tile_row * TileCols + tile_col.
[[nodiscard]] std::vector<std::vector<std::uint8_t>> EncodeLayerTiles(const Layer& layer);

// Writes a tile produced by EncodeTile back into `layer`. DATA_LOSS for corrupt bytes or a
// size that does not match the tile's place in the layer.
[[nodiscard]] absl::Status DecodeTile(const std::vector<std::uint8_t>& bytes, int tile_row,
                                      int tile_col, Layer& layer);

}  // namespace digmap::server
