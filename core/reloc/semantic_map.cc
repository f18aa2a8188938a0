// Building sparse semantic node maps: category table, merging, road nodes.
#include "core/reloc/semantic_map.h"

#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace digmap::reloc {
namespace {

double Dist2(WorldPoint a, WorldPoint b) {
  const double dx = a.x - b.x;
  const double dy = a.y - b.y;
  return dx * dx + dy * dy;
}

bool Finite(WorldPoint p) { return std::isfinite(p.x) && std::isfinite(p.y); }

double WrapAngle(double a) {
  a = std::fmod(a + M_PI, 2.0 * M_PI);
  if (a < 0) a += 2.0 * M_PI;
  return a - M_PI;
}

}  // namespace

bool IsValidCategoryName(std::string_view name) {
  if (name.empty() || name.size() > 64) return false;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '.' || c == '-';
    if (!ok) return false;
  }
  return true;
}

absl::StatusOr<CategoryId> NodeMap::InternCategory(std::string_view name) {
  if (auto id = FindCategory(name)) return *id;
  if (!IsValidCategoryName(name)) {
    return absl::InvalidArgumentError(absl::StrCat("bad category name '", std::string(name),
                                                   "' (want 1-64 characters of [A-Za-z0-9_.-])"));
  }
  if (categories_.size() >= kMaxCategories) {
    return absl::ResourceExhaustedError("too many node categories");
  }
  categories_.emplace_back(name);
  return static_cast<CategoryId>(categories_.size() - 1);
}

std::optional<CategoryId> NodeMap::FindCategory(std::string_view name) const {
  for (std::size_t i = 0; i < categories_.size(); ++i) {
    if (categories_[i] == name) return static_cast<CategoryId>(i);
  }
  return std::nullopt;
}

absl::Status NodeMap::AddNode(std::string_view category, WorldPoint position) {
  if (!Finite(position)) {
    return absl::InvalidArgumentError(
        absl::StrCat("node of category '", std::string(category), "' has a non-finite position"));
  }
  auto id = InternCategory(category);
  if (!id.ok()) return id.status();
  AddNode(*id, position);
  return absl::OkStatus();
}

void NodeMap::AddNode(CategoryId category, WorldPoint position) {
  nodes_.push_back({category, position});
}

absl::Status NodeMapParams::Validate() const {
  if (!(merge_radius_m >= 0.0) || !std::isfinite(merge_radius_m)) {
    return absl::InvalidArgumentError("merge_radius_m must be finite and >= 0");
  }
  return absl::OkStatus();
}

absl::Status RoadNodeParams::Validate() const {
  if (!(max_range_m > 0.0)) return absl::InvalidArgumentError("max_range_m must be > 0");
  if (!(max_spacing_m > 0.0)) return absl::InvalidArgumentError("max_spacing_m must be > 0");
  if (!(turn_threshold_rad > 0.0)) {
    return absl::InvalidArgumentError("turn_threshold_rad must be > 0");
  }
  return absl::OkStatus();
}

WorldPoint PolygonCentroid(const Polygon& polygon) {
  const WorldPoint o = polygon.front();
  double a2 = 0.0, cx = 0.0, cy = 0.0, mx = 0.0, my = 0.0;
  const std::size_t n = polygon.size();
  for (std::size_t i = 0; i < n; ++i) {
    const double x0 = polygon[i].x - o.x, y0 = polygon[i].y - o.y;
    const double x1 = polygon[(i + 1) % n].x - o.x, y1 = polygon[(i + 1) % n].y - o.y;
    const double cr = x0 * y1 - x1 * y0;
    a2 += cr;
    cx += (x0 + x1) * cr;
    cy += (y0 + y1) * cr;
    mx += x0;
    my += y0;
  }
  if (std::abs(a2) < 1e-9) return {o.x + mx / n, o.y + my / n};
  return {o.x + cx / (3.0 * a2), o.y + cy / (3.0 * a2)};
}

