// Cell unions traced along cell edges into simple rings.
#include "core/export/cell_polygons.h"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <unordered_map>

namespace digmap::exporting {
namespace {

// A lattice vertex (cell corner) of the padded bounding box: x east, y south.
struct Vertex {
  int x = 0;
  int y = 0;
  friend bool operator==(const Vertex&, const Vertex&) = default;
};

// A unit boundary edge with the component's interior on its left (world frame, y north).
struct Edge {
  std::int64_t from_key = 0;
  Vertex from;
  Vertex to;
  bool used = false;
};

// Direction index of an edge in the world frame: 0 east, 1 north, 2 west, 3 south (y south
// in lattice coordinates, so north is -y).
int Direction(const Edge& e) {
  if (e.to.x > e.from.x) return 0;
  if (e.to.y < e.from.y) return 1;
  if (e.to.x < e.from.x) return 2;
  return 3;
}

// Twice the signed area of a ring in the world frame (counter-clockwise positive).
std::int64_t TwiceArea(const std::vector<Vertex>& ring) {
  std::int64_t a = 0;
  for (std::size_t i = 0, n = ring.size(); i < n; ++i) {
    const Vertex& p = ring[i];
    const Vertex& q = ring[(i + 1) % n];
    // World y = -lattice y.
    a += static_cast<std::int64_t>(p.x) * (-q.y) - static_cast<std::int64_t>(q.x) * (-p.y);
  }
  return a;
}

// Drops vertices where the ring goes straight on.
std::vector<Vertex> DropCollinear(const std::vector<Vertex>& ring) {
  std::vector<Vertex> out;
  const std::size_t n = ring.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Vertex& a = ring[(i + n - 1) % n];
    const Vertex& b = ring[i];
    const Vertex& c = ring[(i + 1) % n];
    const std::int64_t cross = static_cast<std::int64_t>(b.x - a.x) * (c.y - b.y) -
                               static_cast<std::int64_t>(b.y - a.y) * (c.x - b.x);
    if (cross != 0) out.push_back(b);
  }
  return out;
}

// Even-odd test of the point (2x, 2y) / 2 against a lattice ring (doubled coordinates keep
// edge midpoints integral).
bool RingContainsDoubled(const std::vector<Vertex>& ring, int x2, int y2) {
  bool inside = false;
  for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
    const std::int64_t xi = 2 * ring[i].x, yi = 2 * ring[i].y;
    const std::int64_t xj = 2 * ring[j].x, yj = 2 * ring[j].y;
    if ((yi > y2) != (yj > y2)) {
      // x of the crossing, compared without division.
      const std::int64_t lhs = (x2 - xi) * (yj - yi);
      const std::int64_t rhs = (xj - xi) * (y2 - yi);
      if ((yj - yi) > 0 ? lhs < rhs : lhs > rhs) inside = !inside;
    }
  }
  return inside;
}

class Tracer {
 public:
  explicit Tracer(int width) : width_(width) {}

  // The simple rings of one component's boundary edges.
  std::vector<std::vector<Vertex>> Rings(std::vector<Edge> edges) {
    std::sort(edges.begin(), edges.end(),
              [](const Edge& a, const Edge& b) { return a.from_key < b.from_key; });
    std::vector<std::vector<Vertex>> rings;
    for (std::size_t start = 0; start < edges.size(); ++start) {
      if (edges[start].used) continue;
      // A closed walk (every vertex has as many edges in as out, so it can only end where
      // it began), then split at repeated vertices.
      std::vector<Vertex> walk;
      std::size_t cur = start;
      while (true) {
        Edge& e = edges[cur];
        e.used = true;
        walk.push_back(e.from);
        const std::int64_t key = Key(e.to);
        auto it = std::lower_bound(edges.begin(), edges.end(), key,
                                   [](const Edge& x, std::int64_t k) { return x.from_key < k; });
        std::size_t next = edges.size();
        int options = 0;
        for (; it != edges.end() && it->from_key == key; ++it) {
          if (it->used) continue;
          const std::size_t idx = static_cast<std::size_t>(it - edges.begin());
          // Where two edges leave a corner (cells meeting diagonally), turn left, around the
          // same cell; the split below makes the rings simple either way.
          if (options == 0 || Direction(*it) == (Direction(e) + 1) % 4) next = idx;
          ++options;
        }
        if (next == edges.size()) break;
        cur = next;
      }
      SplitSimple(walk, &rings);
    }
    return rings;
  }

  std::int64_t Key(Vertex v) const { return static_cast<std::int64_t>(v.y) * (width_ + 1) + v.x; }

