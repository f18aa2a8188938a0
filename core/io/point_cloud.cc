// Point-cloud rasterization: the format parsers' points, transformed to the site CRS when the
// cloud names another, into max/min/mean/count layers; coverage and plausibility checks.
#include "core/io/point_cloud.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/status_macros.h"
#include "core/io/crs.h"
#include "core/io/gdal_util.h"
#include "core/io/point_cloud_formats.h"

namespace digmap::io {
namespace {

struct Box {
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0;
  double x1 = -std::numeric_limits<double>::infinity(), y1 = x1;
  void Add(double x, double y) {
    x0 = std::min(x0, x);
    x1 = std::max(x1, x);
    y0 = std::min(y0, y);
    y1 = std::max(y1, y);
  }
  bool empty() const { return !(x0 <= x1); }
};

// Incremental max/min/mean/count rasterizer; the points' boxes for the checks.
class Rasterizer {
 public:
  Rasterizer(const SiteGrid& site, const CancelToken& cancel)
      : out_{LayeredRaster(site), 0, 0, ""}, cancel_(cancel) {
    max_ = &out_.raster.Add(layers::kMax, kMissing);
    min_ = &out_.raster.Add(layers::kMin, kMissing);
    mean_ = &out_.raster.Add(layers::kMean, kMissing);
    count_ = &out_.raster.Add(layers::kCount, 0.0f);
    top_ = site.origin_y + site.rows * site.cell_size;
  }

  [[nodiscard]] absl::Status Add(std::span<const Point3d> batch) {
    for (const Point3d& p : batch) Add(p.x, p.y, p.z);
    return cancel_.Check();
  }

  void Add(double x, double y, double z) {
    ++out_.points_read;
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) return;
    const SiteGrid& g = out_.raster.grid();
    const double fc = std::floor((x - g.origin_x) / g.cell_size);
    const double fr = std::floor((top_ - y) / g.cell_size);
    if (fc < 0 || fr < 0 || fc >= g.cols || fr >= g.rows) return;
    const std::int64_t i = static_cast<std::int64_t>(fr) * g.cols + static_cast<std::int64_t>(fc);
    ++out_.points_on_grid;
    on_grid_.Add(x, y);
    const float zf = static_cast<float>(z);
    float& n = count_->data()[i];
    float& mx = max_->data()[i];
    float& mn = min_->data()[i];
    float& me = mean_->data()[i];
    n += 1.0f;
    if (n == 1.0f) {
      mx = mn = me = zf;
    } else {
      mx = std::max(mx, zf);
      mn = std::min(mn, zf);
      me += (zf - me) / n;  // running mean
    }
  }

  const Box& on_grid() const { return on_grid_; }
  PointCloudRaster& result() { return out_; }

  absl::StatusOr<PointCloudRaster> Finish(const std::string& label) && {
    if (out_.points_on_grid == 0) {
      return absl::InvalidArgumentError(absl::StrCat(label, ": no finite point on the site grid (",
                                                     out_.points_read, " points read)"));
    }
    return std::move(out_);
  }

 private:
  PointCloudRaster out_;
  const CancelToken& cancel_;
  Layer* max_ = nullptr;
  Layer* min_ = nullptr;
  Layer* mean_ = nullptr;
  Layer* count_ = nullptr;
  double top_ = 0.0;
  Box on_grid_;
};

// A parser's points: into the site CRS (when the cloud names another), then rasterized.
class SiteSink final : public internal::PointSink {
 public:
  SiteSink(const SiteGrid& site, const PointCloudOptions& options, const std::string& label,
           const CancelToken& cancel)
      : site_(site), options_(options), label_(label), raster_(site, cancel) {}

