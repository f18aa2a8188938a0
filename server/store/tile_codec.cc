// Tile compression: the four bytes of each float are split into planes (byte shuffle), which
// makes heights compress 2-3x better with zlib than raw floats. The stream is plain zlib
// (RFC 1950), written and read with libdeflate: 2-3x faster than zlib's own compress2 at
// the same level for the same format, so tiles written by earlier builds (zlib) and by
// this one read the same way.
#include "server/store/tile_codec.h"

#include <libdeflate.h>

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

// Level 1: on shuffled heights about as small as zlib level 1 and several times faster.
constexpr int kLevel = 1;

// Per-thread codec state and scratch (a compressor is ~100s of KiB: allocating one per tile
// would cost page faults per tile).
struct Codec {
  libdeflate_compressor* compressor = nullptr;
  libdeflate_decompressor* decompressor = nullptr;
  std::vector<std::uint8_t> shuffled;
  Codec() = default;
  Codec(const Codec&) = delete;
  Codec& operator=(const Codec&) = delete;
  ~Codec() {
    libdeflate_free_compressor(compressor);
    libdeflate_free_decompressor(decompressor);
  }
};

Codec& ThreadCodec() {
  thread_local Codec codec;
  return codec;
}

}  // namespace

std::vector<std::uint8_t> EncodeTile(const Layer& layer, int tile_row, int tile_col) {
  const TileRect t = RectOf(layer, tile_row, tile_col);
  const std::size_t n = static_cast<std::size_t>(t.rows) * t.cols;
  Codec& codec = ThreadCodec();
  if (!codec.compressor) codec.compressor = libdeflate_alloc_compressor(kLevel);
  std::vector<std::uint8_t>& shuffled = codec.shuffled;
  shuffled.resize(n * 4);
  std::uint8_t* planes[4] = {shuffled.data(), shuffled.data() + n, shuffled.data() + 2 * n,
                             shuffled.data() + 3 * n};
  std::size_t i = 0;
  for (int r = 0; r < t.rows; ++r) {
    const float* src = layer.row_ptr(t.row0 + r) + t.col0;
    for (int c = 0; c < t.cols; ++c, ++i) {
      std::uint32_t bits;
      std::memcpy(&bits, &src[c], 4);
      planes[0][i] = static_cast<std::uint8_t>(bits);
      planes[1][i] = static_cast<std::uint8_t>(bits >> 8);
      planes[2][i] = static_cast<std::uint8_t>(bits >> 16);
      planes[3][i] = static_cast<std::uint8_t>(bits >> 24);
    }
  }
  const std::size_t bound = libdeflate_zlib_compress_bound(codec.compressor, shuffled.size());
  std::vector<std::uint8_t> out(bound + 4);
  const std::uint32_t raw = static_cast<std::uint32_t>(shuffled.size());
  std::memcpy(out.data(), &raw, 4);
  const std::size_t len = libdeflate_zlib_compress(codec.compressor, shuffled.data(),
                                                   shuffled.size(), out.data() + 4, bound);
  out.resize(len + 4);  // len > 0: the buffer has the bound's size
  return out;
}

std::vector<std::vector<std::uint8_t>> EncodeLayerTiles(const Layer& layer) {
  std::vector<std::vector<std::uint8_t>> tiles;
  tiles.reserve(static_cast<std::size_t>(TileRows(layer)) * TileCols(layer));
  for (int tr = 0; tr < TileRows(layer); ++tr) {
    for (int tc = 0; tc < TileCols(layer); ++tc) tiles.push_back(EncodeTile(layer, tr, tc));
  }
  return tiles;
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
  Codec& codec = ThreadCodec();
  if (!codec.decompressor) codec.decompressor = libdeflate_alloc_decompressor();
  std::vector<std::uint8_t>& shuffled = codec.shuffled;
  shuffled.resize(raw);
  std::size_t len = 0;
  if (libdeflate_zlib_decompress(codec.decompressor, bytes.data() + 4, bytes.size() - 4,
                                 shuffled.data(), raw, &len) != LIBDEFLATE_SUCCESS ||
      len != raw) {
    return absl::DataLossError("corrupt tile");
  }
  const std::uint8_t* planes[4] = {shuffled.data(), shuffled.data() + n, shuffled.data() + 2 * n,
                                   shuffled.data() + 3 * n};
  std::size_t i = 0;
  for (int r = 0; r < t.rows; ++r) {
    float* dst = layer.row_ptr(t.row0 + r) + t.col0;
    for (int c = 0; c < t.cols; ++c, ++i) {
      const std::uint32_t bits = static_cast<std::uint32_t>(planes[0][i]) |
                                 static_cast<std::uint32_t>(planes[1][i]) << 8 |
                                 static_cast<std::uint32_t>(planes[2][i]) << 16 |
                                 static_cast<std::uint32_t>(planes[3][i]) << 24;
      std::memcpy(&dst[c], &bits, 4);
    }
  }
  return absl::OkStatus();
}

}  // namespace digmap::server
