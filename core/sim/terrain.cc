// Site terrain: the classic terrain and daily ground.
#include "core/sim/terrain.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/sim/rng.h"

namespace digmap::sim::internal {

// Terrain: gentle grade + separable undulation + pits + embankments (all < 30 deg).
void FillClassicTerrain(const SimConfig& cfg, const SiteGrid& grid, const LayoutData& lay,
                        Layer* terrain) {
  Rng rng(cfg.seed, {static_cast<std::uint64_t>(cfg.layout), 0x5445525Aull});
  const double base = rng.Uniform(20.0, 60.0);
  const double gx = rng.Uniform(-0.015, 0.015), gy = rng.Uniform(-0.015, 0.015);
  struct Wave {
    double amp, k, phase;
  };
  // Undulation slope <= sum(amp * k) ~ 0.07 (4 deg).
  std::vector<Wave> wx, wy;
  for (int i = 0; i < 3; ++i) {
    const double lambda = rng.Uniform(35.0, 140.0);
    wx.push_back(
        {rng.Uniform(0.1, 0.35) * lambda / 140.0, 2 * kPi / lambda, rng.Uniform(0, 2 * kPi)});
    const double lambda2 = rng.Uniform(35.0, 140.0);
    wy.push_back(
        {rng.Uniform(0.1, 0.35) * lambda2 / 140.0, 2 * kPi / lambda2, rng.Uniform(0, 2 * kPi)});
  }
  const double cross_amp = rng.Uniform(0.1, 0.3), cross_k = 2 * kPi / rng.Uniform(60.0, 200.0);
  const double cross_p1 = rng.Uniform(0, 2 * kPi), cross_p2 = rng.Uniform(0, 2 * kPi);
  const int rows = grid.rows, cols = grid.cols;
  const double cs = grid.cell_size;
  std::vector<float> col_term(cols), col_cross(cols);
  for (int c = 0; c < cols; ++c) {
    const double x = (c + 0.5) * cs;
    double v = gx * x;
    for (const Wave& w : wx) v += w.amp * std::sin(w.k * x + w.phase);
    col_term[c] = static_cast<float>(v);
    col_cross[c] = static_cast<float>(std::sin(cross_k * x + cross_p1));
  }
  terrain->Reset(rows, cols, 0.0f);
  for (int r = 0; r < rows; ++r) {
    const double y = (rows - r - 0.5) * cs;
    double rv = base + gy * y;
    for (const Wave& w : wy) rv += w.amp * std::sin(w.k * y + w.phase);
    const float row_term = static_cast<float>(rv);
    const float row_cross = static_cast<float>(cross_amp * std::sin(cross_k * y + cross_p2));
    float* out = terrain->row_ptr(r);
    for (int c = 0; c < cols; ++c) out[c] = row_term + col_term[c] + row_cross * col_cross[c];
  }
  auto for_rect = [&](const Rect& rect, auto&& fn) {
    const int c0 = std::max(0, static_cast<int>(rect.x0 / cs) - 1);
    const int c1 = std::min(cols - 1, static_cast<int>(rect.x1 / cs) + 1);
    const int r0 = std::max(0, static_cast<int>((lay.height - rect.y1) / cs) - 1);
    const int r1 = std::min(rows - 1, static_cast<int>((lay.height - rect.y0) / cs) + 1);
    for (int r = r0; r <= r1; ++r) {
      const double y = (rows - r - 0.5) * cs;
      float* out = terrain->row_ptr(r);
      for (int c = c0; c <= c1; ++c) out[c] += static_cast<float>(fn((c + 0.5) * cs, y));
    }
  };
  for (const PitDef& p : lay.pits)
    for_rect(p.rect, [&](double x, double y) { return -PitDepth(p, p.depth0, x, y); });
  for (const EmbankmentDef& e : lay.embankments)
    for_rect(e.rect, [&](double x, double y) { return EmbankmentHeight(e, x, y); });
}

void FillClassicDayGround(const SimConfig& cfg, const SiteGrid& grid, const Layer& terrain,
                          const LayoutData& lay, int day, Layer* ground, std::uint8_t* flags) {
  const int rows = grid.rows, cols = grid.cols;
  const double cs = grid.cell_size;
  *ground = terrain;
  // Mud: bilinear value noise on a 5 m lattice, new every day (+-2.5 cm), plus a slowly
  // drifting component.
  const double lattice = 5.0;
  const int nx = static_cast<int>(lay.width / lattice) + 2,
            ny = static_cast<int>(lay.height / lattice) + 2;
  std::vector<float> nodes(static_cast<std::size_t>(nx) * ny);
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const std::uint64_t h = HashOf(cfg.seed, {static_cast<std::uint64_t>(day), 0x4D5544ull,
                                                static_cast<std::uint64_t>(j * nx + i)});
      nodes[static_cast<std::size_t>(j) * nx + i] = 0.025f * (2.0f * UnitFromBits(h, 0) - 1.0f);
    }
  }
  std::vector<int> ci(cols);
  std::vector<float> cf(cols);
  for (int c = 0; c < cols; ++c) {
    const double x = (c + 0.5) * cs / lattice;
    ci[c] = static_cast<int>(x);
    cf[c] = static_cast<float>(x - ci[c]);
  }
  for (int r = 0; r < rows; ++r) {
    const double y = (rows - r - 0.5) * cs / lattice;
    const int j = static_cast<int>(y);
    const float fy = static_cast<float>(y - j);
    const float* n0 = nodes.data() + static_cast<std::size_t>(j) * nx;
    const float* n1 = n0 + nx;
    float* out = ground->row_ptr(r);
    for (int c = 0; c < cols; ++c) {
      const int i = ci[c];
      const float f = cf[c];
      const float a = n0[i] + (n0[i + 1] - n0[i]) * f;
      const float b = n1[i] + (n1[i + 1] - n1[i]) * f;
      out[c] += a + (b - a) * fy;
    }
  }
  // Ruts along the roads: two grooves, their depth changing by centimetres from day to day.
  Rng rut_rng(cfg.seed, {static_cast<std::uint64_t>(day), 0x52555453ull});
  const double half = kRoadWidth / 2;
  for (const auto& road : lay.roads) {
    for (std::size_t k = 0; k + 1 < road.size(); ++k) {
      const WorldPoint a = road[k], b = road[k + 1];
      const double len = std::hypot(b.x - a.x, b.y - a.y);
      if (len <= 0) continue;
      const double ux = (b.x - a.x) / len, uy = (b.y - a.y) / len;
      const double depth = rut_rng.Uniform(0.03, 0.09), phase = rut_rng.Uniform(0, 2 * kPi);
      const double x0 = std::min(a.x, b.x) - half, x1 = std::max(a.x, b.x) + half;
      const double y0 = std::min(a.y, b.y) - half, y1 = std::max(a.y, b.y) + half;
      const int c0 = std::max(0, static_cast<int>(x0 / cs)),
                c1 = std::min(cols - 1, static_cast<int>(x1 / cs));
      const int r0 = std::max(0, static_cast<int>((lay.height - y1) / cs));
      const int r1 = std::min(rows - 1, static_cast<int>((lay.height - y0) / cs));
      for (int r = r0; r <= r1; ++r) {
        const double y = (rows - r - 0.5) * cs;
        float* out = ground->row_ptr(r);
        std::uint8_t* fl = flags + static_cast<std::size_t>(r) * cols;
        for (int c = c0; c <= c1; ++c) {
          const double x = (c + 0.5) * cs;
          const double s = (x - a.x) * ux + (y - a.y) * uy;
          if (s < -half || s > len + half) continue;
          const double t = -(x - a.x) * uy + (y - a.y) * ux;
          if (std::abs(t) > half) continue;
          fl[c] |= kFlagRoad;
          const double d = std::abs(std::abs(t) - 0.95);
          if (d < 0.45) {
            const double g = std::exp(-d * d / (2 * 0.15 * 0.15));
            out[c] -= static_cast<float>(depth * (0.7 + 0.3 * std::sin(s / 7.0 + phase)) * g);
          }
        }
      }
    }
  }
  // Excavation progress: the pits deepen by a few centimetres per day.
  for (const PitDef& p : lay.pits) {
    const double depth = std::min(p.max_depth, p.depth0 + p.rate * day);
    const int c0 = std::max(0, static_cast<int>(p.rect.x0 / cs)),
              c1 = std::min(cols - 1, static_cast<int>(p.rect.x1 / cs));
    const int r0 = std::max(0, static_cast<int>((lay.height - p.rect.y1) / cs));
    const int r1 = std::min(rows - 1, static_cast<int>((lay.height - p.rect.y0) / cs));
    for (int r = r0; r <= r1; ++r) {
      const double y = (rows - r - 0.5) * cs;
      float* out = ground->row_ptr(r);
      for (int c = c0; c <= c1; ++c) {
        const double x = (c + 0.5) * cs;
        out[c] -= static_cast<float>(PitDepth(p, depth, x, y) - PitDepth(p, p.depth0, x, y));
      }
    }
  }
}

