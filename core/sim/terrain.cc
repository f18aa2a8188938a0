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

// ---------------------------------------------------------------------------------------------
// Terrain families 1-3.

namespace {

double ValueNoise(std::uint64_t seed, double lattice, double x, double y) {
  const double fx = x / lattice, fy = y / lattice;
  const double ix = std::floor(fx), iy = std::floor(fy);
  const double tx = fx - ix, ty = fy - iy;
  auto node = [&](double i, double j) {
    const std::uint64_t h =
        HashOf(seed, {static_cast<std::uint64_t>(static_cast<std::int64_t>(i) + (1 << 20)),
                      static_cast<std::uint64_t>(static_cast<std::int64_t>(j) + (1 << 20))});
    return 2.0 * UnitFromBits(h, 0) - 1.0;
  };
  const double sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
  const double a = node(ix, iy) + (node(ix + 1, iy) - node(ix, iy)) * sx;
  const double b = node(ix, iy + 1) + (node(ix + 1, iy + 1) - node(ix, iy + 1)) * sx;
  return a + (b - a) * sy;
}

// (u, v) of local (x, y) in a frame with its yaw's cos / sin.
template <typename T>
inline void ToFrame(const T& w, double x, double y, double* u, double* v) {
  const double c = w.cos_yaw, s = w.sin_yaw;
  *u = (x - w.f.cx) * c + (y - w.f.cy) * s;
  *v = -(x - w.f.cx) * s + (y - w.f.cy) * c;
}

// Adds the earthworks of `day` to `layer` (cells in their frames only).
void ApplyEarthworks(const TerrainPlan& plan, int day, const SiteGrid& grid, Layer* layer);

// Bounding box of a frame grown by `grow` as cell ranges.
void FrameCells(const AreaFrame& f, double grow, const SiteGrid& grid, int* r0, int* r1, int* c0,
                int* c1) {
  const double c = std::abs(std::cos(f.yaw)), s = std::abs(std::sin(f.yaw));
  const double ex = (f.hl + grow) * c + (f.hw + grow) * s,
               ey = (f.hl + grow) * s + (f.hw + grow) * c;
  const double cs = grid.cell_size, H = grid.rows * cs;
  *c0 = std::max(0, static_cast<int>((f.cx - ex) / cs));
  *c1 = std::min(grid.cols - 1, static_cast<int>((f.cx + ex) / cs));
  *r0 = std::max(0, static_cast<int>((H - (f.cy + ey)) / cs));
  *r1 = std::min(grid.rows - 1, static_cast<int>((H - (f.cy - ey)) / cs));
}

double PitDepthOn(const TerrainPlan::Pit& p, int day) {
  return std::min(p.max_depth, p.depth0 + p.rate * (day - p.first_day));
}

double FillHeightOn(const TerrainPlan::Fill& f, int day) {
  return std::min(f.max_height, f.h0 + f.rate * day);
}

struct Zones {
  std::vector<AreaFrame> pits, fills, strips;
  AreaFrame new_pit;
  bool has_new_pit = false;
};

Zones ZonesOf(const SimConfig& cfg, const LayoutData& lay) {
  Zones z;
  if (cfg.layout == 2) {
    z.pits = lay.pit_frames;
    z.fills = lay.fills;
    z.strips = lay.strips;
    if (!lay.next_pits.empty()) {
      z.new_pit = lay.next_pits.front();
      z.has_new_pit = true;
    }
    return z;
  }
  for (const PitDef& p : lay.pits)
    z.pits.push_back(AreaFrame{p.rect.cx(), p.rect.cy(), 0.0, 0.5 * p.rect.w(), 0.5 * p.rect.h()});
  for (const EmbankmentDef& e : lay.embankments)
    z.fills.push_back(AreaFrame{e.rect.cx(), e.rect.cy(), 0.0, 0.5 * e.rect.w(), 0.5 * e.rect.h()});
  // A strip regraded along the road of block 0 (south of it on layout 0, north on 1) and the
  // next pit in the half of the backhoe area beside the first one.
  if (!lay.roads.empty()) {
    const double ry = lay.roads[0][0].y, side = cfg.layout == 1 ? 1.0 : -1.0;
    const double hw = 0.027 * lay.block_h;
    z.strips.push_back(AreaFrame{0.5 * lay.block_w, ry + side * (0.5 * kRoadWidth + 2.0 + hw), 0.0,
                                 0.28 * lay.block_w, hw});
  }
  if (!lay.pits.empty()) {
    for (const AreaDef& a : lay.areas) {
      if (a.cls != ObjectClass::kBackhoe || a.block != 0) continue;
      const Rect& pr = lay.pits[0].rect;
      const bool east = pr.cx() > a.rect.cx();
      const double x0 = east ? a.rect.cx() + 1.0 : a.rect.x0,
                   x1 = east ? a.rect.x1 : a.rect.cx() - 1.0;
      z.new_pit = AreaFrame{0.5 * (x0 + x1), a.rect.cy(), 0.0, 0.5 * (x1 - x0), 0.45 * a.rect.h()};
      z.has_new_pit = true;
      break;
    }
  }
  return z;
}

}  // namespace

