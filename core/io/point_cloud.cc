// Point-cloud rasterization and the hand-written LAS 1.2-1.4 reader.
#include "core/io/point_cloud.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/io/point_cloud_pcl.h"

namespace digmap::io {
namespace {

// Incremental max/min/mean/count rasterizer.
class Rasterizer {
 public:
  explicit Rasterizer(const SiteGrid& site) : out_{LayeredRaster(site)} {
    max_ = &out_.raster.Add(layers::kMax, kMissing);
    min_ = &out_.raster.Add(layers::kMin, kMissing);
    mean_ = &out_.raster.Add(layers::kMean, kMissing);
    count_ = &out_.raster.Add(layers::kCount, 0.0f);
    top_ = site.origin_y + site.rows * site.cell_size;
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

  absl::StatusOr<PointCloudRaster> Finish(const std::string& label) && {
    if (out_.points_on_grid == 0) {
      return absl::InvalidArgumentError(absl::StrCat(label, ": no finite point on the site grid (",
                                                     out_.points_read, " points read)"));
    }
    return std::move(out_);
  }

 private:
  PointCloudRaster out_;
  Layer* max_ = nullptr;
  Layer* min_ = nullptr;
  Layer* mean_ = nullptr;
  Layer* count_ = nullptr;
  double top_ = 0.0;
};

// Random access to the bytes of a file or a buffer.
class ByteSource {
 public:
  virtual ~ByteSource() = default;
  [[nodiscard]] virtual std::uint64_t size() const = 0;
  // False when [offset, offset + n) is not inside.
  [[nodiscard]] virtual bool Read(std::uint64_t offset, std::size_t n, std::uint8_t* dst) = 0;
};

class BufferSource final : public ByteSource {
 public:
  explicit BufferSource(std::span<const std::uint8_t> b) : b_(b) {}
  std::uint64_t size() const override { return b_.size(); }
  bool Read(std::uint64_t offset, std::size_t n, std::uint8_t* dst) override {
    if (offset > b_.size() || n > b_.size() - offset) return false;
    std::memcpy(dst, b_.data() + offset, n);
    return true;
  }

 private:
  std::span<const std::uint8_t> b_;
};

class FileSource final : public ByteSource {
 public:
  FileSource(std::ifstream f, std::uint64_t size) : f_(std::move(f)), size_(size) {}
  std::uint64_t size() const override { return size_; }
  bool Read(std::uint64_t offset, std::size_t n, std::uint8_t* dst) override {
    if (offset > size_ || n > size_ - offset) return false;
    f_.seekg(static_cast<std::streamoff>(offset));
    f_.read(reinterpret_cast<char*>(dst), static_cast<std::streamsize>(n));
    return static_cast<bool>(f_);
  }

