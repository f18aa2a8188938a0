// Sparse semantic node maps (sparse-map paper, section 3.4): environment and road nodes.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/grid/geometry.h"
#include "core/grid/site_grid.h"

namespace digmap::reloc {

// A node category is a small integer id into the map's category table. The table holds the
// names: ObjectClassName() values ("dump_truck", "construction_material", ...) for nodes
// made from semantic regions and free names ("site_office", "toilet", "pole", ...) for
// other landmarks. Ids are dense, in order of first appearance; only the names are stable
// across maps and files (files store names, never ids).
using CategoryId = std::uint16_t;
inline constexpr std::size_t kMaxCategories = 65535;

// True when `name` can be a category: 1..64 characters of [A-Za-z0-9_.-] (no comma, colon
// or whitespace, which the map file uses as separators).
[[nodiscard]] bool IsValidCategoryName(std::string_view name);

// One environment node: a category and a world position [m] (z = 0, as in the paper).
struct EnvironmentNode {
  CategoryId category = 0;
  WorldPoint position;
  friend bool operator==(const EnvironmentNode&, const EnvironmentNode&) = default;
};

// The environment nodes of a site and their category table. A value type.
class NodeMap {
 public:
  NodeMap() = default;

  // Id of `name`, adding it when new. INVALID_ARGUMENT for a bad name,
  // RESOURCE_EXHAUSTED past kMaxCategories.
  [[nodiscard]] absl::StatusOr<CategoryId> InternCategory(std::string_view name);
  // Id of `name` or nullopt when the map has no such category.
  [[nodiscard]] std::optional<CategoryId> FindCategory(std::string_view name) const;
  [[nodiscard]] const std::string& CategoryName(CategoryId id) const { return categories_[id]; }
  [[nodiscard]] const std::vector<std::string>& categories() const { return categories_; }

  // Appends a node; INVALID_ARGUMENT for a bad category or a non-finite position.
  [[nodiscard]] absl::Status AddNode(std::string_view category, WorldPoint position);
  // Appends a node of an already interned category (no checks beyond the id's range).
  void AddNode(CategoryId category, WorldPoint position);

  [[nodiscard]] const std::vector<EnvironmentNode>& nodes() const { return nodes_; }
  [[nodiscard]] std::size_t size() const { return nodes_.size(); }
  [[nodiscard]] bool empty() const { return nodes_.empty(); }

  friend bool operator==(const NodeMap&, const NodeMap&) = default;

 private:
  std::vector<std::string> categories_;
  std::vector<EnvironmentNode> nodes_;
};

// A semantic region of the fused map, as the fusion module produces it (the server converts
// its regions into this plain struct). The node sits at `centroid` when given, else at the
// area centroid of `polygon`.
struct SemanticRegion {
  std::string category;  // ObjectClassName() of the region's class
  Polygon polygon;       // world coordinates; may be empty when centroid is set
  std::optional<WorldPoint> centroid;
};

// Any other landmark (site office, toilet, pole, ...).
struct Landmark {
  std::string category;
  WorldPoint position;
};

struct NodeMapParams {
  // Same-category nodes closer than this are replaced by their midpoint [m] (paper: 20 m).
  // 0 disables merging.
  double merge_radius_m = 20.0;

  [[nodiscard]] absl::Status Validate() const;
};

struct NodeMapBuild {
  NodeMap map;
  // For every input (regions first, then landmarks, in input order) the index of the node
  // that represents it after merging.
  std::vector<int> source_to_node;
};

// Environment nodes from regions and landmarks, merged per category.
//
// Merge (deterministic): inputs are taken in order (regions, then landmarks); each is
// merged into the nearest existing node of its category closer than merge_radius_m (ties:
// lower index), which moves to the midpoint of the two, as the paper replaces two nodes by
// their midpoint; when that move brings the node within the radius of another node of its
// category, those two are merged in turn (the higher index into the lower) until no two
// nodes of a category are closer than the radius. Without a near node the input becomes a
// new node. Categories are interned in order of first appearance.
//
// INVALID_ARGUMENT for bad params, a bad category name, a non-finite position or a region
// with neither a centroid nor a polygon of at least one vertex.
[[nodiscard]] absl::StatusOr<NodeMapBuild> BuildNodeMap(const std::vector<SemanticRegion>& regions,
                                                        const std::vector<Landmark>& landmarks,
                                                        const NodeMapParams& params = {});

// Area centroid of a polygon (vertex mean when its area is ~0). `polygon` must not be empty.
[[nodiscard]] WorldPoint PolygonCentroid(const Polygon& polygon);

// A vehicle pose along a recorded traversal.
struct TraversalPose {
  WorldPoint position;
  double yaw = 0.0;  // [rad], counter-clockwise from east
};

// A road node (paper, section 3.4): a point of the traversal linked to the nearest
// environment node on the vehicle's left and on its right (-1 when none within range).
struct RoadNode {
  WorldPoint position;
  double yaw = 0.0;    // [rad]
  int pose_index = 0;  // index into the traversal
  int left_node = -1;  // index into NodeMap::nodes()
  int right_node = -1;
  friend bool operator==(const RoadNode&, const RoadNode&) = default;
};

struct RoadNodeParams {
  double max_range_m = 60.0;         // environment nodes beyond this are not seen [m]
  double max_spacing_m = 20.0;       // a new road node after this distance along the road [m]
  double turn_threshold_rad = 0.35;  // a new road node after this heading change [rad]

  [[nodiscard]] absl::Status Validate() const;
};

// The nearest node strictly on the left (cross(heading, node - p) > 0) and on the right
// (< 0) of a vehicle at `pose`, within `max_range_m`: {left, right}, -1 when none.
struct SideNodes {
  int left = -1;
  double left_distance = 0.0;
  int right = -1;
  double right_distance = 0.0;
};
[[nodiscard]] SideNodes NearestSideNodes(const NodeMap& map, const TraversalPose& pose,
                                         double max_range_m);

// Road nodes along `traversal`, as the paper builds them while recording: the first pose is
// a road node; a later pose becomes one when its left or right environment node differs
// from the previous road node's, when the heading turned by more than turn_threshold_rad
// since the last road node, or when the vehicle moved more than max_spacing_m along the
// traversal since it. Built after merging, so road nodes link to the merged nodes (the
// paper re-links them to the midpoint). INVALID_ARGUMENT for bad params.
[[nodiscard]] absl::StatusOr<std::vector<RoadNode>> BuildRoadNodes(
    const NodeMap& map, const std::vector<TraversalPose>& traversal,
    const RoadNodeParams& params = {});

}  // namespace digmap::reloc
