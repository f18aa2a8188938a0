// LiDAR sensor models: the classic per-cell sensor.
#include "core/sim/sensor.h"

#include <algorithm>
#include <cmath>
#include <limits>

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

// ---------------------------------------------------------------------------------------------
// Line-scanning airborne LiDAR (sensor families 1-3).

namespace {

double LogUniform(Rng& rng, double lo, double hi) {
  return std::exp(rng.Uniform(std::log(lo), std::log(hi)));
}

struct LidarScratch {
  std::vector<float> surf;    // fine surface [m]
  std::vector<float> coarse;  // max of 8 x 8 fine cells
  std::vector<float> super;   // max of 16 x 16 coarse cells
  std::vector<std::uint16_t> cnt;
  std::vector<float> sum, mx, mn, near_d2, near_z;
  std::vector<std::int32_t> artefact_cells;
  std::vector<std::uint8_t> artefact_kind;
  std::vector<float> fill_tmp;
  std::vector<std::int32_t> frontier, next;
};

LidarScratch& Lscratch() {
  thread_local LidarScratch s;
  return s;
}

constexpr int kCoarse = 8;  // fine cells per coarse cell side
constexpr int kSuper = 16;  // coarse cells per super tile side

class RayCaster {
 public:
  RayCaster(const float* surf, const float* coarse, const float* super, int frows, int fcols,
            double fcs, double H, float zmax, float zmin)
      : surf_(surf),
        coarse_(coarse),
        super_(super),
        frows_(frows),
        fcols_(fcols),
        crows_((frows + kCoarse - 1) / kCoarse),
        ccols_((fcols + kCoarse - 1) / kCoarse),
        srows_((crows_ + kSuper - 1) / kSuper),
        scols_((ccols_ + kSuper - 1) / kSuper),
        fcs_(fcs),
        H_(H),
        zmax_(zmax),
        zmin_(zmin) {}

  // First intersection of the ray o + t d (dz < 0) with the surface: t and the fine cell.
  bool Cast(double ox, double oy, double oz, double dx, double dy, double dz, double* t_hit,
            int* fine) const {
    double t = std::max(0.0, (oz - zmax_ - 0.01) / -dz);
    const double t_end = (oz - zmin_ + 0.01) / -dz;
    {
      // Start at the highest surface of the super tiles under the ray's descent.
      const double span = kCoarse * kSuper * fcs_;
      const double xa = ox + dx * t, ya = oy + dy * t, xb = ox + dx * t_end, yb = oy + dy * t_end;
      const int j0 = static_cast<int>(std::floor(std::min(xa, xb) / span));
      const int j1 = static_cast<int>(std::floor(std::max(xa, xb) / span));
      const int i0 = static_cast<int>(std::floor((H_ - std::max(ya, yb)) / span));
      const int i1 = static_cast<int>(std::floor((H_ - std::min(ya, yb)) / span));
      float local = -1e30f;
      for (int i = std::max(i0, 0); i <= std::min(i1, srows_ - 1); ++i)
        for (int j = std::max(j0, 0); j <= std::min(j1, scols_ - 1); ++j)
          local = std::max(local, super_[static_cast<std::size_t>(i) * scols_ + j]);
      if (local < -1e29f) return false;
      t = std::max(t, (oz - local - 0.01) / -dz);
    }
    // Fine-grid coordinates: X = x / fcs (columns), Y = (H - y) / fcs (rows).
    const double gx = dx / fcs_, gy = -dy / fcs_;
    const double X0 = ox / fcs_, Y0 = (H_ - oy) / fcs_;
    auto X = [&](double tt) { return X0 + gx * tt; };
    auto Y = [&](double tt) { return Y0 + gy * tt; };
    // Coarse DDA.
    const double cx = X(t) / kCoarse, cy = Y(t) / kCoarse;
    int ci = static_cast<int>(std::floor(cy)), cj = static_cast<int>(std::floor(cx));
    const int sx = gx > 0 ? 1 : -1, sy = gy > 0 ? 1 : -1;
    const double inf = std::numeric_limits<double>::infinity();
    const double cdx = std::abs(gx) > 1e-12 ? kCoarse / std::abs(gx) : inf;
    const double cdy = std::abs(gy) > 1e-12 ? kCoarse / std::abs(gy) : inf;
    double tmx = std::abs(gx) > 1e-12
                     ? t + ((gx > 0 ? (cj + 1) - cx : cx - cj) * kCoarse) / std::abs(gx)
                     : inf;
    double tmy = std::abs(gy) > 1e-12
                     ? t + ((gy > 0 ? (ci + 1) - cy : cy - ci) * kCoarse) / std::abs(gy)
                     : inf;
    while (t < t_end) {
      const double t_exit = std::min({tmx, tmy, t_end});
      const bool inside = ci >= 0 && ci < crows_ && cj >= 0 && cj < ccols_;
      if (inside) {
        const float cmax = coarse_[static_cast<std::size_t>(ci) * ccols_ + cj];
        if (oz + dz * t_exit <= cmax && FineMarch(t, t_exit, X0, Y0, gx, gy, oz, dz, t_hit, fine))
          return true;
      } else if ((ci < 0 && sy < 0) || (ci >= crows_ && sy > 0) || (cj < 0 && sx < 0) ||
                 (cj >= ccols_ && sx > 0)) {
        return false;  // leaving the grid
      }
      t = t_exit;
      if (tmx < tmy) {
        tmx += cdx;
        cj += sx;
      } else {
        tmy += cdy;
        ci += sy;
      }
    }
    return false;
  }