  absl::Status Begin(const internal::CloudInfo& info) override {
    crs_ = !info.crs.empty() ? info.crs : options_.crs;
    if (crs_.empty()) return absl::OkStatus();
    auto src = internal::ParseCrs(crs_);
    if (!src.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(
          label_, ": ", info.crs.empty() ? "the given " : "the file's ", src.status().message()));
    }
    auto dst = internal::ParseCrs(site_.crs);
    if (!dst.ok()) return absl::InvalidArgumentError(absl::StrCat("site ", dst.status().message()));
    source_ = internal::HorizontalCopy(src->get());
    const std::string what =
        absl::StrCat(label_, info.crs.empty() ? ": the given CRS" : ": its CRS");
    DIGMAP_RETURN_IF_ERROR(internal::CheckHorizontal(source_.get(), what));
    site_srs_ = std::move(*dst);
    crs_name_ = internal::CrsName(source_.get());
    if (OSRIsSame(source_.get(), site_srs_.get())) return absl::OkStatus();
    internal::QuietGdalErrors quiet;
    transform_.reset(OCTNewCoordinateTransformation(source_.get(), site_srs_.get()));
    if (transform_ == nullptr) {
      return absl::FailedPreconditionError(absl::StrCat(label_, ": no transformation from ",
                                                        crs_name_, " to the site CRS ", site_.crs));
    }
    return absl::OkStatus();
  }

  absl::Status Add(std::span<Point3d> batch) override {
    for (const Point3d& p : batch)
      if (std::isfinite(p.x) && std::isfinite(p.y)) file_box_.Add(p.x, p.y);
    if (transform_ != nullptr) {
      xs_.resize(batch.size());
      ys_.resize(batch.size());
      ok_.resize(batch.size());
      for (std::size_t i = 0; i < batch.size(); ++i) {
        xs_[i] = batch[i].x;
        ys_[i] = batch[i].y;
      }
      internal::QuietGdalErrors quiet;
      OCTTransformEx(transform_.get(), static_cast<int>(batch.size()), xs_.data(), ys_.data(),
                     nullptr, ok_.data());
      for (std::size_t i = 0; i < batch.size(); ++i) {
        const double nan = std::numeric_limits<double>::quiet_NaN();
        batch[i].x = ok_[i] ? xs_[i] : nan;
        batch[i].y = ok_[i] ? ys_[i] : nan;
      }
    }
    return raster_.Add(batch);
  }

  // The coverage and plausibility checks, then the raster.
  absl::StatusOr<PointCloudRaster> Finish() && {
    const bool assumed = crs_.empty();
    const std::string where = WhereText();
    const std::string hint =
        assumed ? absl::StrCat(
                      "; the file names no CRS, so its coordinates were taken to be in "
                      "the site's (",
                      site_.crs,
                      "): give the cloud's CRS (the upload's crs, e.g. "
                      "\"EPSG:4326\" for longitude/latitude) if they are not")
                : "";
    if (raster_.result().points_on_grid == 0) {
      return absl::InvalidArgumentError(absl::StrCat(label_, ": no finite point on the site grid (",
                                                     raster_.result().points_read,
                                                     " points read); ", where, hint));
    }
    const Box& b = raster_.on_grid();
    const double area = std::max(0.0, b.x1 - b.x0) * std::max(0.0, b.y1 - b.y0);
    const double share = area / (site_.width_m() * site_.height_m());
    if (share < options_.min_site_coverage) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s: covers %.2f%% of the site (the box around its %d points on the grid; at least "
          "%.4g%% required); %s%s",
          label_, 100.0 * share, raster_.result().points_on_grid,
          100.0 * options_.min_site_coverage, where, hint));
    }
    PointCloudRaster out = std::move(raster_.result());
    out.source_crs = transform_ != nullptr ? crs_name_ : "";
    return out;
  }

 private:
  std::string WhereText() const {
    const std::string site_text = absl::StrFormat(
        "the site spans x %.1f..%.1f, y %.1f..%.1f", site_.origin_x,
        site_.origin_x + site_.width_m(), site_.origin_y, site_.origin_y + site_.height_m());
    if (file_box_.empty()) return absl::StrCat("no point has finite x/y; ", site_text);
    const Box& f = file_box_;
    std::string text =
        absl::StrFormat("its points span x %.6g..%.6g, y %.6g..%.6g", f.x0, f.x1, f.y0, f.y1);
    if (!crs_.empty()) absl::StrAppend(&text, " in ", crs_name_);
    if (std::fabs(f.x0) <= 180 && std::fabs(f.x1) <= 180 && std::fabs(f.y0) <= 90 &&
        std::fabs(f.y1) <= 90 && (transform_ == nullptr))
      text += " (they look like longitude/latitude degrees)";
    return absl::StrCat(text, "; ", site_text);
  }

  const SiteGrid& site_;
  const PointCloudOptions& options_;
  const std::string& label_;
  Rasterizer raster_;
  std::string crs_;
  std::string crs_name_;
  internal::SrsPtr source_, site_srs_;
  internal::TransformPtr transform_;
  std::vector<double> xs_, ys_;
  std::vector<int> ok_;
  Box file_box_;
};