double EarthworkDelta(const TerrainPlan& plan, int day, double x, double y) {
  double delta = 0.0;
  for (const TerrainPlan::Pit& p : plan.pits) {
    double u, v;
    ToFrame(p, x, y, &u, &v);
    const double inside = std::min(p.f.hl - std::abs(u), p.f.hw - std::abs(v));
    if (inside <= 0.0) continue;
    if (day < p.first_day) continue;
    if (day > p.last_day) {
      // Backfilled: a few centimetres of unevenness remain.
      delta += 0.04 * ValueNoise(p.seed, 3.0, u, v) * std::min(1.0, inside / 2.0);
      continue;
    }
    double d = std::min(PitDepthOn(p, day), inside * p.tan_bank);
    // The access ramp: from the middle of one side down into the pit, its sides at the bank
    // angle.
    const double s_in = p.ramp_side == 0   ? p.f.hl - u
                        : p.ramp_side == 1 ? p.f.hl + u
                        : p.ramp_side == 2 ? p.f.hw - v
                                           : p.f.hw + v;
    const double lat = (p.ramp_side < 2 ? std::abs(v) : std::abs(u)) - 0.5 * p.ramp_width;
    d = std::min(d, s_in * p.ramp_grade + std::max(0.0, lat) * p.tan_bank);
    delta -= d;
  }
  for (const TerrainPlan::Fill& f : plan.fills) {
    double u, v;
    ToFrame(f, x, y, &u, &v);
    const double inside = std::min(f.f.hl - std::abs(u), f.f.hw - std::abs(v));
    if (inside <= 0.0) continue;
    delta += std::min(FillHeightOn(f, day), inside * f.tan_side);
  }
  for (const TerrainPlan::Strip& st : plan.strips) {
    double u, v;
    ToFrame(st, x, y, &u, &v);
    const double front = st.front0 + st.speed * day;
    if (std::abs(v) > st.f.hw + 3.0 || u < -st.f.hl - 3.0 || u > std::min(front, st.f.hl) + 3.0)
      continue;
    // Weight 1 on the graded part, falling to 0 over 3 m at its edges and behind the front.
    const double wv = std::clamp((st.f.hw + 3.0 - std::abs(v)) / 3.0, 0.0, 1.0);
    const double wu = std::clamp((u + st.f.hl + 3.0) / 3.0, 0.0, 1.0) *
                      std::clamp((std::min(front, st.f.hl) + 3.0 - u) / 3.0, 0.0, 1.0);
    const double w = wv * wu;
    if (w <= 0.0) continue;
    const Layer& b = plan.base;
    const int r = std::clamp(static_cast<int>(b.rows() - y / plan.cell_size), 0, b.rows() - 1);
    const int c = std::clamp(static_cast<int>(x / plan.cell_size), 0, b.cols() - 1);
    delta += w * (st.z0 + st.gu * u + st.gv * v - b.at(r, c));
  }
  return delta;
}