 private:
  bool FineMarch(double t0, double t1, double X0, double Y0, double gx, double gy, double oz,
                 double dz, double* t_hit, int* fine) const {
    const double tm = t0 + 1e-9;
    double fx = X0 + gx * tm, fy = Y0 + gy * tm;
    int i = static_cast<int>(std::floor(fy)), j = static_cast<int>(std::floor(fx));
    const int sx = gx > 0 ? 1 : -1, sy = gy > 0 ? 1 : -1;
    const double inf = std::numeric_limits<double>::infinity();
    const double ddx = std::abs(gx) > 1e-12 ? 1.0 / std::abs(gx) : inf;
    const double ddy = std::abs(gy) > 1e-12 ? 1.0 / std::abs(gy) : inf;
    double tmx = std::abs(gx) > 1e-12 ? t0 + (gx > 0 ? (j + 1) - fx : fx - j) / std::abs(gx) : inf;
    double tmy = std::abs(gy) > 1e-12 ? t0 + (gy > 0 ? (i + 1) - fy : fy - i) / std::abs(gy) : inf;
    double t = t0;
    while (t < t1) {
      const double te = std::min({tmx, tmy, t1});
      if (i >= 0 && i < frows_ && j >= 0 && j < fcols_) {
        const int fi = i * fcols_ + j;
        const float h = surf_[fi];
        if (oz + dz * te <= h) {
          const double z_enter = oz + dz * t;
          *t_hit = z_enter <= h ? t : (oz - h) / -dz;  // a wall, or the top
          *fine = fi;
          return true;
        }
      }
      t = te;
      if (tmx < tmy) {
        tmx += ddx;
        j += sx;
      } else {
        tmy += ddy;
        i += sy;
      }
    }
    return false;
  }

  const float* surf_;
  const float* coarse_;
  const float* super_;
  const int frows_, fcols_, crows_, ccols_, srows_, scols_;
  const double fcs_, H_;
  const float zmax_, zmin_;
};

// Fills NaN cells of `layer` from their valid 8-neighbours, wave after wave (at most
// `max_waves`), as an interpolated product does.
void GapFill(Layer* layer, int max_waves, LidarScratch& s) {
  const int rows = layer->rows(), cols = layer->cols();
  float* v = layer->data();
  s.frontier.clear();
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      if (std::isnan(v[r * cols + c])) s.frontier.push_back(r * cols + c);
  for (int wave = 0; wave < max_waves && !s.frontier.empty(); ++wave) {
    s.next.clear();
    s.fill_tmp.assign(s.frontier.size(), kMissing);
    for (std::size_t k = 0; k < s.frontier.size(); ++k) {
      const int li = s.frontier[k], r = li / cols, c = li % cols;
      float sum = 0.0f;
      int n = 0;
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          const int rr = r + dr, cc = c + dc;
          if ((dr == 0 && dc == 0) || rr < 0 || rr >= rows || cc < 0 || cc >= cols) continue;
          const float x = v[rr * cols + cc];
          if (!std::isnan(x)) sum += x, ++n;
        }
      if (n >= 2) s.fill_tmp[k] = sum / static_cast<float>(n);
    }
    for (std::size_t k = 0; k < s.frontier.size(); ++k) {
      if (std::isnan(s.fill_tmp[k]))
        s.next.push_back(s.frontier[k]);
      else
        v[s.frontier[k]] = s.fill_tmp[k];
    }
    if (s.next.size() == s.frontier.size()) break;
    std::swap(s.frontier, s.next);
  }
}

}  // namespace

