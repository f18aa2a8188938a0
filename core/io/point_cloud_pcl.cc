// PCD / PLY loading through PCL (the only core/io file that includes PCL headers).
#include "core/io/point_cloud_pcl.h"

#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

#include <cstring>
#include <exception>
#include <fstream>
#include <string>

#include "absl/strings/str_cat.h"

namespace digmap::io::internal {
namespace {

// Byte offset and type of field `name`; false when absent or not float32/float64.
bool FindField(const pcl::PCLPointCloud2& cloud, const char* name, std::uint32_t* offset,
               bool* is_double) {
  for (const auto& f : cloud.fields) {
    if (f.name != name) continue;
    if (f.datatype == pcl::PCLPointField::FLOAT32) {
      *is_double = false;
    } else if (f.datatype == pcl::PCLPointField::FLOAT64) {
      *is_double = true;
    } else {
      return false;
    }
    *offset = f.offset;
    return true;
  }
  return false;
}

double ReadAt(const std::uint8_t* p, bool is_double) {
  if (is_double) {
    double d;
    std::memcpy(&d, p, sizeof(d));
    return d;
  }
  float f;
  std::memcpy(&f, p, sizeof(f));
  return f;
}

}  // namespace

absl::StatusOr<std::vector<Point3d>> LoadPclPoints(const std::string& path, PointCloudFormat format,
                                                   std::int64_t max_points) {
  const char* kind = format == PointCloudFormat::kPcd ? "PCD" : "PLY";
  pcl::PCLPointCloud2 cloud;
  try {
    int rc = 0;
    if (format == PointCloudFormat::kPcd) {
      pcl::PCDReader reader;
      pcl::PCLPointCloud2 header;
      Eigen::Vector4f origin;
      Eigen::Quaternionf orientation;
      int version = 0, data_type = 0;
      unsigned int data_idx = 0;
      if (reader.readHeader(path, header, origin, orientation, version, data_type, data_idx) < 0)
        return absl::InvalidArgumentError(absl::StrCat(path, ": not a readable PCD file"));
      // PCL 1.13 crashes reading a header-only or field-less file: reject those first.
      if (header.fields.empty() || static_cast<std::int64_t>(header.width) * header.height == 0)
        return absl::InvalidArgumentError(absl::StrCat(path, ": PCD file has no points"));
      if (static_cast<std::int64_t>(header.width) * header.height > max_points) {
        return absl::ResourceExhaustedError(
            absl::StrCat(path, ": ", static_cast<std::int64_t>(header.width) * header.height,
                         " points exceed max_points ", max_points));
      }
      rc = reader.read(path, cloud);
    } else {
      std::ifstream f(path);
      std::string magic;
      std::getline(f, magic);
      if (magic.rfind("ply", 0) != 0)
        return absl::InvalidArgumentError(absl::StrCat(path, ": not a PLY file"));
      pcl::PLYReader reader;
      rc = reader.read(path, cloud);
    }
    if (rc < 0)
      return absl::InvalidArgumentError(absl::StrCat(path, ": not a readable ", kind, " file"));
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": PCL failed to read ", kind, ": ", e.what()));
  }
  const std::int64_t n = static_cast<std::int64_t>(cloud.width) * cloud.height;
  if (n > max_points)
    return absl::ResourceExhaustedError(absl::StrCat(path, ": ", n, " points exceed max_points"));
  std::uint32_t ox = 0, oy = 0, oz = 0;
  bool dx = false, dy = false, dz = false;
  if (!FindField(cloud, "x", &ox, &dx) || !FindField(cloud, "y", &oy, &dy) ||
      !FindField(cloud, "z", &oz, &dz)) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": ", kind, " file lacks float x/y/z fields"));
  }
  if (cloud.data.size() < static_cast<std::size_t>(n) * cloud.point_step)
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", kind, " data truncated"));
  std::vector<Point3d> points(static_cast<std::size_t>(n));
  const std::uint8_t* base = cloud.data.data();
  for (std::int64_t i = 0; i < n; ++i) {
    const std::uint8_t* p = base + static_cast<std::size_t>(i) * cloud.point_step;
    points[i] = {ReadAt(p + ox, dx), ReadAt(p + oy, dy), ReadAt(p + oz, dz)};
  }
  return points;
}

}  // namespace digmap::io::internal