std::vector<EarthworkState> FamilyEarthworks(const TerrainPlan& plan, int day) {
  std::vector<EarthworkState> out;
  for (const TerrainPlan::Pit& p : plan.pits) {
    if (day < p.first_day || day > p.last_day) continue;
    EarthworkState w;
    w.type = EarthworkState::Type::kPit;
    w.outer = p.f;
    w.depth = PitDepthOn(p, day);
    w.run = w.depth / p.tan_bank;
    out.push_back(w);
  }
  for (const TerrainPlan::Fill& f : plan.fills) {
    EarthworkState w;
    w.type = EarthworkState::Type::kFill;
    w.outer = f.f;
    w.depth = FillHeightOn(f, day);
    w.run = w.depth / f.tan_side;
    out.push_back(w);
  }
  for (const TerrainPlan::Strip& st : plan.strips) {
    EarthworkState w;
    w.type = EarthworkState::Type::kStrip;
    w.outer = st.f;
    out.push_back(w);
  }
  return out;
}

void FillFamilyDayGround(const SimConfig& cfg, const SiteGrid& grid, const Layer& terrain,
                         const LayoutData& lay, const TerrainPlan& plan, int day, Layer* ground,
                         std::uint8_t* flags) {
  (void)terrain;
  const int rows = grid.rows, cols = grid.cols;
  const double cs = grid.cell_size, H = rows * cs;
  *ground = plan.base;
  ApplyEarthworks(plan, day, grid, ground);
  // Ruts along the roads: two wheel tracks per lane, a few centimetres, new every day.
  Rng rut_rng(cfg.seed, {static_cast<std::uint64_t>(day), 0x46525554ull});
  const double half = 0.5 * plan.road_width;
  for (const auto& road : lay.roads) {
    for (std::size_t k = 0; k + 1 < road.size(); ++k) {
      const WorldPoint a = road[k], b = road[k + 1];
      const double len = std::hypot(b.x - a.x, b.y - a.y);
      if (len <= 0) continue;
      const double ux = (b.x - a.x) / len, uy = (b.y - a.y) / len;
      const double depth = rut_rng.Uniform(plan.rut_lo, plan.rut_hi),
                   phase = rut_rng.Uniform(0, 6.3);
      const double track = rut_rng.Uniform(0.85, 1.2);
      const int c0 = std::max(0, static_cast<int>((std::min(a.x, b.x) - half) / cs));
      const int c1 = std::min(cols - 1, static_cast<int>((std::max(a.x, b.x) + half) / cs));
      const int r0 = std::max(0, static_cast<int>((H - (std::max(a.y, b.y) + half)) / cs));
      const int r1 = std::min(rows - 1, static_cast<int>((H - (std::min(a.y, b.y) - half)) / cs));
      for (int r = r0; r <= r1; ++r) {
        const double y = H - (r + 0.5) * cs;
        float* out = ground->row_ptr(r);
        std::uint8_t* fl = flags + static_cast<std::size_t>(r) * cols;
        for (int c = c0; c <= c1; ++c) {
          const double x = (c + 0.5) * cs;
          const double sa = (x - a.x) * ux + (y - a.y) * uy;
          if (sa < -half || sa > len + half) continue;
          const double t = -(x - a.x) * uy + (y - a.y) * ux;
          if (std::abs(t) > half) continue;
          fl[c] |= kFlagRoad;
          // Lanes of ~3.5 m, a wheel track each side of a lane centre.
          const double lane = std::max(1.0, std::round(plan.road_width / 3.5));
          const double lw = plan.road_width / lane;
          const double lt = std::fmod(t + half, lw) - 0.5 * lw;
          const double d = std::abs(std::abs(lt) - 0.5 * track);
          if (d < 0.45) {
            const double g = std::exp(-d * d / (2 * 0.15 * 0.15));
            out[c] -= static_cast<float>(depth * (0.7 + 0.3 * std::sin(sa / 6.0 + phase)) * g);
          }
        }
      }
    }
  }
  // Daily mud: smooth noise of 1-3 cm, new every day.
  const std::uint64_t mud_seed = HashOf(cfg.seed, {static_cast<std::uint64_t>(day), 0x4D554446ull});
  const double lat = plan.mud_lattice;
  const int nx = static_cast<int>(cols * cs / lat) + 2, ny = static_cast<int>(rows * cs / lat) + 2;
  std::vector<float> nodes(static_cast<std::size_t>(nx) * ny);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      nodes[static_cast<std::size_t>(j) * nx + i] = static_cast<float>(
          plan.mud_amp *
          (2.0 * UnitFromBits(HashOf(mud_seed, {static_cast<std::uint64_t>(j * nx + i)}), 0) -
           1.0));
  for (int r = 0; r < rows; ++r) {
    const double fy = (H - (r + 0.5) * cs) / lat;
    const int j = static_cast<int>(fy);
    const float ty = static_cast<float>(fy - j);
    const float* n0 = nodes.data() + static_cast<std::size_t>(j) * nx;
    const float* n1 = n0 + nx;
    float* out = ground->row_ptr(r);
    for (int c = 0; c < cols; ++c) {
      const double fx = (c + 0.5) * cs / lat;
      const int i = static_cast<int>(fx);
      const float tx = static_cast<float>(fx - i);
      const float a0 = n0[i] + (n0[i + 1] - n0[i]) * tx, a1 = n1[i] + (n1[i + 1] - n1[i]) * tx;
      out[c] += a0 + (a1 - a0) * ty;
    }
  }
}

