// Semantic regions from fused fields (OpenCV connected components and contours).
#include "core/fuse/semantic_regions.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/fuse/edt.h"

namespace digmap::fuse {
namespace {

Polygon ContourToPolygon(const SiteGrid& grid, const std::vector<cv::Point>& contour, int r0,
                         int c0) {
  Polygon p;
  p.reserve(contour.size());
  for (const cv::Point& pt : contour) p.push_back(grid.CellCenter({pt.y + r0, pt.x + c0}));
  return p;
}

}  // namespace

absl::Status RegionParams::Validate() const {
  if (!(threshold > 0.0f && threshold <= 1.0f))
    return absl::InvalidArgumentError(
        absl::StrCat("RegionParams.threshold must be in (0, 1], got ", threshold));
  if (!(min_area_m2 >= 0.0))
    return absl::InvalidArgumentError(
        absl::StrCat("RegionParams.min_area_m2 must be >= 0, got ", min_area_m2));
  return absl::OkStatus();
}

bool SemanticRegion::ContainsCell(CellIndex c) const {
  // Cells are kept in row-major order (see ExtractRegions).
  return std::binary_search(cells.begin(), cells.end(), c, [](CellIndex a, CellIndex b) {
    return a.row != b.row ? a.row < b.row : a.col < b.col;
  });
}

absl::StatusOr<std::vector<SemanticRegion>> ExtractRegions(const SiteGrid& grid,
                                                           const FusedField& field,
                                                           ObjectClass object_class,
                                                           const RegionParams& params,
                                                           const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  if (field.rows() != grid.rows || field.cols() != grid.cols)
    return absl::InvalidArgumentError(absl::StrCat("ExtractRegions: field is ", field.rows(), "x",
                                                   field.cols(), ", grid ", grid.rows, "x",
                                                   grid.cols));
  std::vector<SemanticRegion> out;
  if (field.empty()) return out;
  // Bounding box of the tiles present, plus a 1-cell border so contours close.
  int ty0 = field.tiles_y(), ty1 = -1, tx0 = field.tiles_x(), tx1 = -1;
  for (int ty = 0; ty < field.tiles_y(); ++ty)
    for (int tx = 0; tx < field.tiles_x(); ++tx)
      if (field.Tile(ty, tx)) {
        ty0 = std::min(ty0, ty);
        ty1 = std::max(ty1, ty);
        tx0 = std::min(tx0, tx);
        tx1 = std::max(tx1, tx);
      }
  const int r0 = ty0 * kTileSize - 1, c0 = tx0 * kTileSize - 1;
  const int r1 = std::min(grid.rows, (ty1 + 1) * kTileSize) + 1;
  const int c1 = std::min(grid.cols, (tx1 + 1) * kTileSize) + 1;
  const int h = r1 - r0, w = c1 - c0;
  try {
    cv::Mat mask(h, w, CV_8U, cv::Scalar(0));
    for (int r = std::max(r0, 0); r < std::min(r1, grid.rows); ++r) {
      std::uint8_t* m = mask.ptr<std::uint8_t>(r - r0);
      for (int c = std::max(c0, 0); c < std::min(c1, grid.cols); ++c)
        m[c - c0] = field.At(r, c) >= params.threshold ? 255 : 0;
    }
    DIGMAP_RETURN_IF_ERROR(cancel.Check());
    cv::Mat labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
    const double cell_area = grid.cell_size * grid.cell_size;
    EdtWorkspace edt;
    std::vector<float> d2;
    for (int k = 1; k < n; ++k) {
      if (k % 16 == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
      const int count = stats.at<int>(k, cv::CC_STAT_AREA);
      if (count * cell_area < params.min_area_m2) continue;
      const int bx = stats.at<int>(k, cv::CC_STAT_LEFT), by = stats.at<int>(k, cv::CC_STAT_TOP);
      const int bw = stats.at<int>(k, cv::CC_STAT_WIDTH), bh = stats.at<int>(k, cv::CC_STAT_HEIGHT);
      SemanticRegion reg;
      reg.object_class = object_class;
      reg.cells.reserve(static_cast<std::size_t>(count));
      // Component mask with a 1-pixel border for findContours.
      cv::Mat comp(bh + 2, bw + 2, CV_8U, cv::Scalar(0));
      double sum = 0.0, sx = 0.0, sy = 0.0;
      float mx = 0.0f;
      for (int y = by; y < by + bh; ++y) {
        const int* l = labels.ptr<int>(y);
        for (int x = bx; x < bx + bw; ++x) {
          if (l[x] != k) continue;
          comp.at<std::uint8_t>(y - by + 1, x - bx + 1) = 255;
          const CellIndex cell{y + r0, x + c0};
          reg.cells.push_back(cell);
          const float v = field.At(cell.row, cell.col);
          sum += v;
          mx = std::max(mx, v);
          sx += x;
          sy += y;
        }
      }
      {
        // Distance to the outside: EDT with the non-region cells of the padded box as seeds.
        std::vector<std::uint8_t> outside(static_cast<std::size_t>(bh + 2) * (bw + 2));
        for (int y = 0; y < bh + 2; ++y)
          for (int x = 0; x < bw + 2; ++x)
            outside[static_cast<std::size_t>(y) * (bw + 2) + x] = comp.at<std::uint8_t>(y, x) == 0;
        edt.SquaredEdt(outside.data(), bh + 2, bw + 2, d2);
        reg.edge_distance_m.reserve(reg.cells.size());
        for (const CellIndex& cell : reg.cells) {
          const int y = cell.row - r0 - by + 1, x = cell.col - c0 - bx + 1;
          reg.edge_distance_m.push_back(
              std::sqrt(d2[static_cast<std::size_t>(y) * (bw + 2) + x]) * static_cast<float>(grid.cell_size));
        }
      }
      const double mean_x = sx / count, mean_y = sy / count;
      double cxx = 0.0, cyy = 0.0, cxy = 0.0;
      for (const CellIndex& cell : reg.cells) {
        // Local metres: x east, y north.
        const double dx = (cell.col - c0 - mean_x) * grid.cell_size;
        const double dy = -(cell.row - r0 - mean_y) * grid.cell_size;
        cxx += dx * dx;
        cyy += dy * dy;
        cxy += dx * dy;
      }
      cxx /= count;
      cyy /= count;
      cxy /= count;
      double yaw = 0.5 * std::atan2(2.0 * cxy, cxx - cyy);
      if (yaw <= -M_PI / 2) yaw += M_PI;
      const double tr = cxx + cyy, det = cxx * cyy - cxy * cxy;
      const double disc = std::sqrt(std::max(0.0, tr * tr / 4 - det));
      reg.main_axis_yaw = yaw;
      reg.main_axis_length = 4.0 * std::sqrt(std::max(0.0, tr / 2 + disc));
      reg.minor_axis_length = 4.0 * std::sqrt(std::max(0.0, tr / 2 - disc));
      reg.area_m2 = count * cell_area;
      reg.mean_potential = static_cast<float>(sum / count);
      reg.max_potential = mx;
      const WorldPoint a = grid.CellCenter({0, 0});
      reg.centroid = {a.x + (mean_x + c0) * grid.cell_size, a.y - (mean_y + r0) * grid.cell_size};
      std::vector<std::vector<cv::Point>> contours;
      std::vector<cv::Vec4i> hierarchy;
      cv::findContours(comp, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_SIMPLE);
      // The largest top-level contour is the outline; children of it are holes.
      int outer = -1;
      double best = -1.0;
      for (std::size_t i = 0; i < contours.size(); ++i) {
        if (hierarchy[i][3] >= 0) continue;
        const double a2 = std::abs(cv::contourArea(contours[i])) + contours[i].size();
        if (a2 > best) {
          best = a2;
          outer = static_cast<int>(i);
        }
      }
      if (outer < 0) continue;
      // Contour points are in comp coordinates: cell = point - 1 + (by, bx) + (r0, c0).
      reg.outline = ContourToPolygon(grid, contours[outer], by - 1 + r0, bx - 1 + c0);
      for (int ch = hierarchy[outer][2]; ch >= 0; ch = hierarchy[ch][0])
        reg.holes.push_back(ContourToPolygon(grid, contours[ch], by - 1 + r0, bx - 1 + c0));
      out.push_back(std::move(reg));
    }
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("ExtractRegions: OpenCV: ", e.what()));
  }
  std::sort(out.begin(), out.end(),
            [](const SemanticRegion& a, const SemanticRegion& b) { return a.area_m2 > b.area_m2; });
  return out;
}

absl::StatusOr<std::vector<SemanticRegion>> ExtractRegions(const FusedMap& map,
                                                           ObjectClass object_class,
                                                           const RegionParams& params,
                                                           const CancelToken& cancel) {
  DIGMAP_ASSIGN_OR_RETURN(std::vector<SemanticRegion> regions,
                          ExtractRegions(map.grid(), map.Field(object_class), object_class,
                                         params, cancel));
  for (SemanticRegion& r : regions) r.days_observed = map.DaysObserved(object_class, r.cells);
  return regions;
}

std::vector<const SemanticRegion*> SemanticMap::RegionsOf(ObjectClass c) const {
  std::vector<const SemanticRegion*> out;
  for (const SemanticRegion& r : regions)
    if (r.object_class == c) out.push_back(&r);
  std::sort(out.begin(), out.end(),
            [](const SemanticRegion* a, const SemanticRegion* b) { return a->area_m2 > b->area_m2; });
  return out;
}

absl::StatusOr<SemanticMap> BuildSemanticMap(const FusedMap& map, const RegionParams& params,
                                             const CancelToken& cancel) {
  SemanticMap out;
  out.grid = map.grid();
  out.region_params = params;
  out.num_days = static_cast<int>(map.active_days().size());
  // Classes are independent (FusedMap's const methods may run concurrently): extract them
  // on up to hardware_concurrency threads, then append in class order (deterministic).
  std::array<absl::StatusOr<std::vector<SemanticRegion>>, kNumObjectClasses> per_class;
  std::atomic<int> next{0};
  auto work = [&] {
    for (int i = next++; i < kNumObjectClasses; i = next++) {
      const ObjectClass c = kAllObjectClasses[i];
      out.fields[i] = map.Field(c);
      per_class[i] = ExtractRegions(map.grid(), out.fields[i], c, params, cancel);
      if (per_class[i].ok()) {
        for (SemanticRegion& r : *per_class[i]) r.days_observed = map.DaysObserved(c, r.cells);
      }
    }
  };
  const int threads =
      std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 1, kNumObjectClasses);
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  for (auto& regs : per_class) {
    if (!regs.ok()) return regs.status();
    for (SemanticRegion& r : *regs) out.regions.push_back(std::move(r));
  }
  return out;
}

}  // namespace digmap::fuse