LidarParams DrawLidarParams(const SimConfig& cfg, const LayoutData& lay, int day) {
  // Platform and product: per site; flight: per day.
  Rng site(cfg.seed, {static_cast<std::uint64_t>(cfg.sensor_family), 0x504C4154ull});
  Rng fly(cfg.seed, {static_cast<std::uint64_t>(cfg.sensor_family), static_cast<std::uint64_t>(day),
                     0x464C5954ull});
  LidarParams p;
  double alt_lo, alt_hi, ang_lo, ang_hi, ov_lo, ov_hi, den_lo, den_hi, sig_lo, sig_hi, bias_hi,
      div_lo, div_hi, loss_lo, loss_hi, speed_lo, speed_hi;
  double p_axis;
  switch (cfg.sensor_family) {
    case 1:  // multirotor UAV LiDAR: low, dense, precise; the paper's 3-band alternate rows
      alt_lo = 40, alt_hi = 70, ang_lo = 30, ang_hi = 35, ov_lo = 0.3, ov_hi = 0.5;
      den_lo = 100, den_hi = 400, sig_lo = 0.01, sig_hi = 0.03, bias_hi = 0.03;
      div_lo = 0.0003, div_hi = 0.0008, loss_lo = 0.01, loss_hi = 0.03;
      speed_lo = 4, speed_hi = 8, p_axis = 0.8;
      p.odd_rows = site.Bernoulli(0.7) ? SimConfig::OddRows::kMean
                                       : (site.Bernoulli(0.5) ? SimConfig::OddRows::kNearest
                                                              : SimConfig::OddRows::kNone);
      p.one_band = site.Bernoulli(0.1);
      p.gap_fill = site.Bernoulli(0.2);
      break;
    case 2:  // survey helicopter / fixed wing: high, sparse, noisier; 1-band DSM, interpolated
      alt_lo = 80, alt_hi = 120, ang_lo = 35, ang_hi = 40, ov_lo = 0.2, ov_hi = 0.35;
      den_lo = 15, den_hi = 80, sig_lo = 0.02, sig_hi = 0.05, bias_hi = 0.05;
      div_lo = 0.0003, div_hi = 0.0005, loss_lo = 0.02, loss_hi = 0.06;
      speed_lo = 15, speed_hi = 30, p_axis = 0.3;
      p.one_band = site.Bernoulli(0.65);
      p.one_band_max = site.Bernoulli(0.5);
      p.odd_rows = SimConfig::OddRows::kNone;
      p.gap_fill = site.Bernoulli(0.6);
      break;
    default:  // VTOL drone with a wide-beam scanner: mixed returns at edges
      alt_lo = 50, alt_hi = 100, ang_lo = 30, ang_hi = 40, ov_lo = 0.25, ov_hi = 0.5;
      den_lo = 40, den_hi = 200, sig_lo = 0.015, sig_hi = 0.04, bias_hi = 0.04;
      div_lo = 0.001, div_hi = 0.003, loss_lo = 0.01, loss_hi = 0.05;
      speed_lo = 8, speed_hi = 16, p_axis = 0.5;
      p.odd_rows = site.Bernoulli(0.6) ? SimConfig::OddRows::kNearest : SimConfig::OddRows::kMean;
      p.one_band = site.Bernoulli(0.2);
      p.one_band_max = true;
      p.gap_fill = site.Bernoulli(0.35);
      break;
  }
  const double site_alt = site.Uniform(alt_lo, alt_hi);
  const double site_density = LogUniform(site, den_lo, den_hi);
  const double site_sigma = site.Uniform(sig_lo, sig_hi);
  const double site_heading = site.Bernoulli(p_axis) ? (lay.width >= lay.height ? 0.0 : kPi / 2) +
                                                           (site.Bernoulli(0.5) ? 0.0 : kPi / 2)
                                                     : site.Uniform(-kPi, kPi);
  p.half_angle = site.Uniform(ang_lo, ang_hi) * kPi / 180.0;
  p.divergence = site.Uniform(div_lo, div_hi);
  p.altitude = std::clamp(site_alt + fly.Uniform(-8.0, 8.0), alt_lo, alt_hi);
  p.density = std::clamp(site_density * fly.Uniform(0.8, 1.25), den_lo, den_hi);
  p.range_sigma = std::clamp(site_sigma * fly.Uniform(0.85, 1.15), sig_lo, sig_hi);
  p.heading = fly.Bernoulli(0.8) ? site_heading + fly.Uniform(-0.05, 0.05) : fly.Uniform(-kPi, kPi);
  p.side_overlap = fly.Uniform(ov_lo, ov_hi);
  p.strip_offset = fly.Unit();
  p.speed = fly.Uniform(speed_lo, speed_hi);
  p.roll_amp = fly.Uniform(0.1, 1.0) * kPi / 180.0;
  p.pitch_amp = fly.Uniform(0.1, 0.8) * kPi / 180.0;
  p.yaw_amp = fly.Uniform(0.1, 0.6) * kPi / 180.0;
  p.alt_amp = fly.Uniform(0.2, 2.0);
  p.drift_amp = fly.Uniform(0.1, 1.5);
  p.wobble_period = fly.Uniform(2.0, 10.0);
  p.strip_bias = fly.Uniform(0.005, bias_hi);
  p.pulse_loss = fly.Uniform(loss_lo, loss_hi);
  p.water_loss = fly.Uniform(0.85, 0.99);
  p.multipath_rate = LogUniform(fly, 2e-6, 2e-5);
  p.flying_rate = LogUniform(fly, 5e-6, 5e-5);
  p.seed = HashOf(cfg.seed, {static_cast<std::uint64_t>(day), 0x4C494441ull});
  // Overrides win.
  if (cfg.density_pts_m2) p.density = *cfg.density_pts_m2;
  if (cfg.range_noise_m) p.range_sigma = *cfg.range_noise_m;
  if (cfg.one_band) p.one_band = *cfg.one_band;
  if (!cfg.three_band) p.one_band = true;
  if (cfg.odd_rows) p.odd_rows = *cfg.odd_rows;
  if (cfg.gap_fill) p.gap_fill = *cfg.gap_fill;
  return p;
}

