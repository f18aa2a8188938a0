// Cell-set outline tracing by chaining boundary edges.
#include "core/sim/outline.h"

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <limits>

namespace digmap::sim {

Polygon TraceCellOutline(const SiteGrid& grid, const std::vector<CellIndex>& cells) {
  if (cells.empty()) return {};
  int r0 = std::numeric_limits<int>::max(), c0 = r0, r1 = std::numeric_limits<int>::min(), c1 = r1;
  for (const CellIndex& c : cells) {
    r0 = std::min(r0, c.row);
    r1 = std::max(r1, c.row);
    c0 = std::min(c0, c.col);
    c1 = std::max(c1, c.col);
  }
  const int h = r1 - r0 + 1, w = c1 - c0 + 1;
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(h) * w, 0);
  for (const CellIndex& c : cells)
    mask[static_cast<std::size_t>(c.row - r0) * w + (c.col - c0)] = 1;
  auto in = [&](int r, int c) {
    return r >= 0 && r < h && c >= 0 && c < w && mask[static_cast<std::size_t>(r) * w + c] != 0;
  };
  // Lattice vertices (x = col corner, y = row corner), y grows southward.
  const int vw = w + 1;
  const std::size_t nv = static_cast<std::size_t>(h + 1) * vw;
  std::vector<int> out_a(nv, -1), out_b(nv, -1);
  auto vid = [&](int x, int y) { return y * vw + x; };
  auto add = [&](int from, int to) {
    if (out_a[from] < 0) {
      out_a[from] = to;
    } else {
      out_b[from] = to;
    }
  };
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      if (!in(r, c)) continue;
      if (!in(r - 1, c)) add(vid(c, r), vid(c + 1, r));
      if (!in(r, c + 1)) add(vid(c + 1, r), vid(c + 1, r + 1));
      if (!in(r + 1, c)) add(vid(c + 1, r + 1), vid(c, r + 1));
      if (!in(r, c - 1)) add(vid(c, r + 1), vid(c, r));
    }
  }
  std::vector<int> best, loop;
  double best_area = -1.0;
  for (std::size_t start = 0; start < nv; ++start) {
    while (out_a[start] >= 0) {
      loop.clear();
      int prev = -1;
      int cur = static_cast<int>(start);
      while (true) {
        int next;
        if (out_b[cur] >= 0 && prev >= 0) {
          // Two ways on at a diagonal contact: take the right turn (screen frame), which keeps
          // diagonal pieces apart.
          const int dx_in = cur % vw - prev % vw, dy_in = cur / vw - prev / vw;
          const int a = out_a[cur];
          const int dx_a = a % vw - cur % vw, dy_a = a / vw - cur / vw;
          const bool a_right = dx_in * dy_a - dy_in * dx_a > 0;
          if (a_right) {
            next = a;
            out_a[cur] = out_b[cur];
          } else {
            next = out_b[cur];
          }
          out_b[cur] = -1;
        } else if (out_a[cur] >= 0) {
          next = out_a[cur];
          out_a[cur] = out_b[cur];
          out_b[cur] = -1;
        } else {
          break;  // closed (back at a vertex with no edge left)
        }
        loop.push_back(cur);
        prev = cur;
        cur = next;
        if (cur == static_cast<int>(start)) break;
      }
      double area2 = 0.0;
      for (std::size_t i = 0; i < loop.size(); ++i) {
        const int p = loop[i], q = loop[(i + 1) % loop.size()];
        area2 += static_cast<double>(p % vw) * (q / vw) - static_cast<double>(q % vw) * (p / vw);
      }
      if (std::abs(area2) > best_area) {
        best_area = std::abs(area2);
        best = loop;
      }
    }
  }
  // Drop collinear vertices and convert to world coordinates.
  Polygon poly;
  const std::size_t n = best.size();
  for (std::size_t i = 0; i < n; ++i) {
    const int p = best[(i + n - 1) % n], q = best[i], s = best[(i + 1) % n];
    const int dx1 = q % vw - p % vw, dy1 = q / vw - p / vw;
    const int dx2 = s % vw - q % vw, dy2 = s / vw - q / vw;
    if (dx1 * dy2 - dy1 * dx2 == 0) continue;
    const int x = q % vw, y = q / vw;
    poly.push_back({grid.origin_x + (c0 + x) * grid.cell_size,
                    grid.origin_y + (grid.rows - (r0 + y)) * grid.cell_size});
  }
  return poly;
}

}  // namespace digmap::sim