 private:
  std::ifstream f_;
  std::uint64_t size_;
};

template <typename T>
T Le(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));  // LAS is little-endian; so are the supported hosts
  return v;
}

// Minimum record length of LAS point formats 0-10.
constexpr int kLasMinRecord[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};

absl::Status ReadLas(ByteSource& src, const std::string& label, std::int64_t max_points,
                     const std::function<void(double, double, double)>& sink) {
  if (src.size() == 0) return absl::InvalidArgumentError(absl::StrCat(label, ": empty file"));
  std::uint8_t h[375] = {};
  const std::size_t head = static_cast<std::size_t>(std::min<std::uint64_t>(375, src.size()));
  if (head < 227 || !src.Read(0, head, h) || std::memcmp(h, "LASF", 4) != 0)
    return absl::InvalidArgumentError(absl::StrCat(label, ": not a LAS file"));
  const int major = h[24], minor = h[25];
  if (major != 1 || minor < 2 || minor > 4) {
    return absl::UnimplementedError(
        absl::StrCat(label, ": LAS ", major, ".", minor, " not supported (1.2-1.4 are)"));
  }
  const std::uint16_t header_size = Le<std::uint16_t>(h + 94);
  const std::uint32_t data_offset = Le<std::uint32_t>(h + 96);
  const std::uint8_t format_byte = h[104];
  const std::uint16_t record_len = Le<std::uint16_t>(h + 105);
  std::uint64_t count = Le<std::uint32_t>(h + 107);
  if (format_byte & 0xC0) {
    return absl::UnimplementedError(
        absl::StrCat(label, ": compressed LAS (LAZ) is not supported; decompress it first"));
  }
  const int format = format_byte & 0x3F;
  if (format > 10)
    return absl::InvalidArgumentError(absl::StrCat(label, ": unknown LAS point format ", format));
  if (record_len < kLasMinRecord[format]) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": record length ", record_len,
                                                   " too short for point format ", format));
  }
  if (minor == 4) {
    if (header_size < 375 || head < 375)
      return absl::InvalidArgumentError(absl::StrCat(label, ": LAS 1.4 header truncated"));
    const std::uint64_t count14 = Le<std::uint64_t>(h + 247);
    if (count14 != 0 || format >= 6) count = count14;
  }
  const double sx = Le<double>(h + 131), sy = Le<double>(h + 139), sz = Le<double>(h + 147);
  const double ox = Le<double>(h + 155), oy = Le<double>(h + 163), oz = Le<double>(h + 171);
  if (!(sx != 0 && sy != 0 && sz != 0) || !std::isfinite(sx + sy + sz + ox + oy + oz))
    return absl::InvalidArgumentError(absl::StrCat(label, ": bad LAS scale/offset"));
  if (count == 0) return absl::InvalidArgumentError(absl::StrCat(label, ": LAS has no points"));
  if (count > static_cast<std::uint64_t>(max_points)) {
    return absl::ResourceExhaustedError(
        absl::StrCat(label, ": ", count, " points exceed max_points ", max_points));
  }
  if (data_offset < header_size || data_offset > src.size() ||
      (src.size() - data_offset) / record_len < count) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": LAS point data truncated (", count,
                                                   " points of ", record_len, " bytes announced)"));
  }
  constexpr std::uint64_t kChunk = 65536;
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(std::min(count, kChunk)) * record_len);
  for (std::uint64_t done = 0; done < count;) {
    const std::uint64_t k = std::min(kChunk, count - done);
    if (!src.Read(data_offset + done * record_len, static_cast<std::size_t>(k * record_len),
                  buf.data()))
      return absl::InvalidArgumentError(absl::StrCat(label, ": LAS read failed"));
    for (std::uint64_t i = 0; i < k; ++i) {
      const std::uint8_t* p = buf.data() + i * record_len;
      sink(Le<std::int32_t>(p) * sx + ox, Le<std::int32_t>(p + 4) * sy + oy,
           Le<std::int32_t>(p + 8) * sz + oz);
    }
    done += k;
  }
  return absl::OkStatus();
}

absl::StatusOr<FileSource> OpenFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    return absl::NotFoundError(absl::StrCat("point cloud not found: ", path));
  const std::uint64_t size = std::filesystem::file_size(path, ec);
  if (ec) return absl::InvalidArgumentError(absl::StrCat(path, ": cannot stat"));
  std::ifstream f(path, std::ios::binary);
  if (!f) return absl::InvalidArgumentError(absl::StrCat(path, ": cannot open"));
  return FileSource(std::move(f), size);
}

absl::Status CheckSite(const SiteGrid& site, const PointCloudOptions& options) {
  DIGMAP_RETURN_IF_ERROR(options.Validate());
  DIGMAP_RETURN_IF_ERROR(site.Validate());
  if (site.num_cells() > options.max_site_cells) {
    return absl::ResourceExhaustedError(
        absl::StrCat("site grid of ", site.num_cells(), " cells exceeds max_site_cells"));
  }
  return absl::OkStatus();
}

std::atomic<std::uint64_t> g_temp_counter{0};

}  // namespace

absl::Status PointCloudOptions::Validate() const {
  if (max_points < 1) return absl::InvalidArgumentError("max_points must be >= 1");
  if (max_site_cells < 1) return absl::InvalidArgumentError("max_site_cells must be >= 1");
  return absl::OkStatus();
}

absl::StatusOr<PointCloudFormat> PointCloudFormatFromPath(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".pcd") return PointCloudFormat::kPcd;
  if (ext == ".ply") return PointCloudFormat::kPly;
  if (ext == ".las") return PointCloudFormat::kLas;
  if (ext == ".laz") return absl::UnimplementedError("LAZ (compressed LAS) is not supported");
  return absl::InvalidArgumentError(absl::StrCat("unknown point cloud extension: ", path));
}

