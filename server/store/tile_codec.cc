// Tile compression: the four bytes of each float are split into planes (byte shuffle), which
// makes heights compress 2-3x better with zlib than raw floats.
#include "server/store/tile_codec.h"

#include <zlib.h>

#include <algorithm>
#include <cstring>

namespace digmap::server {
namespace {

struct TileRect {
  int row0, col0, rows, cols;
};

TileRect RectOf(const Layer& layer, int tile_row, int tile_col) {
  const int row0 = tile_row * kTileSize, col0 = tile_col * kTileSize;
  return {row0, col0, std::max(0, std::min(kTileSize, layer.rows() - row0)),
          std::max(0, std::min(kTileSize, layer.cols() - col0))};
}

}  // namespace

std::vector<std::uint8_t> EncodeTile(const Layer& layer, int tile_row, int tile_col) {
  const TileRect t = RectOf(layer, tile_row, tile_col);
  const std::size_t n = static_cast<std::size_t>(t.rows) * t.cols;
  std::vector<std::uint8_t> shuffled(n * 4);
  std::size_t i = 0;
  for (int r = 0; r < t.rows; ++r) {
    const float* src = layer.row_ptr(t.row0 + r) + t.col0;
    for (int c = 0; c < t.cols; ++c, ++i) {
      std::uint32_t bits;
      std::memcpy(&bits, &src[c], 4);
      for (int b = 0; b < 4; ++b) shuffled[b * n + i] = static_cast<std::uint8_t>(bits >> (8 * b));
    }
  }
  uLongf out_len = compressBound(static_cast<uLong>(shuffled.size()));
  std::vector<std::uint8_t> out(out_len + 4);
  const std::uint32_t raw = static_cast<std::uint32_t>(shuffled.size());
  std::memcpy(out.data(), &raw, 4);
  // Level 1: about twice as fast as 3 on shuffled heights for ~5% more bytes.
  compress2(out.data() + 4, &out_len, shuffled.data(), static_cast<uLong>(shuffled.size()), 1);
  out.resize(out_len + 4);
  return out;
}

absl::Status DecodeTile(const std::vector<std::uint8_t>& bytes, int tile_row, int tile_col,
                        Layer& layer) {
  const TileRect t = RectOf(layer, tile_row, tile_col);
  const std::size_t n = static_cast<std::size_t>(t.rows) * t.cols;
  if (n == 0) return absl::DataLossError("tile outside the layer");
  if (bytes.size() < 4) return absl::DataLossError("tile too short");
  std::uint32_t raw = 0;
  std::memcpy(&raw, bytes.data(), 4);
  if (raw != n * 4) return absl::DataLossError("tile size does not match its place in the layer");
  std::vector<std::uint8_t> shuffled(raw);
  uLongf len = raw;
  if (uncompress(shuffled.data(), &len, bytes.data() + 4, static_cast<uLong>(bytes.size() - 4)) !=
          Z_OK ||
      len != raw) {
    return absl::DataLossError("corrupt tile");
  }
  std::size_t i = 0;
  for (int r = 0; r < t.rows; ++r) {
    float* dst = layer.row_ptr(t.row0 + r) + t.col0;
    for (int c = 0; c < t.cols; ++c, ++i) {
      std::uint32_t bits = 0;
      for (int b = 0; b < 4; ++b) bits |= static_cast<std::uint32_t>(shuffled[b * n + i]) << (8 * b);
      std::memcpy(&dst[c], &bits, 4);
    }
  }
  return absl::OkStatus();
}

}  // namespace digmap::server