class CollectSink final : public internal::PointSink {
 public:
  explicit CollectSink(std::vector<Point3d>& out) : out_(out) {}
  absl::Status Begin(const internal::CloudInfo& /*info*/) override { return absl::OkStatus(); }
  absl::Status Add(std::span<Point3d> batch) override {
    out_.insert(out_.end(), batch.begin(), batch.end());
    return absl::OkStatus();
  }

 private:
  std::vector<Point3d>& out_;
};

absl::Status Parse(std::span<const std::uint8_t> bytes, PointCloudFormat format,
                   const std::string& label, std::int64_t max_points, internal::PointSink& sink) {
  switch (format) {
    case PointCloudFormat::kPcd:
      return internal::ReadPcd(bytes, label, max_points, sink);
    case PointCloudFormat::kPly:
      return internal::ReadPly(bytes, label, max_points, sink);
    case PointCloudFormat::kLas:
      return internal::ReadLas(bytes, label, max_points, sink);
  }
  return absl::InvalidArgumentError("unknown point cloud format");
}

// A file mapped read-only for the object's lifetime.
class MappedFile {
 public:
  static absl::StatusOr<std::unique_ptr<MappedFile>> Open(const std::string& path) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec))
      return absl::NotFoundError(absl::StrCat("point cloud not found: ", path));
    auto f = std::unique_ptr<MappedFile>(new MappedFile);
    f->fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    struct stat st {};
    if (f->fd_ < 0 || ::fstat(f->fd_, &st) != 0 || !S_ISREG(st.st_mode))
      return absl::InvalidArgumentError(absl::StrCat(path, ": cannot open"));
    f->size_ = static_cast<std::size_t>(st.st_size);
    if (f->size_ == 0) return f;
    void* p = ::mmap(nullptr, f->size_, PROT_READ, MAP_PRIVATE, f->fd_, 0);
    if (p == MAP_FAILED) return absl::InvalidArgumentError(absl::StrCat(path, ": cannot map"));
    f->data_ = static_cast<const std::uint8_t*>(p);
    return f;
  }
  ~MappedFile() {
    if (data_ != nullptr) ::munmap(const_cast<std::uint8_t*>(data_), size_);
    if (fd_ >= 0) ::close(fd_);
  }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  std::span<const std::uint8_t> bytes() const { return {data_, size_}; }

 private:
  MappedFile() = default;
  int fd_ = -1;
  const std::uint8_t* data_ = nullptr;
  std::size_t size_ = 0;
};

absl::Status CheckSite(const SiteGrid& site, const PointCloudOptions& options) {
  DIGMAP_RETURN_IF_ERROR(options.Validate());
  DIGMAP_RETURN_IF_ERROR(site.Validate());
  if (site.num_cells() > options.max_site_cells) {
    return absl::ResourceExhaustedError(
        absl::StrCat("site grid of ", site.num_cells(), " cells exceeds max_site_cells"));
  }
  return absl::OkStatus();
}