void FillFamilyDayGround(const SimConfig& cfg, const SiteGrid& grid, const Layer& terrain,
                         const LayoutData& lay, const TerrainPlan& plan, int day, Layer* ground,
                         std::uint8_t* flags) {
  (void)plan;
  FillClassicDayGround(cfg, grid, terrain, lay, day, ground, flags);
}

std::vector<EarthworkState> ClassicEarthworks(const LayoutData& lay, int day) {
  std::vector<EarthworkState> out;
  for (const PitDef& p : lay.pits) {
    EarthworkState w;
    w.type = EarthworkState::Type::kPit;
    w.outer = AreaFrame{p.rect.cx(), p.rect.cy(), 0.0, 0.5 * p.rect.w(), 0.5 * p.rect.h()};
    w.depth = std::min(p.max_depth, p.depth0 + p.rate * day);
    w.run = w.depth / p.tan_side;
    out.push_back(w);
  }
  for (const EmbankmentDef& e : lay.embankments) {
    EarthworkState w;
    w.type = EarthworkState::Type::kFill;
    w.outer = AreaFrame{e.rect.cx(), e.rect.cy(), 0.0, 0.5 * e.rect.w(), 0.5 * e.rect.h()};
    w.depth = e.height;
    w.run = e.height / e.tan_side;
    out.push_back(w);
  }
  return out;
}

}  // namespace digmap::sim::internal
