// Semantic and sparse maps of a site.
#include "core/sitemap/site_maps.h"

#include <cmath>
#include <string>
#include <vector>

#include "core/common/status_macros.h"
#include "core/common/surface_class.h"
#include "core/surface/colour_depth.h"

namespace digmap::sitemap {

absl::Status SiteMapParams::Validate() const {
  DIGMAP_RETURN_IF_ERROR(regions.Validate());
  DIGMAP_RETURN_IF_ERROR(nodes.Validate());
  if (!(std::isfinite(min_building_area_m2) && min_building_area_m2 >= 0.0)) {
    return absl::InvalidArgumentError("SiteMapParams.min_building_area_m2 must be >= 0");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::shared_ptr<const reloc::RelocMap>> DeriveSparseMap(
    const SiteGrid& grid, const fuse::SemanticMap* semantic, const Layer* latest_surface,
    const reloc::NodeMap* imported, const SiteMapParams& params) {
  const bool has_surface = latest_surface != nullptr && !latest_surface->empty();
  std::optional<reloc::NodeMap> nodes;
  if (imported != nullptr) {
    nodes = *imported;
  } else if (semantic != nullptr || has_surface) {
    std::vector<reloc::SemanticRegion> regions;
    if (semantic != nullptr) {
      for (const auto& r : semantic->regions) {
        if (r.object_class == ObjectClass::kNoise) continue;  // noise is no landmark
        regions.push_back({std::string(ObjectClassName(r.object_class)), r.outline, r.centroid});
      }
    }
    std::vector<reloc::Landmark> landmarks;
    if (has_surface) {
      DIGMAP_ASSIGN_OR_RETURN(
          auto buildings,
          surface::ClassAreas(*latest_surface, grid,
                              static_cast<float>(ToIndex(SurfaceClass::kBuilding)),
                              params.min_building_area_m2));
      for (const auto& b : buildings) landmarks.push_back({"building", b.centroid});
    }
    DIGMAP_ASSIGN_OR_RETURN(auto build, reloc::BuildNodeMap(regions, landmarks, params.nodes));
    nodes = std::move(build.map);
  }
  if (!nodes || nodes->empty()) return std::shared_ptr<const reloc::RelocMap>();
  return reloc::RelocMap::Create(std::move(*nodes));
}

absl::StatusOr<SiteMaps> DeriveSiteMaps(const fuse::FusedMap& fused, const Layer* latest_surface,
                                        const reloc::NodeMap* imported,
                                        const SiteMapParams& params, const CancelToken& cancel) {
  SiteMaps out;
  if (fused.num_days() > 0) {
    DIGMAP_ASSIGN_OR_RETURN(auto semantic, fuse::BuildSemanticMap(fused, params.regions, cancel));
    out.semantic = std::make_shared<const fuse::SemanticMap>(std::move(semantic));
  }
  DIGMAP_ASSIGN_OR_RETURN(out.sparse_map, DeriveSparseMap(fused.grid(), out.semantic.get(),
                                                          latest_surface, imported, params));
  return out;
}

}  // namespace digmap::sitemap