absl::StatusOr<PointCloudRaster> ReadOntoSite(std::span<const std::uint8_t> bytes,
                                              PointCloudFormat format, const SiteGrid& site,
                                              const PointCloudOptions& options,
                                              const std::string& label, const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(CheckSite(site, options));
  if (bytes.empty()) return absl::InvalidArgumentError(absl::StrCat(label, " is empty"));
  SiteSink sink(site, options, label, cancel);
  DIGMAP_RETURN_IF_ERROR(Parse(bytes, format, label, options.max_points, sink));
  return std::move(sink).Finish();
}

const char* FormatName(PointCloudFormat f) {
  switch (f) {
    case PointCloudFormat::kPcd:
      return "PCD upload";
    case PointCloudFormat::kPly:
      return "PLY upload";
    case PointCloudFormat::kLas:
      return "LAS upload";
  }
  return "point cloud upload";
}

}  // namespace

absl::Status PointCloudOptions::Validate() const {
  if (max_points < 1) return absl::InvalidArgumentError("max_points must be >= 1");
  if (max_site_cells < 1) return absl::InvalidArgumentError("max_site_cells must be >= 1");
  if (!(min_site_coverage >= 0 && min_site_coverage <= 1))
    return absl::InvalidArgumentError("min_site_coverage must be in [0, 1]");
  if (!crs.empty()) {
    if (absl::Status st = ValidateInputCrs(crs); !st.ok())
      return absl::InvalidArgumentError(absl::StrCat("crs: ", st.message()));
  }
  return absl::OkStatus();
}

absl::StatusOr<PointCloudFormat> PointCloudFormatFromPath(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".pcd") return PointCloudFormat::kPcd;
  if (ext == ".ply") return PointCloudFormat::kPly;
  if (ext == ".las") return PointCloudFormat::kLas;
  if (ext == ".laz") return absl::UnimplementedError(internal::kLazMessage);
  return absl::InvalidArgumentError(absl::StrCat("unknown point cloud extension: ", path));
}

absl::StatusOr<std::vector<Point3d>> LoadPointCloud(const std::string& path,
                                                    PointCloudFormat format,
                                                    const PointCloudOptions& options) {
  DIGMAP_RETURN_IF_ERROR(options.Validate());
  DIGMAP_ASSIGN_OR_RETURN(auto file, MappedFile::Open(path));
  if (file->bytes().empty()) return absl::InvalidArgumentError(absl::StrCat(path, ": empty file"));
  std::vector<Point3d> points;
  CollectSink sink(points);
  DIGMAP_RETURN_IF_ERROR(Parse(file->bytes(), format, path, options.max_points, sink));
  return points;
}

absl::StatusOr<PointCloudRaster> RasterizePoints(std::span<const Point3d> points,
                                                 const SiteGrid& site,
                                                 const PointCloudOptions& options,
                                                 const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(CheckSite(site, options));
  Rasterizer r(site, cancel);
  constexpr std::size_t kBatch = 1 << 16;
  for (std::size_t i = 0; i < points.size(); i += kBatch)
    DIGMAP_RETURN_IF_ERROR(r.Add(points.subspan(i, std::min(kBatch, points.size() - i))));
  return std::move(r).Finish("point cloud");
}

absl::StatusOr<PointCloudRaster> ReadPointCloud(const std::string& path, const SiteGrid& site,
                                                const PointCloudOptions& options,
                                                const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(CheckSite(site, options));
  DIGMAP_ASSIGN_OR_RETURN(PointCloudFormat format, PointCloudFormatFromPath(path));
  DIGMAP_ASSIGN_OR_RETURN(auto file, MappedFile::Open(path));
  return ReadOntoSite(file->bytes(), format, site, options, path, cancel);
}

absl::StatusOr<PointCloudRaster> ReadPointCloudFromBuffer(std::span<const std::uint8_t> bytes,
                                                          PointCloudFormat format,
                                                          const SiteGrid& site,
                                                          const PointCloudOptions& options,
                                                          const CancelToken& cancel) {
  return ReadOntoSite(bytes, format, site, options, FormatName(format), cancel);
}

}  // namespace digmap::io