void RunLidar(const LidarParams& p, const LidarInput& in, LidarOutput* out) {
  const SiteGrid& grid = *in.grid;
  const int rows = grid.rows, cols = grid.cols;
  const double cs = grid.cell_size, W = cols * cs, H = rows * cs;
  const int frows = 2 * rows, fcols = 2 * cols;
  const double fcs = 0.5 * cs;
  LidarScratch& s = Lscratch();
  const float* g = in.ground->data();
  // Fine surface: bilinear ground at the fine centres (+-cs/4), raised by object tops.
  s.surf.resize(static_cast<std::size_t>(frows) * fcols);
  float zmax = -1e30f, zmin = 1e30f, gsum = 0.0f;
  for (int i = 0; i < frows; ++i) {
    const int r = i / 2, r2 = std::clamp(i % 2 == 0 ? r - 1 : r + 1, 0, rows - 1);
    for (int j = 0; j < fcols; ++j) {
      const int c = j / 2, c2 = std::clamp(j % 2 == 0 ? c - 1 : c + 1, 0, cols - 1);
      const float a = g[r * cols + c], b = g[r * cols + c2], d = g[r2 * cols + c],
                  e = g[r2 * cols + c2];
      const float ground = 0.5625f * a + 0.1875f * (b + d) + 0.0625f * e;
      const std::size_t fi = static_cast<std::size_t>(i) * fcols + j;
      const float top = in.fine_top[fi];
      const float z = top > ground ? top : ground;
      s.surf[fi] = z;
      zmax = std::max(zmax, z);
      zmin = std::min(zmin, ground);
    }
  }
  for (int k = 0; k < rows * cols; ++k) gsum += g[k];
  const double zref = gsum / (rows * cols);
  const int crows = (frows + kCoarse - 1) / kCoarse, ccols = (fcols + kCoarse - 1) / kCoarse;
  s.coarse.assign(static_cast<std::size_t>(crows) * ccols, -1e30f);
  for (int i = 0; i < frows; ++i)
    for (int j = 0; j < fcols; ++j) {
      float& m = s.coarse[static_cast<std::size_t>(i / kCoarse) * ccols + j / kCoarse];
      m = std::max(m, s.surf[static_cast<std::size_t>(i) * fcols + j]);
    }
  const int srows = (crows + kSuper - 1) / kSuper, scols = (ccols + kSuper - 1) / kSuper;
  s.super.assign(static_cast<std::size_t>(srows) * scols, -1e30f);
  for (int i = 0; i < crows; ++i)
    for (int j = 0; j < ccols; ++j) {
      float& m = s.super[static_cast<std::size_t>(i / kSuper) * scols + j / kSuper];
      m = std::max(m, s.coarse[static_cast<std::size_t>(i) * ccols + j]);
    }
  const RayCaster caster(s.surf.data(), s.coarse.data(), s.super.data(), frows, fcols, fcs, H, zmax,
                         zmin);
  // Bins.
  const std::size_t n = static_cast<std::size_t>(rows) * cols;
  s.cnt.assign(n, 0);
  s.sum.assign(n, 0.0f);
  s.mx.assign(n, -1e30f);
  s.mn.assign(n, 1e30f);
  s.near_d2.assign(n, 1e30f);
  s.near_z.assign(n, 0.0f);
  s.artefact_cells.clear();
  s.artefact_kind.clear();
  auto bin = [&](double x, double y, double z) {
    if (x < 0 || y < 0 || x >= W || y >= H) return -1;
    const int c = static_cast<int>(x / cs), r = rows - 1 - static_cast<int>(y / cs);
    if (r < 0 || r >= rows || c < 0 || c >= cols) return -1;
    const int li = r * cols + c;
    const float zf = static_cast<float>(z);
    if (s.cnt[li] < 65535) ++s.cnt[li];
    s.sum[li] += zf;
    s.mx[li] = std::max(s.mx[li], zf);
    s.mn[li] = std::min(s.mn[li], zf);
    const double ex = x - (c + 0.5) * cs, ey = y - (rows - r - 0.5) * cs;
    const float d2 = static_cast<float>(ex * ex + ey * ey);
    if (d2 < s.near_d2[li]) s.near_d2[li] = d2, s.near_z[li] = zf;
    if (out->points != nullptr)
      out->points->push_back({static_cast<float>(x), static_cast<float>(y), zf});
    ++out->returns;
    return li;
  };
  // Flight plan.
  const double fxh = std::cos(p.heading), fyh = std::sin(p.heading);   // along track
  const double rxh = std::sin(p.heading), ryh = -std::cos(p.heading);  // across (right)
  double a0 = 1e30, a1 = -1e30, b0 = 1e30, b1 = -1e30;
  for (double x : {0.0, W})
    for (double y : {0.0, H}) {
      a0 = std::min(a0, x * rxh + y * ryh), a1 = std::max(a1, x * rxh + y * ryh);
      b0 = std::min(b0, x * fxh + y * fyh), b1 = std::max(b1, x * fxh + y * fyh);
    }
  const double swath = 2.0 * p.altitude * std::tan(p.half_angle);
  const double spacing = std::max(1.0, swath * (1.0 - p.side_overlap));
  const int per_line =
      std::max(8, static_cast<int>(std::lround(std::sqrt(p.density * spacing * swath))));
  const double dl = per_line / (p.density * spacing);
  const double dtheta = 2.0 * p.half_angle / per_line;
  std::vector<double> sin0(per_line), cos0(per_line);
  for (int i = 0; i < per_line; ++i) {
    const double th = -p.half_angle + (i + 0.5) * dtheta;
    sin0[i] = std::sin(th), cos0[i] = std::cos(th);
  }
  Rng phases(p.seed, {0x50484153ull});
  const double ph[8] = {phases.Uniform(0, 2 * kPi), phases.Uniform(0, 2 * kPi),
                        phases.Uniform(0, 2 * kPi), phases.Uniform(0, 2 * kPi),
                        phases.Uniform(0, 2 * kPi), phases.Uniform(0, 2 * kPi),
                        phases.Uniform(0, 2 * kPi), phases.Uniform(0, 2 * kPi)};
  const double w = 2.0 * kPi / p.wobble_period;
  int strip = 0;
  for (double ac = a0 - spacing * (1.0 - p.strip_offset); ac < a1 + spacing;
       ac += spacing, ++strip) {
    if (ac + 0.5 * swath < a0 || ac - 0.5 * swath > a1) continue;
    Rng srng(p.seed, {static_cast<std::uint64_t>(strip), 0x53545250ull});
    const double bx = srng.Normal() * p.strip_bias, by = srng.Normal() * p.strip_bias,
                 bz = srng.Normal() * p.strip_bias;
    const double dir = strip % 2 == 0 ? 1.0 : -1.0;
    // The pulses of a line whose nominal ground point can fall on the site (scan angles
    // widened by the roll wobble).
    const double slack = 1.31 * p.roll_amp + 0.01;
    const double h_lo = std::max(1.0, p.altitude - p.alt_amp - 2.0),
                 h_hi = p.altitude + p.alt_amp + 2.0;
    const double n_lo = a0 - ac - p.drift_amp - 2.0, n_hi = a1 - ac + p.drift_amp + 2.0;
    const double t_lo = std::min(std::atan(n_lo / h_lo), std::atan(n_lo / h_hi));
    const double t_hi = std::max(std::atan(n_hi / h_lo), std::atan(n_hi / h_hi));
    const double th_lo = (dir > 0 ? t_lo : -t_hi) - slack, th_hi = (dir > 0 ? t_hi : -t_lo) + slack;
    const int i_lo =
        std::clamp(static_cast<int>(std::floor((th_lo + p.half_angle) / dtheta)) - 1, 0, per_line);
    const int i_hi =
        std::clamp(static_cast<int>(std::ceil((th_hi + p.half_angle) / dtheta)) + 1, 0, per_line);
    std::uint64_t line = 0;
    for (double sa = b0 - 5.0; sa <= b1 + 5.0; sa += dl, ++line) {
      const double t = (dir > 0 ? sa - b0 : b1 - sa) / p.speed + strip * 40.0;
      const double roll =
          p.roll_amp * (std::sin(w * t + ph[0]) + 0.3 * std::sin(2.7 * w * t + ph[1]));
      const double pitch = p.pitch_amp * std::sin(0.8 * w * t + ph[2]);
      const double yaw = p.yaw_amp * std::sin(0.6 * w * t + ph[3]);
      const double alt = p.altitude + p.alt_amp * std::sin(0.5 * w * t + ph[4]);
      const double drift = p.drift_amp * std::sin(0.4 * w * t + ph[5]);
      const double ox = fxh * sa + rxh * (ac + drift), oy = fyh * sa + ryh * (ac + drift);
      const double oz = zref + alt;
      const double cy = std::cos(yaw), sy = std::sin(yaw);
      const double fx = fxh * cy - fyh * sy, fy = fxh * sy + fyh * cy;  // yawed axes
      const double rx = rxh * cy - ryh * sy, ry = rxh * sy + ryh * cy;
      const double sp = std::sin(pitch), cp = std::cos(pitch);
      const double sr = std::sin(roll), cr = std::cos(roll);
      const std::uint64_t lkey = Mix64(p.seed ^ (static_cast<std::uint64_t>(strip) << 40) ^ line);
      for (int i = i_lo; i < i_hi; ++i) {
        const std::uint64_t h = Mix64(lkey + static_cast<std::uint64_t>(i) * 0x9E3779B97F4A7C15ull);
        // sin / cos of the scan angle + roll + a small jitter (first order in the jitter).
        const double jit = 0.3 * (UnitFromBits(h, 0) - 0.5) * dtheta;
        const double sb = sin0[i] * cr + cos0[i] * sr, cb = cos0[i] * cr - sin0[i] * sr;
        const double st = sb + jit * cb, ct = cb - jit * sb;
        const double da = sp * ct, dc = st, dv = -cp * ct;
        const double dx = da * fx * dir + dc * rx * dir, dy = da * fy * dir + dc * ry * dir,
                     dz = dv;
        // Nominal ground point: skip pulses off the site.
        const double tn = (oz - zref) / -dz;
        const double gxn = ox + dx * tn, gyn = oy + dy * tn;
        if (gxn < 0.0 || gyn < 0.0 || gxn >= W || gyn >= H) continue;
        ++out->pulses;
        const float u1 = UnitFromBits(h, 1), u2 = UnitFromBits(h, 2);
        if (u1 < p.pulse_loss) continue;
        const std::uint64_t h2 = Mix64(h ^ 0xA5A5A5A5A5A5ull);
        const double ua = static_cast<double>(h2 >> 11) * (1.0 / 9007199254740992.0);
        if (ua < p.multipath_rate + p.flying_rate) {
          // An airborne return above the nominal ground point.
          const bool mp = ua < p.multipath_rate;
          const double above = mp ? 5.0 + 55.0 * u2 : 1.0 + 19.0 * u2;
          const double ta = (oz - (zref + above)) / -dz;
          const double x = ox + dx * ta, y = oy + dy * ta;
          const int li = bin(x, y, oz + dz * ta);
          if (li >= 0) {
            s.artefact_cells.push_back(li);
            s.artefact_kind.push_back(mp ? 1 : 0);
          }
          continue;
        }
        double th1;
        int fi;
        if (!caster.Cast(ox, oy, oz, dx, dy, dz, &th1, &fi)) continue;
        // Dropouts: water and dark objects.
        const int own = in.fine_own[fi] && s.surf[fi] == in.fine_top[fi] ? in.fine_own[fi] : 0;
        const float u3 = UnitFromBits(h2, 0);
        if (own > 0) {
          if (u3 < in.dropout[own - 1]) continue;
        } else {
          const int cell = (fi / fcols / 2) * cols + (fi % fcols) / 2;
          if ((in.flags[cell] & kFlagPuddle) && u3 < p.water_loss) continue;
        }
        double t_ret = th1;
        // Mixed returns: a beam footprint straddling a height edge.
        const double foot = 0.5 * th1 * p.divergence;
        if (foot > 0.02) {
          const int fr = fi / fcols, fc = fi % fcols;
          float lo = 1e30f, hi = -1e30f;
          for (int di = -1; di <= 1; ++di)
            for (int dj = -1; dj <= 1; ++dj) {
              const int ii = std::clamp(fr + di, 0, frows - 1),
                        jj = std::clamp(fc + dj, 0, fcols - 1);
              const float z = s.surf[static_cast<std::size_t>(ii) * fcols + jj];
              lo = std::min(lo, z), hi = std::max(hi, z);
            }
          if (hi - lo > 0.25f) {
            const double a = 2.0 * kPi * UnitFromBits(h2, 1);
            const double rad = foot * (0.5 + 0.5 * UnitFromBits(h2, 2));
            // A parallel ray through another point of the footprint: e1, e2 span the plane
            // perpendicular to the beam.
            const double pn = std::max(1e-9, std::hypot(dx, dy));
            const double e1x = -dy / pn, e1y = dx / pn;
            const double e2x = -dz * e1y, e2y = dz * e1x, e2z = dx * e1y - dy * e1x;
            const double ca = std::cos(a) * rad, sa = std::sin(a) * rad;
            double th2;
            int fi2;
            if (caster.Cast(ox + ca * e1x + sa * e2x, oy + ca * e1y + sa * e2y, oz + sa * e2z, dx,
                            dy, dz, &th2, &fi2)) {
              const double dt = th2 - th1;
              const float u4 = UnitFromBits(h2, 3);
              if (std::abs(dt) < 1.2) {
                t_ret = th1 + u4 * dt;  // one mixed echo between the two surfaces
              } else if (u4 > 0.65f) {
                t_ret = std::max(th1, th2);  // the farther surface wins this time
              } else {
                t_ret = std::min(th1, th2);
              }
            }
          }
        }
        const double noise = p.range_sigma * NormalFromBits(Mix64(h2 + 0x1234567ull));
        const double tr = t_ret + noise;
        double x = ox + dx * tr + bx, y = oy + dy * tr + by, z = oz + dz * tr + bz;
        if (own == 0 && t_ret == th1) {
          // Ground: the smooth (bilinear) surface instead of the fine cell's step.
          const double xh = ox + dx * th1, yh = oy + dy * th1;
          const double fxg = xh / cs - 0.5, fyg = (H - yh) / cs - 0.5;
          const int c0 = std::clamp(static_cast<int>(std::floor(fxg)), 0, cols - 1);
          const int r0 = std::clamp(static_cast<int>(std::floor(fyg)), 0, rows - 1);
          const int c1 = std::min(c0 + 1, cols - 1), r1 = std::min(r0 + 1, rows - 1);
          const float tx = static_cast<float>(std::clamp(fxg - c0, 0.0, 1.0));
          const float ty = static_cast<float>(std::clamp(fyg - r0, 0.0, 1.0));
          const float ga = g[r0 * cols + c0] + (g[r0 * cols + c1] - g[r0 * cols + c0]) * tx;
          const float gb = g[r1 * cols + c0] + (g[r1 * cols + c1] - g[r1 * cols + c0]) * tx;
          const double gz = ga + (gb - ga) * ty;
          const double tg = (oz - gz) / -dz + noise;
          x = ox + dx * tg + bx, y = oy + dy * tg + by, z = oz + dz * tg + bz;
        }
        (void)bin(x, y, z);
      }
    }
  }
  // The product.
  Layer& mx = *out->max;
  Layer& mn = *out->min;
  Layer& me = *out->mean;
  mx.Reset(rows, cols, kMissing);
  mn.Reset(rows, cols, kMissing);
  me.Reset(rows, cols, kMissing);
  for (int r = 0; r < rows; ++r) {
    const bool odd = r % 2 == 1;
    for (int c = 0; c < cols; ++c) {
      const int li = r * cols + c;
      const int k = s.cnt[li];
      if (k == 0) continue;
      const float mean = s.sum[li] / static_cast<float>(k);
      if (p.one_band) {
        me.data()[li] = p.one_band_max ? s.mx[li] : mean;
        continue;
      }
      if (odd && p.odd_rows != SimConfig::OddRows::kNone) {
        const float v = p.odd_rows == SimConfig::OddRows::kMean ? mean : s.near_z[li];
        mx.data()[li] = mn.data()[li] = me.data()[li] = v;
      } else {
        mx.data()[li] = s.mx[li];
        mn.data()[li] = s.mn[li];
        me.data()[li] = mean;
      }
    }
  }
  if (p.gap_fill) {
    if (p.one_band) {
      GapFill(&me, 60, s);
    } else {
      GapFill(&mx, 60, s);
      GapFill(&mn, 60, s);
      GapFill(&me, 60, s);
      // Keep the alternate-row format: odd rows carry one value in all three bands.
      if (p.odd_rows != SimConfig::OddRows::kNone) {
        for (int r = 1; r < rows; r += 2)
          for (int c = 0; c < cols; ++c) {
            const int li = r * cols + c;
            if (s.cnt[li] == 0) mx.data()[li] = mn.data()[li] = me.data()[li];
          }
      }
      // A filled cell keeps max >= mean >= min.
      for (std::size_t li = 0; li < n; ++li) {
        if (s.cnt[li] != 0 || std::isnan(me.data()[li])) continue;
        mx.data()[li] = std::max(mx.data()[li], me.data()[li]);
        mn.data()[li] = std::min(mn.data()[li], me.data()[li]);
      }
    }
  }
  // Artefacts that raised their cell more than 0.5 m.
  const Layer& top = p.one_band ? me : mx;
  std::vector<std::uint8_t> seen;
  for (std::size_t k = 0; k < s.artefact_cells.size(); ++k) {
    const int li = s.artefact_cells[k];
    const float v = top.data()[li];
    if (std::isnan(v) || !(v - g[li] > 0.5f)) continue;
    bool dup = false;
    for (const LidarArtefact& a : out->artefacts) dup |= a.cell.row * cols + a.cell.col == li;
    if (dup) continue;
    out->artefacts.push_back({CellIndex{li / cols, li % cols}, v - g[li], s.artefact_kind[k] == 1});
  }
}

