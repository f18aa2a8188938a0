// digmap's own PCD / PLY readers against files PCL writes (and PCL's own reading of them).
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "core/io/point_cloud.h"
#include "gtest/gtest.h"

namespace digmap::io {
namespace {

namespace fs = std::filesystem;

template <typename PointT>
pcl::PointCloud<PointT> RandomCloud(int n) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 50.0f);
  pcl::PointCloud<PointT> cloud;
  for (int i = 0; i < n; ++i) {
    PointT p;
    p.x = u(rng);
    p.y = u(rng);
    p.z = u(rng) / 10;
    cloud.push_back(p);
  }
  cloud.points[3].z = std::numeric_limits<float>::quiet_NaN();
  return cloud;
}

template <typename PointT>
void ExpectSame(const std::string& path, PointCloudFormat format,
                const pcl::PointCloud<PointT>& written) {
  auto mine = LoadPointCloud(path, format);
  ASSERT_TRUE(mine.ok()) << mine.status();
  pcl::PointCloud<PointT> theirs;
  const int rc = format == PointCloudFormat::kPcd ? pcl::io::loadPCDFile(path, theirs)
                                                  : pcl::io::loadPLYFile(path, theirs);
  ASSERT_EQ(rc, 0);
  ASSERT_EQ(mine->size(), written.size());
  ASSERT_EQ(theirs.size(), written.size());
  for (std::size_t i = 0; i < written.size(); ++i) {
    const Point3d& m = (*mine)[i];
    const PointT& t = theirs[i];
    for (auto [a, b] : {std::pair{m.x, t.x}, std::pair{m.y, t.y}, std::pair{m.z, t.z}}) {
      if (std::isnan(b)) {
        ASSERT_TRUE(std::isnan(a)) << path << " point " << i;
      } else {
        ASSERT_EQ(static_cast<float>(a), b) << path << " point " << i;
      }
    }
  }
}

class PointCloudPclTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("digmap_pcl_cmp_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& n) const { return (dir_ / n).string(); }
  fs::path dir_;
};

TEST_F(PointCloudPclTest, PcdAsciiBinaryAndCompressedMatchPcl) {
  const auto xyz = RandomCloud<pcl::PointXYZ>(1000);
  ASSERT_EQ(pcl::io::savePCDFileASCII(Path("a.pcd"), xyz), 0);
  ASSERT_EQ(pcl::io::savePCDFileBinary(Path("b.pcd"), xyz), 0);
  ASSERT_EQ(pcl::io::savePCDFileBinaryCompressed(Path("c.pcd"), xyz), 0);
  for (const char* n : {"a.pcd", "b.pcd", "c.pcd"})
    ExpectSame(Path(n), PointCloudFormat::kPcd, xyz);
  // More fields around x/y/z (colour packed in a float, normals, curvature).
  const auto rich = RandomCloud<pcl::PointXYZRGBNormal>(777);
  ASSERT_EQ(pcl::io::savePCDFileASCII(Path("ra.pcd"), rich), 0);
  ASSERT_EQ(pcl::io::savePCDFileBinary(Path("rb.pcd"), rich), 0);
  ASSERT_EQ(pcl::io::savePCDFileBinaryCompressed(Path("rc.pcd"), rich), 0);
  for (const char* n : {"ra.pcd", "rb.pcd", "rc.pcd"})
    ExpectSame(Path(n), PointCloudFormat::kPcd, rich);
}

TEST_F(PointCloudPclTest, PlyAsciiAndBinaryMatchPcl) {
  const auto xyz = RandomCloud<pcl::PointXYZ>(500);
  ASSERT_EQ(pcl::io::savePLYFileASCII(Path("a.ply"), xyz), 0);
  ASSERT_EQ(pcl::io::savePLYFileBinary(Path("b.ply"), xyz), 0);
  for (const char* n : {"a.ply", "b.ply"}) ExpectSame(Path(n), PointCloudFormat::kPly, xyz);
  const auto rich = RandomCloud<pcl::PointXYZRGBNormal>(300);
  ASSERT_EQ(pcl::io::savePLYFileASCII(Path("ra.ply"), rich), 0);
  ASSERT_EQ(pcl::io::savePLYFileBinary(Path("rb.ply"), rich), 0);
  for (const char* n : {"ra.ply", "rb.ply"}) ExpectSame(Path(n), PointCloudFormat::kPly, rich);
}

}  // namespace
}  // namespace digmap::io
