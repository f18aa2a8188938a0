// Point-cloud readers: digmap's PCD / PLY / LAS parsers onto a site vs PCL's loaders, and the
// cost of refusing a header that lies about its point count.
#include <benchmark/benchmark.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "core/io/point_cloud.h"

namespace {

constexpr int kPoints = 1'000'000;

digmap::SiteGrid Site() {
  digmap::SiteGrid g;
  g.crs = "EPSG:6677";
  g.cell_size = 0.25;
  g.rows = g.cols = 400;  // 100 m
  return g;
}

const std::string& Dir() {
  static const std::string* dir = [] {
    auto* d = new std::string(std::filesystem::temp_directory_path() / "digmap_io_bench");
    std::filesystem::create_directories(*d);
    pcl::PointCloud<pcl::PointXYZ> cloud;
    std::mt19937 rng(1);
    std::uniform_real_distribution<float> u(0.0f, 100.0f);
    for (int i = 0; i < kPoints; ++i) cloud.push_back({u(rng), u(rng), u(rng) / 20});
    pcl::io::savePCDFileBinary(*d + "/b.pcd", cloud);
    pcl::io::savePCDFileBinaryCompressed(*d + "/c.pcd", cloud);
    pcl::io::savePCDFileASCII(*d + "/a.pcd", cloud);
    pcl::io::savePLYFileBinary(*d + "/b.ply", cloud);
    return d;
  }();
  return *dir;
}

std::vector<std::uint8_t> Bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), {});
}

void Ours(benchmark::State& state, const char* file, digmap::io::PointCloudFormat format) {
  const auto bytes = Bytes(Dir() + "/" + file);
  for (auto _ : state) {
    auto r = digmap::io::ReadPointCloudFromBuffer(bytes, format, Site());
    if (!r.ok()) state.SkipWithError(std::string(r.status().message()).c_str());
    benchmark::DoNotOptimize(r);
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
}

void Pcl(benchmark::State& state, const char* file, bool pcd) {
  const std::string path = Dir() + "/" + file;
  for (auto _ : state) {
    pcl::PointCloud<pcl::PointXYZ> cloud;
    const int rc = pcd ? pcl::io::loadPCDFile(path, cloud) : pcl::io::loadPLYFile(path, cloud);
    if (rc != 0) state.SkipWithError("PCL failed");
    benchmark::DoNotOptimize(cloud);
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
}

using F = digmap::io::PointCloudFormat;
BENCHMARK_CAPTURE(Ours, pcd_binary, "b.pcd", F::kPcd)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(Ours, pcd_compressed, "c.pcd", F::kPcd)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(Ours, pcd_ascii, "a.pcd", F::kPcd)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(Ours, ply_binary, "b.ply", F::kPly)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(Pcl, pcd_binary_load_only, "b.pcd", true)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(Pcl, pcd_compressed_load_only, "c.pcd", true)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(Pcl, pcd_ascii_load_only, "a.pcd", true)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(Pcl, ply_binary_load_only, "b.ply", false)->Unit(benchmark::kMillisecond);

// The 166-byte PCD header claiming 1e8 points: refused from the header.
void LyingHeader(benchmark::State& state) {
  const std::string pcd =
      "# digmap!\n# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\n"
      "SIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 100000000\nHEIGHT 1\nPOINTS 100000000\n"
      "DATA binary\n";
  const std::vector<std::uint8_t> bytes(pcd.begin(), pcd.end());
  digmap::SiteGrid small = Site();
  small.rows = small.cols = 8;
  for (auto _ : state) {
    auto r = digmap::io::ReadPointCloudFromBuffer(bytes, F::kPcd, small);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(LyingHeader)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