TerrainPlan PlanFamilyTerrain(const SimConfig& cfg, const SiteGrid& grid, const LayoutData& lay,
                              Layer* terrain) {
  TerrainPlan plan;
  plan.family = cfg.terrain_family;
  plan.cell_size = grid.cell_size;
  plan.road_width = lay.road_width;
  Rng rng(cfg.seed, {static_cast<std::uint64_t>(cfg.terrain_family), 0x54455252ull});
  struct Range {
    double lo, hi;
  };
  // Family ranges.
  Range tilt, bump_n, bump_amp, bump_r, micro, micro_lat, road_raise, crown, ditch, rut, mud,
      pit_rate, pit_bank, pit_depth0, fill_rate, fill_side;
  int terraces = 0;
  switch (cfg.terrain_family) {
    case 1:  // urban, levelled
      tilt = {0.0, 0.015}, bump_n = {2, 6}, bump_amp = {0.1, 0.5}, bump_r = {15, 40};
      micro = {0.015, 0.03}, micro_lat = {2, 3}, road_raise = {0.0, 0.15}, crown = {0.015, 0.025};
      ditch = {0, 0}, rut = {0.01, 0.04}, mud = {0.01, 0.02};
      pit_rate = {0.05, 0.15}, pit_bank = {26, 32}, pit_depth0 = {1.0, 3.0};
      fill_rate = {0.05, 0.15}, fill_side = {24, 30};
      break;
    case 2:  // open earthmoving, rolling ground
      tilt = {0.01, 0.04}, bump_n = {6, 15}, bump_amp = {0.5, 2.5}, bump_r = {25, 80};
      micro = {0.04, 0.10}, micro_lat = {3, 5}, road_raise = {0.2, 0.6}, crown = {0.03, 0.05};
      ditch = {0.2, 0.4}, rut = {0.04, 0.10}, mud = {0.02, 0.03};
      pit_rate = {0.15, 0.35}, pit_bank = {20, 28}, pit_depth0 = {2.0, 5.0};
      fill_rate = {0.15, 0.30}, fill_side = {18, 26};
      break;
    default:  // mixed, terraced
      tilt = {0.005, 0.03}, bump_n = {3, 10}, bump_amp = {0.3, 1.5}, bump_r = {15, 60};
      micro = {0.02, 0.06}, micro_lat = {2.5, 4}, road_raise = {0.1, 0.3}, crown = {0.02, 0.04};
      ditch = {0, 0.2}, rut = {0.03, 0.08}, mud = {0.01, 0.03};
      pit_rate = {0.08, 0.25}, pit_bank = {22, 32}, pit_depth0 = {1.5, 4.0};
      fill_rate = {0.08, 0.20}, fill_side = {20, 30};
      terraces = rng.Int(1, 2);
      break;
  }
  auto U = [&](const Range& r) { return rng.Uniform(r.lo, r.hi); };
  plan.rut_lo = rut.lo, plan.rut_hi = rut.hi;
  plan.mud_amp = U(mud);
  plan.mud_lattice = rng.Uniform(3.0, 6.0);
  const int rows = grid.rows, cols = grid.cols;
  const double cs = grid.cell_size, W = cols * cs, H = rows * cs;
  // Base: elevation, tilt, bumps, terraces, micro-relief.
  const double base = rng.Uniform(5.0, 80.0), g = U(tilt), dir = rng.Uniform(-kPi, kPi);
  const double gx = g * std::cos(dir), gy = g * std::sin(dir);
  plan.base.Reset(rows, cols, 0.0f);
  const std::uint64_t micro_seed = rng.Next();
  const double micro_amp = U(micro), micro_l = U(micro_lat);
  for (int r = 0; r < rows; ++r) {
    const double y = H - (r + 0.5) * cs;
    float* out = plan.base.row_ptr(r);
    for (int c = 0; c < cols; ++c) {
      const double x = (c + 0.5) * cs;
      out[c] = static_cast<float>(base + gx * (x - 0.5 * W) + gy * (y - 0.5 * H) +
                                  micro_amp * ValueNoise(micro_seed, micro_l, x, y));
    }
  }
  const int nb = static_cast<int>(std::lround(U(bump_n) * std::max(1.0, W * H / 30000.0)));
  for (int k = 0; k < nb; ++k) {
    const double bx = rng.Uniform(0, W), by = rng.Uniform(0, H),
                 amp = U(bump_amp) * (rng.Bernoulli(0.5) ? 1 : -1);
    const double sig = U(bump_r) / 2.0;
    const int c0 = std::max(0, static_cast<int>((bx - 3 * sig) / cs)),
              c1 = std::min(cols - 1, static_cast<int>((bx + 3 * sig) / cs));
    const int r0 = std::max(0, static_cast<int>((H - by - 3 * sig) / cs)),
              r1 = std::min(rows - 1, static_cast<int>((H - by + 3 * sig) / cs));
    for (int r = r0; r <= r1; ++r) {
      const double y = H - (r + 0.5) * cs;
      float* out = plan.base.row_ptr(r);
      for (int c = c0; c <= c1; ++c) {
        const double x = (c + 0.5) * cs, d2 = (x - bx) * (x - bx) + (y - by) * (y - by);
        out[c] += static_cast<float>(amp * std::exp(-d2 / (2 * sig * sig)));
      }
    }
  }
  for (int k = 0; k < terraces; ++k) {
    const double a = rng.Uniform(-kPi, kPi), nx = std::cos(a), ny = std::sin(a);
    const double off = rng.Uniform(0.3, 0.7) * (std::abs(nx) * W + std::abs(ny) * H) +
                       std::min(0.0, nx * W) + std::min(0.0, ny * H);
    const double hgt = rng.Uniform(0.5, 2.0),
                 run = hgt / std::tan(rng.Uniform(18.0, 28.0) * kPi / 180.0);
    for (int r = 0; r < rows; ++r) {
      const double y = H - (r + 0.5) * cs;
      float* out = plan.base.row_ptr(r);
      for (int c = 0; c < cols; ++c) {
        const double t = std::clamp(((c + 0.5) * cs * nx + y * ny - off) / run + 0.5, 0.0, 1.0);
        out[c] += static_cast<float>(hgt * t * t * (3 - 2 * t));
      }
    }
  }
  // Haul roads: raised, crowned, shoulders at 1:2, ditches (family 2).
  const double raise = U(road_raise), cross = U(crown), ditch_d = U(ditch);
  const double half = 0.5 * plan.road_width, shoulder = raise * 2.0 + 0.5;
  {
    Layer road_d(rows, cols, 0.0f), ditch_l(rows, cols, 0.0f);
    for (const auto& road : lay.roads) {
      for (std::size_t k = 0; k + 1 < road.size(); ++k) {
        const WorldPoint a = road[k], b = road[k + 1];
        const double len = std::hypot(b.x - a.x, b.y - a.y);
        if (len <= 0) continue;
        const double ux = (b.x - a.x) / len, uy = (b.y - a.y) / len;
        const double reach = half + shoulder + 1.5;
        const int c0 = std::max(0, static_cast<int>((std::min(a.x, b.x) - reach) / cs));
        const int c1 = std::min(cols - 1, static_cast<int>((std::max(a.x, b.x) + reach) / cs));
        const int r0 = std::max(0, static_cast<int>((H - (std::max(a.y, b.y) + reach)) / cs));
        const int r1 =
            std::min(rows - 1, static_cast<int>((H - (std::min(a.y, b.y) - reach)) / cs));
        for (int r = r0; r <= r1; ++r) {
          const double y = H - (r + 0.5) * cs;
          for (int c = c0; c <= c1; ++c) {
            const double x = (c + 0.5) * cs;
            const double sa = std::clamp((x - a.x) * ux + (y - a.y) * uy, 0.0, len);
            const double px = a.x + ux * sa, py = a.y + uy * sa;
            const double t = std::hypot(x - px, y - py);
            double h = 0.0;
            if (t <= half) {
              h = raise + cross * (half - t);
            } else if (t <= half + shoulder) {
              h = raise * (1.0 - (t - half) / shoulder);
            }
            float& cell = road_d.at(r, c);
            cell = std::max(cell, static_cast<float>(h));
            if (ditch_d > 0.0 && t > half + shoulder && t < half + shoulder + 1.2) {
              const double q = (t - half - shoulder) / 1.2;
              float& dd = ditch_l.at(r, c);
              dd = std::min(dd, static_cast<float>(-ditch_d * std::sin(kPi * q)));
            }
          }
        }
      }
    }
    for (std::int64_t i = 0; i < road_d.size(); ++i) {
      const float rd = road_d.data()[i];
      plan.base.data()[i] += rd > 0.0f ? rd : ditch_l.data()[i];
    }
  }
  // Earthworks.
  const Zones z = ZonesOf(cfg, lay);
  const int change = lay.change_day;
  auto make_pit = [&](const AreaFrame& f, int first_day) {
    TerrainPlan::Pit p;
    p.f = f;
    p.tan_bank = std::tan(U(pit_bank) * kPi / 180.0);
    p.max_depth = std::max(0.5, (std::min(f.hl, f.hw) - 1.5) * p.tan_bank);
    p.depth0 = std::min(U(pit_depth0), 0.6 * p.max_depth);
    if (first_day > 0) p.depth0 = std::min(0.3, p.depth0);
    p.rate = U(pit_rate);
    p.first_day = first_day;
    p.ramp_side = rng.Int(0, 3);
    p.ramp_width = rng.Uniform(4.0, 6.0);
    p.ramp_grade = rng.Uniform(0.10, 0.15);
    p.seed = rng.Next();
    return p;
  };
  for (std::size_t k = 0; k < z.pits.size(); ++k) {
    TerrainPlan::Pit p = make_pit(z.pits[k], 0);
    if (k == 0 && change >= 0 && cfg.num_days >= 3 && z.has_new_pit) p.last_day = change;
    plan.pits.push_back(p);
  }
  if (change >= 0 && cfg.num_days >= 3 && z.has_new_pit)
    plan.pits.push_back(make_pit(z.new_pit, change + 1));
  for (const AreaFrame& f : z.fills) {
    TerrainPlan::Fill fl;
    fl.f = f;
    fl.tan_side = std::tan(U(fill_side) * kPi / 180.0);
    fl.max_height = std::max(0.5, (std::min(f.hl, f.hw) - 1.0) * fl.tan_side);
    fl.h0 = std::min(rng.Uniform(0.3, 2.0), 0.5 * fl.max_height);
    fl.rate = U(fill_rate);
    plan.fills.push_back(fl);
  }
  for (const AreaFrame& f : z.strips) {
    TerrainPlan::Strip st;
    st.f = f;
    // The design plane: the least-squares plane of the strip's ground, smoothed a little.
    double su = 0, sv = 0, sz = 0, suu = 0, svv = 0, suz = 0, svz = 0;
    int n = 0;
    for (int k = 0; k < 81; ++k) {
      const double u = (k % 9 - 4) / 4.0 * f.hl, v = (k / 9 - 4) / 4.0 * f.hw;
      const double x = f.cx + u * std::cos(f.yaw) - v * std::sin(f.yaw);
      const double y = f.cy + u * std::sin(f.yaw) + v * std::cos(f.yaw);
      const int r = std::clamp(static_cast<int>(rows - y / cs), 0, rows - 1);
      const int c = std::clamp(static_cast<int>(x / cs), 0, cols - 1);
      const double zb = plan.base.at(r, c);
      su += u, sv += v, sz += zb, suu += u * u, svv += v * v, suz += u * zb, svz += v * zb, ++n;
    }
    st.z0 = sz / n + rng.Uniform(-0.1, 0.1);
    st.gu = suu > 0 ? (suz - su * sz / n) / (suu - su * su / n) : 0.0;
    st.gv = svv > 0 ? (svz - sv * sz / n) / (svv - sv * sv / n) : 0.0;
    st.front0 = -f.hl + rng.Uniform(0.0, 0.3) * f.hl;
    st.speed = 2.0 * f.hl / std::max(2, cfg.num_days) * rng.Uniform(0.6, 1.2);
    plan.strips.push_back(st);
  }
  for (auto& p : plan.pits) p.cos_yaw = std::cos(p.f.yaw), p.sin_yaw = std::sin(p.f.yaw);
  for (auto& f : plan.fills) f.cos_yaw = std::cos(f.f.yaw), f.sin_yaw = std::sin(f.f.yaw);
  for (auto& st : plan.strips) st.cos_yaw = std::cos(st.f.yaw), st.sin_yaw = std::sin(st.f.yaw);
  // The site's terrain: day 0 without mud and ruts.
  *terrain = plan.base;
  ApplyEarthworks(plan, 0, grid, terrain);
  return plan;
}

