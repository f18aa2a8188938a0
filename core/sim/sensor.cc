// LiDAR sensor models: the classic per-cell sensor.
#include "core/sim/sensor.h"

#include <algorithm>
#include <cmath>

#include "core/sim/rng.h"

namespace digmap::sim::internal {
namespace {

constexpr double kLidarSigma = 0.03;    // [m] range noise
constexpr double kDropoutRate = 0.003;  // scattered missing cells

}  // namespace

void ClassicSensorPass(const SimConfig& cfg, const SiteGrid& grid, const LayoutData& lay, int day,
                       const ClassicSensorIo& io) {
  const int rows = grid.rows, cols = grid.cols;
  const double cs = grid.cell_size;
  Layer& max = *io.max;
  Layer& min = *io.min;
  Layer& mean = *io.mean;
  std::vector<std::uint8_t>& rgb = *io.rgb;
  std::vector<std::uint8_t>& surface = *io.surface;
  const std::uint64_t key = HashOf(cfg.seed, {static_cast<std::uint64_t>(day), 0x53454E53ull});
  const float sigma = static_cast<float>(kLidarSigma);
  const bool ortho = !rgb.empty();
  const double W = lay.width, H = lay.height;
  const std::vector<double>& ph = lay.edge_phase;
  const float* gdata = io.ground->data();
  for (int r = 0; r < rows; ++r) {
    const bool even = (r % 2) == 0;
    const double y = (rows - r - 0.5) * cs;
    const float* g = gdata + static_cast<std::size_t>(r) * cols;
    const float* gn = gdata + static_cast<std::size_t>(std::max(r - 1, 0)) * cols;
    const float* gs = gdata + static_cast<std::size_t>(std::min(r + 1, rows - 1)) * cols;
    float* mx = max.row_ptr(r);
    float* mn = min.row_ptr(r);
    float* me = mean.row_ptr(r);
    const std::int32_t* own = io.owner + static_cast<std::size_t>(r) * cols;
    const std::uint8_t* fl = io.flags + static_cast<std::size_t>(r) * cols;
    const double edge_y = std::min(y, H - y);
    for (int c = 0; c < cols; ++c) {
      const std::size_t li = static_cast<std::size_t>(r) * cols + c;
      const std::uint64_t h1 = Mix64(key ^ li);
      bool missing = (fl[c] & (kFlagShadow | kFlagPuddle)) != 0 ||
                     UnitFromBits(h1, 2) < static_cast<float>(kDropoutRate);
      // Edge dropouts: a ragged band 0.5-2.5 m wide along the site border.
      const double x = (c + 0.5) * cs;
      const double edge = std::min(edge_y, std::min(x, W - x));
      if (!missing && edge < 2.5) {
        const double along = (edge == x || edge == W - x) ? y : x;
        const double wband =
            0.3 + 0.8 * (1.0 + std::sin(along / 9.0 + ph[0]) * std::sin(along / 23.0 + ph[1]));
        if (edge < 0.5 * wband || (edge < wband && UnitFromBits(h1, 1) < 0.5f)) missing = true;
      }
      if (ortho && own[c] < 0) {
        // Ground colour: soil, gravel on roads, grass near the border; mud darkens.
        int cr = 128, cg = 104, cb = 78;
        Surface surf = Surface::kSoil;
        if (fl[c] & kFlagRoad) {
          cr = 150, cg = 148, cb = 140;
          surf = Surface::kRoad;
        } else if (edge < 4.0 + 2.0 * std::sin(x / 5.0 + y / 7.0 + ph[2])) {
          cr = 80, cg = 120, cb = 55;
          surf = Surface::kVegetation;
        }
        surface[li] = static_cast<std::uint8_t>(surf);
        const float wet = (g[c] - io.terrain->data()[li]) * 400.0f;
        // Sun from the north-west shades slopes.
        const float shade = (g[std::max(c - 1, 0)] - g[std::min(c + 1, cols - 1)] + gn[c] - gs[c]) *
                            static_cast<float>(40.0 / cs);
        const int n = static_cast<int>(UnitFromBits(h1, 1) * 16.0f) - 8 - static_cast<int>(wet) +
                      static_cast<int>(shade);
        std::uint8_t* px = rgb.data() + 3 * li;
        px[0] = static_cast<std::uint8_t>(std::clamp(cr + n, 0, 255));
        px[1] = static_cast<std::uint8_t>(std::clamp(cg + n, 0, 255));
        px[2] = static_cast<std::uint8_t>(std::clamp(cb + n, 0, 255));
      }
      if (missing) {
        mx[c] = mn[c] = me[c] = kMissing;
        continue;
      }
      const std::uint64_t h2 = Mix64(h1 ^ 0xA5A5A5A5ull);
      const float e = sigma * NormalFromBits(h2);
      const float ground = g[c];
      if (even) {
        const float slope =
            0.25f * std::max(std::abs(g[std::min(c + 1, cols - 1)] - g[std::max(c - 1, 0)]),
                             std::abs(gn[c] - gs[c]));
        const float spread = sigma * (0.4f + 0.8f * UnitFromBits(h1, 0)) + slope;
        const float hi = ground + mx[c] + e + spread;
        const float lo = ground + mn[c] + e - spread;
        const float mid = ground + me[c] + e + 0.3f * sigma * NormalFromBits(Mix64(h2));
        mx[c] = hi;
        mn[c] = lo;
        me[c] = std::clamp(mid, lo, hi);
      } else {
        const float v = ground + me[c] + e;
        mx[c] = mn[c] = me[c] = v;
      }
    }
  }
  // Blooms raise the max (and a little of the mean) of cells beside object edges.
  for (const auto& [li, h] : *io.blooms) {
    const std::size_t i = static_cast<std::size_t>(li);
    if (std::isnan(max.data()[i])) continue;
    const int r = static_cast<int>(li / cols);
    const float top = gdata[i] + h;
    if (r % 2 == 0) {
      max.data()[i] = std::max(max.data()[i], top);
      mean.data()[i] = std::max(mean.data()[i], 0.7f * mean.data()[i] + 0.3f * top);
    } else if (Mix64(static_cast<std::uint64_t>(li) ^ 0x77ull) % 3 == 0) {
      max.data()[i] = min.data()[i] = mean.data()[i] = top;
    }
  }
}

void RunLidar(const SimConfig& cfg, const LayoutData& lay, int day, const LidarInput& in,
              LidarOutput* out) {
  (void)cfg, (void)lay, (void)day, (void)in, (void)out;
}

void RenderOrthoGround(const SimConfig& cfg, const SiteGrid& grid, const LayoutData& lay, int day,
                       const Layer& ground, const Layer& terrain, const std::uint8_t* flags,
                       const std::int32_t* owner, std::vector<std::uint8_t>* rgb,
                       std::vector<std::uint8_t>* surface) {
  (void)cfg, (void)grid, (void)lay, (void)day, (void)ground, (void)terrain, (void)flags,
      (void)owner, (void)rgb, (void)surface;
}

}  // namespace digmap::sim::internal