 private:
  // Splits a closed walk into simple loops at repeated vertices.
  void SplitSimple(const std::vector<Vertex>& walk, std::vector<std::vector<Vertex>>* rings) {
    std::vector<Vertex> stack;
    std::unordered_map<std::int64_t, std::size_t> position;
    auto visit = [&](const Vertex& v) {
      auto it = position.find(Key(v));
      if (it == position.end()) {
        position.emplace(Key(v), stack.size());
        stack.push_back(v);
        return;
      }
      const std::size_t p = it->second;
      rings->emplace_back(stack.begin() + static_cast<std::ptrdiff_t>(p), stack.end());
      for (std::size_t i = p + 1; i < stack.size(); ++i) position.erase(Key(stack[i]));
      stack.resize(p + 1);
    };
    for (const Vertex& v : walk) visit(v);
    visit(walk.front());  // closes the last loop
  }

  int width_;
};

}  // namespace

std::vector<CellPolygon> CellUnionPolygons(const SiteGrid& grid,
                                           const std::vector<CellIndex>& cells) {
  int r0 = std::numeric_limits<int>::max(), c0 = r0, r1 = -1, c1 = -1;
  for (const CellIndex& c : cells) {
    if (!grid.Contains(c)) continue;
    r0 = std::min(r0, c.row);
    r1 = std::max(r1, c.row);
    c0 = std::min(c0, c.col);
    c1 = std::max(c1, c.col);
  }
  if (r1 < 0) return {};
  // Bitmap of the bounding box with one empty cell of padding on every side.
  const int w = c1 - c0 + 3, h = r1 - r0 + 3;
  std::vector<std::int32_t> label(static_cast<std::size_t>(w) * h, 0);  // -1 set, >0 component
  auto at = [&](int x, int y) -> std::int32_t& {
    return label[static_cast<std::size_t>(y) * w + x];
  };
  for (const CellIndex& c : cells) {
    if (grid.Contains(c)) at(c.col - c0 + 1, c.row - r0 + 1) = -1;
  }
  Tracer tracer(w);
  const double north = grid.origin_y + grid.height_m();
  auto world = [&](const Vertex& v) {
    return WorldPoint{grid.origin_x + (c0 - 1 + v.x) * grid.cell_size,
                      north - (r0 - 1 + v.y) * grid.cell_size};
  };
  std::vector<CellPolygon> out;
  std::vector<std::pair<int, int>> component, todo;
  std::int32_t next_label = 0;
  for (int y = 1; y < h - 1; ++y) {
    for (int x = 1; x < w - 1; ++x) {
      if (at(x, y) != -1) continue;
      // 4-connected component, flood fill.
      ++next_label;
      component.clear();
      todo.assign(1, {x, y});
      at(x, y) = next_label;
      while (!todo.empty()) {
        const auto [cx, cy] = todo.back();
        todo.pop_back();
        component.emplace_back(cx, cy);
        const int nx[4] = {cx + 1, cx - 1, cx, cx};
        const int ny[4] = {cy, cy, cy + 1, cy - 1};
        for (int k = 0; k < 4; ++k) {
          if (at(nx[k], ny[k]) == -1) {
            at(nx[k], ny[k]) = next_label;
            todo.emplace_back(nx[k], ny[k]);
          }
        }
      }
      // Boundary edges, interior on the left in the world frame (y north = lattice -y).
      std::vector<Edge> edges;
      auto add = [&](Vertex a, Vertex b) { edges.push_back({tracer.Key(a), a, b, false}); };
      for (const auto& [cx, cy] : component) {
        if (at(cx, cy + 1) != next_label) add({cx, cy + 1}, {cx + 1, cy + 1});  // south
        if (at(cx + 1, cy) != next_label) add({cx + 1, cy + 1}, {cx + 1, cy});  // east
        if (at(cx, cy - 1) != next_label) add({cx + 1, cy}, {cx, cy});          // north
        if (at(cx - 1, cy) != next_label) add({cx, cy}, {cx, cy + 1});          // west
      }
      std::vector<std::vector<Vertex>> shells, holes;
      for (std::vector<Vertex>& ring : tracer.Rings(std::move(edges))) {
        ring = DropCollinear(ring);
        (TwiceArea(ring) > 0 ? shells : holes).push_back(std::move(ring));
      }
      // A 4-connected component has one shell; the containment test only guards that.
      const std::size_t first = out.size();
      for (const auto& s : shells) {
        CellPolygon p;
        for (const Vertex& v : s) p.shell.push_back(world(v));
        out.push_back(std::move(p));
      }
      for (const auto& hole : holes) {
        std::size_t owner = first;
        if (shells.size() > 1) {
          // The midpoint of a hole edge lies strictly inside its shell or outside it.
          const int mx = hole[0].x + hole[1].x, my = hole[0].y + hole[1].y;
          for (std::size_t s = 0; s < shells.size(); ++s) {
            if (RingContainsDoubled(shells[s], mx, my)) owner = first + s;
          }
        }
        Polygon ring;
        for (const Vertex& v : hole) ring.push_back(world(v));
        out[owner].holes.push_back(std::move(ring));
      }
    }
  }
  return out;
}

}  // namespace digmap::exporting