namespace {

void ApplyEarthworks(const TerrainPlan& plan, int day, const SiteGrid& grid, Layer* layer) {
  const int rows = grid.rows, cols = grid.cols;
  const double cs = grid.cell_size, H = rows * cs;
  std::vector<AreaFrame> frames;
  for (const auto& p : plan.pits) frames.push_back(p.f);
  for (const auto& f : plan.fills) frames.push_back(f.f);
  for (const auto& st : plan.strips)
    frames.push_back(AreaFrame{st.f.cx, st.f.cy, st.f.yaw, st.f.hl + 3.0, st.f.hw + 3.0});
  std::vector<std::uint8_t> mark(static_cast<std::size_t>(rows) * cols, 0);
  for (const AreaFrame& f : frames) {
    int r0, r1, c0, c1;
    FrameCells(f, 0.5, grid, &r0, &r1, &c0, &c1);
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) mark[static_cast<std::size_t>(r) * cols + c] = 1;
  }
  for (int r = 0; r < rows; ++r) {
    const double y = H - (r + 0.5) * cs;
    float* out = layer->row_ptr(r);
    for (int c = 0; c < cols; ++c) {
      if (!mark[static_cast<std::size_t>(r) * cols + c]) continue;
      out[c] += static_cast<float>(EarthworkDelta(plan, day, (c + 0.5) * cs, y));
    }
  }
}

}  // namespace

}  // namespace digmap::sim::internal