void RenderOrthoGround(const SimConfig& cfg, const SiteGrid& grid, const LayoutData& lay, int day,
                       const Layer& ground, const Layer& terrain, const std::uint8_t* flags,
                       const std::int32_t* owner, std::vector<std::uint8_t>* rgb,
                       std::vector<std::uint8_t>* surface) {
  const int rows = grid.rows, cols = grid.cols;
  const double cs = grid.cell_size, W = lay.width, H = lay.height;
  const std::uint64_t key = HashOf(cfg.seed, {static_cast<std::uint64_t>(day), 0x4F525448ull});
  const std::vector<double>& ph = lay.edge_phase;
  const float* g = ground.data();
  for (int r = 0; r < rows; ++r) {
    const double y = (rows - r - 0.5) * cs;
    const float* gr = g + static_cast<std::size_t>(r) * cols;
    const float* gn = g + static_cast<std::size_t>(std::max(r - 1, 0)) * cols;
    const float* gs = g + static_cast<std::size_t>(std::min(r + 1, rows - 1)) * cols;
    for (int c = 0; c < cols; ++c) {
      const std::size_t li = static_cast<std::size_t>(r) * cols + c;
      if (owner[li] >= 0) continue;
      const double x = (c + 0.5) * cs;
      const double edge = std::min(std::min(y, H - y), std::min(x, W - x));
      int cr = 128, cg = 104, cb = 78;
      Surface surf = Surface::kSoil;
      if (flags[li] & kFlagRoad) {
        cr = 150, cg = 148, cb = 140;
        surf = Surface::kRoad;
      } else if (edge < 4.0 + 2.0 * std::sin(x / 5.0 + y / 7.0 + (ph.size() > 2 ? ph[2] : 0.0))) {
        cr = 80, cg = 120, cb = 55;
        surf = Surface::kVegetation;
      }
      (*surface)[li] = static_cast<std::uint8_t>(surf);
      const float wet = (gr[c] - terrain.data()[li]) * 400.0f;
      const float shade = (gr[std::max(c - 1, 0)] - gr[std::min(c + 1, cols - 1)] + gn[c] - gs[c]) *
                          static_cast<float>(40.0 / cs);
      const int nz = static_cast<int>(UnitFromBits(Mix64(key ^ li), 1) * 16.0f) - 8 -
                     std::clamp(static_cast<int>(wet), -30, 30) + static_cast<int>(shade);
      std::uint8_t* px = rgb->data() + 3 * li;
      px[0] = static_cast<std::uint8_t>(std::clamp(cr + nz, 0, 255));
      px[1] = static_cast<std::uint8_t>(std::clamp(cg + nz, 0, 255));
      px[2] = static_cast<std::uint8_t>(std::clamp(cb + nz, 0, 255));
    }
  }
}

}  // namespace digmap::sim::internal