absl::StatusOr<std::vector<Point3d>> LoadPointCloud(const std::string& path,
                                                    PointCloudFormat format,
                                                    const PointCloudOptions& options) {
  DIGMAP_RETURN_IF_ERROR(options.Validate());
  DIGMAP_ASSIGN_OR_RETURN(FileSource src, OpenFile(path));
  if (src.size() == 0) return absl::InvalidArgumentError(absl::StrCat(path, ": empty file"));
  std::vector<Point3d> points;
  if (format == PointCloudFormat::kLas) {
    DIGMAP_RETURN_IF_ERROR(
        ReadLas(src, path, options.max_points, [&](double x, double y, double z) {
          points.push_back({x, y, z});
        }));
    return points;
  }
  DIGMAP_ASSIGN_OR_RETURN(points, internal::LoadPclPoints(path, format, options.max_points));
  if (points.empty()) return absl::InvalidArgumentError(absl::StrCat(path, ": no points"));
  return points;
}

absl::StatusOr<PointCloudRaster> RasterizePoints(std::span<const Point3d> points,
                                                 const SiteGrid& site,
                                                 const PointCloudOptions& options) {
  DIGMAP_RETURN_IF_ERROR(CheckSite(site, options));
  Rasterizer r(site);
  for (const Point3d& p : points) r.Add(p.x, p.y, p.z);
  return std::move(r).Finish("point cloud");
}

absl::StatusOr<PointCloudRaster> ReadPointCloud(const std::string& path, const SiteGrid& site,
                                                const PointCloudOptions& options) {
  DIGMAP_RETURN_IF_ERROR(CheckSite(site, options));
  DIGMAP_ASSIGN_OR_RETURN(PointCloudFormat format, PointCloudFormatFromPath(path));
  if (format == PointCloudFormat::kLas) {
    DIGMAP_ASSIGN_OR_RETURN(FileSource src, OpenFile(path));
    Rasterizer r(site);
    DIGMAP_RETURN_IF_ERROR(ReadLas(src, path, options.max_points,
                                   [&](double x, double y, double z) { r.Add(x, y, z); }));
    return std::move(r).Finish(path);
  }
  DIGMAP_ASSIGN_OR_RETURN(std::vector<Point3d> points, LoadPointCloud(path, format, options));
  Rasterizer r(site);
  for (const Point3d& p : points) r.Add(p.x, p.y, p.z);
  return std::move(r).Finish(path);
}

absl::StatusOr<PointCloudRaster> ReadPointCloudFromBuffer(std::span<const std::uint8_t> bytes,
                                                          PointCloudFormat format,
                                                          const SiteGrid& site,
                                                          const PointCloudOptions& options) {
  DIGMAP_RETURN_IF_ERROR(CheckSite(site, options));
  if (bytes.empty()) return absl::InvalidArgumentError("point cloud upload is empty");
  if (format == PointCloudFormat::kLas) {
    BufferSource src(bytes);
    Rasterizer r(site);
    DIGMAP_RETURN_IF_ERROR(ReadLas(src, "LAS upload", options.max_points,
                                   [&](double x, double y, double z) { r.Add(x, y, z); }));
    return std::move(r).Finish("LAS upload");
  }
  std::error_code ec;
  const std::filesystem::path tmp =
      std::filesystem::temp_directory_path(ec) /
      absl::StrCat("digmap_upload_", ::getpid(), "_", g_temp_counter.fetch_add(1),
                   format == PointCloudFormat::kPcd ? ".pcd" : ".ply");
  if (ec) return absl::InternalError("no temporary directory for the point cloud upload");
  {
    std::ofstream f(tmp, std::ios::binary);
    f.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
    if (!f) return absl::InternalError(absl::StrCat("cannot write ", tmp.string()));
  }
  absl::StatusOr<PointCloudRaster> result = ReadPointCloud(tmp.string(), site, options);
  std::filesystem::remove(tmp, ec);
  return result;
}

}  // namespace digmap::io
