// The maps a site's queries read, derived from its fused days and its latest orthophoto:
// the semantic regions (fuse) and the sparse node map for relocalization (reloc).
#pragma once

#include <memory>

#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/fuse/fused_map.h"
#include "core/fuse/semantic_regions.h"
#include "core/grid/layer.h"
#include "core/reloc/node_index.h"
#include "core/reloc/semantic_map.h"

namespace digmap::sitemap {

struct SiteMapParams {
  fuse::RegionParams regions;
  reloc::NodeMapParams nodes;
  // Buildings of the latest orthophoto at least this large become "building" landmarks
  // [m^2].
  double min_building_area_m2 = 4.0;

  // INVALID_ARGUMENT naming the bad field.
  [[nodiscard]] absl::Status Validate() const;
};

// Both maps. Immutable once built; shared by every snapshot that has not changed them.
struct SiteMaps {
  std::shared_ptr<const fuse::SemanticMap> semantic;  // null while no day is fused
  std::shared_ptr<const reloc::RelocMap> sparse_map;  // null when it has no node
};

// The sparse node map: `imported` when given (an operator's map file replaces the derived
// one), else one node per semantic region of a class other than noise and one "building"
// landmark per building area of `latest_surface` (SurfaceClass per cell of `grid`; null or
// empty: none), merged per category within params.nodes.merge_radius_m. Null when it has no
// node. INVALID_ARGUMENT for a surface layer that does not match `grid`.
[[nodiscard]] absl::StatusOr<std::shared_ptr<const reloc::RelocMap>> DeriveSparseMap(
    const SiteGrid& grid, const fuse::SemanticMap* semantic, const Layer* latest_surface,
    const reloc::NodeMap* imported, const SiteMapParams& params);

// Both maps of a site from its fused days (BuildSemanticMap; null when `fused` has no day)
// and DeriveSparseMap. CANCELLED / DEADLINE_EXCEEDED from `cancel`.
[[nodiscard]] absl::StatusOr<SiteMaps> DeriveSiteMaps(const fuse::FusedMap& fused,
                                                      const Layer* latest_surface,
                                                      const reloc::NodeMap* imported,
                                                      const SiteMapParams& params,
                                                      const CancelToken& cancel = {});

}  // namespace digmap::sitemap