absl::StatusOr<NodeMapBuild> BuildNodeMap(const std::vector<SemanticRegion>& regions,
                                          const std::vector<Landmark>& landmarks,
                                          const NodeMapParams& params) {
  if (absl::Status st = params.Validate(); !st.ok()) return st;
  NodeMapBuild out;
  // Working copy: merged nodes plus, per node, which inputs it represents.
  std::vector<EnvironmentNode> nodes;
  std::vector<int> node_of_source;
  std::vector<int> redirect;  // node -> node it was merged into (-1: alive)
  const double r2 = params.merge_radius_m * params.merge_radius_m;

  auto nearest_same = [&](int self, CategoryId cat, WorldPoint p) {
    int best = -1;
    double best_d2 = std::numeric_limits<double>::infinity();
    for (int k = 0; k < static_cast<int>(nodes.size()); ++k) {
      if (k == self || redirect[k] >= 0 || nodes[k].category != cat) continue;
      const double d2 = Dist2(nodes[k].position, p);
      if (d2 < r2 && d2 < best_d2) {
        best_d2 = d2;
        best = k;
      }
    }
    return best;
  };

  auto add_source = [&](std::string_view category, WorldPoint p) -> absl::Status {
    if (!Finite(p)) {
      return absl::InvalidArgumentError(absl::StrCat("input ", node_of_source.size(), " ('",
                                                     std::string(category),
                                                     "') has a non-finite position"));
    }
    auto cat = out.map.InternCategory(category);
    if (!cat.ok()) return cat.status();
    int target = params.merge_radius_m > 0.0 ? nearest_same(-1, *cat, p) : -1;
    if (target < 0) {
      nodes.push_back({*cat, p});
      redirect.push_back(-1);
      node_of_source.push_back(static_cast<int>(nodes.size()) - 1);
      return absl::OkStatus();
    }
    node_of_source.push_back(target);
    WorldPoint& t = nodes[target].position;
    t = {0.5 * (t.x + p.x), 0.5 * (t.y + p.y)};
    // Cascade: the moved node may now be near another node of its category.
    for (;;) {
      const int other = nearest_same(target, *cat, nodes[target].position);
      if (other < 0) break;
      const int keep = std::min(target, other);
      const int drop = std::max(target, other);
      WorldPoint& k = nodes[keep].position;
      const WorldPoint d = nodes[drop].position;
      k = {0.5 * (k.x + d.x), 0.5 * (k.y + d.y)};
      redirect[drop] = keep;
      target = keep;
    }
    return absl::OkStatus();
  };

  for (std::size_t i = 0; i < regions.size(); ++i) {
    const SemanticRegion& r = regions[i];
    if (!r.centroid && r.polygon.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("region ", i, " ('", r.category, "') has neither centroid nor polygon"));
    }
    if (absl::Status st =
            add_source(r.category, r.centroid ? *r.centroid : PolygonCentroid(r.polygon));
        !st.ok()) {
      return st;
    }
  }
  for (const Landmark& l : landmarks) {
    if (absl::Status st = add_source(l.category, l.position); !st.ok()) return st;
  }

  // Compact: alive nodes keep their relative order.
  std::vector<int> final_index(nodes.size(), -1);
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    if (redirect[k] >= 0) continue;
    final_index[k] = static_cast<int>(out.map.size());
    out.map.AddNode(nodes[k].category, nodes[k].position);
  }
  out.source_to_node.reserve(node_of_source.size());
  for (int k : node_of_source) {
    while (redirect[k] >= 0) k = redirect[k];
    out.source_to_node.push_back(final_index[k]);
  }
  return out;
}

SideNodes NearestSideNodes(const NodeMap& map, const TraversalPose& pose, double max_range_m) {
  SideNodes s;
  const double hx = std::cos(pose.yaw), hy = std::sin(pose.yaw);
  double best_l = max_range_m * max_range_m, best_r = best_l;
  const auto& nodes = map.nodes();
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const double dx = nodes[i].position.x - pose.position.x;
    const double dy = nodes[i].position.y - pose.position.y;
    const double d2 = dx * dx + dy * dy;
    const double cross = hx * dy - hy * dx;
    if (cross > 0.0 && d2 <= best_l) {
      if (d2 < best_l || s.left < 0) s.left = static_cast<int>(i);
      best_l = d2;
    } else if (cross < 0.0 && d2 <= best_r) {
      if (d2 < best_r || s.right < 0) s.right = static_cast<int>(i);
      best_r = d2;
    }
  }
  if (s.left >= 0) s.left_distance = std::sqrt(best_l);
  if (s.right >= 0) s.right_distance = std::sqrt(best_r);
  return s;
}

absl::StatusOr<std::vector<RoadNode>> BuildRoadNodes(const NodeMap& map,
                                                     const std::vector<TraversalPose>& traversal,
                                                     const RoadNodeParams& params) {
  if (absl::Status st = params.Validate(); !st.ok()) return st;
  std::vector<RoadNode> road;
  double travelled = 0.0;
  for (std::size_t i = 0; i < traversal.size(); ++i) {
    const TraversalPose& pose = traversal[i];
    if (!Finite(pose.position) || !std::isfinite(pose.yaw)) {
      return absl::InvalidArgumentError(absl::StrCat("traversal pose ", i, " is not finite"));
    }
    if (i > 0) travelled += std::sqrt(Dist2(pose.position, traversal[i - 1].position));
    const SideNodes s = NearestSideNodes(map, pose, params.max_range_m);
    bool add = road.empty();
    if (!add) {
      const RoadNode& last = road.back();
      add = s.left != last.left_node || s.right != last.right_node ||
            std::abs(WrapAngle(pose.yaw - last.yaw)) > params.turn_threshold_rad ||
            travelled > params.max_spacing_m;
    }
    if (add) {
      road.push_back({pose.position, pose.yaw, static_cast<int>(i), s.left, s.right});
      travelled = 0.0;
    }
  }
  return road;
}

}  // namespace digmap::reloc
