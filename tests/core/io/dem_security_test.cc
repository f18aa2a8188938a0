// Untrusted GeoTIFF uploads: only the GTiff driver, no file or URL reached through the
// content, no sidecars, no server paths in messages, header limits before allocation.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/io/crs.h"
#include "core/io/dem_reader.h"
#include "cpl_conv.h"
#include "gtest/gtest.h"
#include "tests/core/io/test_rasters.h"

namespace digmap::io {
namespace {

namespace fs = std::filesystem;
using testing::FileBytes;
using testing::OnGrid;
using testing::TestSite;
using testing::TiffSpec;
using testing::WriteTiff;

std::vector<std::uint8_t> Bytes(const std::string& s) { return {s.begin(), s.end()}; }

// A TCP socket listening on 127.0.0.1; Connected() tells whether anyone connected.
class Listener {
 public:
  Listener() {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
    EXPECT_EQ(::listen(fd_, 16), 0);
    socklen_t len = sizeof(a);
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
  }
  ~Listener() { ::close(fd_); }
  int port() const { return port_; }
  bool Connected() const {
    pollfd p{fd_, POLLIN, 0};
    return ::poll(&p, 1, 50) > 0;
  }

 private:
  int fd_ = -1;
  int port_ = 0;
};

std::string VrtHeader(int size) {
  return absl::StrCat("<VRTDataset rasterXSize=\"", size, "\" rasterYSize=\"", size,
                      "\"><SRS>EPSG:6677</SRS><GeoTransform>381000, 0.25, 0, ",
                      3951000 + size * 0.25, ", 0, -0.25</GeoTransform>");
}

std::string VrtSource(const std::string& source, int size) {
  return absl::StrCat(VrtHeader(size),
                      "<VRTRasterBand dataType=\"Float32\" band=\"1\"><SimpleSource>"
                      "<SourceFilename relativeToVRT=\"0\">",
                      source,
                      "</SourceFilename><SourceBand>1</SourceBand></SimpleSource>"
                      "</VRTRasterBand></VRTDataset>");
}

class DemSecurityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           absl::StrCat("digmap_dem_security_", ::getpid(), "_",
                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& n) const { return (dir_ / n).string(); }

  // Refused as not a GeoTIFF, as DEM and as orthophoto, with no server path in the message.
  void ExpectRefused(const std::vector<std::uint8_t>& bytes) {
    const SiteGrid site = TestSite(8, 8);
    for (const absl::Status& st : {ReadDemFromBuffer(bytes, site).status(),
                                   ReadOrthophotoFromBuffer(bytes, site).status()}) {
      EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << st;
      const std::string msg(st.message());
      EXPECT_NE(msg.find("not a raster GDAL can read as a GeoTIFF"), std::string::npos) << msg;
      for (const char* leak : {"/vsimem", "/etc", "/tmp", dir_.c_str(), "127.0.0.1"})
        EXPECT_EQ(msg.find(leak), std::string::npos) << leak << " in: " << msg;
    }
  }

  fs::path dir_;
};

TEST_F(DemSecurityTest, VrtOverPasswdIsRefused) {
  const std::string vrt = absl::StrCat(
      VrtHeader(8),
      "<VRTRasterBand dataType=\"Byte\" band=\"1\" subClass=\"VRTRawRasterBand\">"
      "<SourceFilename relativetoVRT=\"0\">/etc/passwd</SourceFilename>"
      "<ImageOffset>0</ImageOffset><PixelOffset>1</PixelOffset><LineOffset>8</LineOffset>"
      "</VRTRasterBand></VRTDataset>");
  ExpectRefused(Bytes(vrt));
}

TEST_F(DemSecurityTest, VrtOverServerLocalGeoTiffIsRefused) {
  const SiteGrid site = TestSite(8, 8);
  const std::string local = Path("server_local.tif");
  WriteTiff(local, OnGrid(site, 42.0));
  ASSERT_TRUE(ReadDem(local, site).ok());  // the file itself is a fine DEM
  ExpectRefused(Bytes(VrtSource(local, 8)));
}

TEST_F(DemSecurityTest, VrtWithVsicurlSourceConnectsNowhere) {
  Listener listener;
  const std::string url = absl::StrCat("/vsicurl/http://127.0.0.1:", listener.port(), "/dem.tif");
  const auto vrt = Bytes(VrtSource(url, 8));
  ExpectRefused(vrt);
  EXPECT_FALSE(listener.Connected()) << "the reader made a connection";
  // Control: GDAL left to pick any driver does fetch the URL, so the listener would see it.
  CPLSetThreadLocalConfigOption("GDAL_HTTP_TIMEOUT", "1");
  CPLSetThreadLocalConfigOption("GDAL_HTTP_CONNECTTIMEOUT", "1");
  const std::string name = Path("control.vrt");
  { std::ofstream(name) << std::string(vrt.begin(), vrt.end()); }
  GDALAllRegister();
  GDALDatasetH ds = GDALOpenEx(name.c_str(), GDAL_OF_RASTER, nullptr, nullptr, nullptr);
  ASSERT_NE(ds, nullptr);
  float v = 0;
  const CPLErr read =
      GDALRasterIO(GDALGetRasterBand(ds, 1), GF_Read, 0, 0, 1, 1, &v, 1, 1, GDT_Float32, 0, 0);
  EXPECT_NE(read, CE_None);  // nobody answers
  GDALClose(ds);
  CPLSetThreadLocalConfigOption("GDAL_HTTP_TIMEOUT", nullptr);
  CPLSetThreadLocalConfigOption("GDAL_HTTP_CONNECTTIMEOUT", nullptr);
  EXPECT_TRUE(listener.Connected()) << "control: GDAL with every driver should have connected";
}

TEST_F(DemSecurityTest, OtherFormatsAreRefused) {
  // A format GDAL reads that is not a GeoTIFF (an ASCII grid) and junk.
  ExpectRefused(
      Bytes("ncols 2\nnrows 2\nxllcorner 381000\nyllcorner 3951000\ncellsize 0.25\n"
            "1 2\n3 4\n"));
  ExpectRefused(Bytes("this is not a tiff"));
}

// A local file's sidecars (.aux.xml with a CRS, .tfw world file) are not read.
TEST_F(DemSecurityTest, SidecarsAreIgnored) {
  const SiteGrid site = TestSite(8, 8);
  TiffSpec spec = OnGrid(site, 5.0);
  spec.srs.clear();
  const std::string nocrs = Path("nocrs.tif");
  WriteTiff(nocrs, spec);
  { std::ofstream(nocrs + ".aux.xml") << "<PAMDataset><SRS>EPSG:6677</SRS></PAMDataset>"; }
  EXPECT_EQ(ReadDem(nocrs, site).status().code(), absl::StatusCode::kFailedPrecondition);
  spec = OnGrid(site, 5.0);
  spec.geotransform.reset();
  const std::string nogt = Path("nogt.tif");
  WriteTiff(nogt, spec);
  { std::ofstream(Path("nogt.tfw")) << "0.25\n0\n0\n-0.25\n381000.125\n3951001.875\n"; }
  auto st = ReadDem(nogt, site);
  EXPECT_EQ(st.status().code(), absl::StatusCode::kFailedPrecondition) << st.status();
  EXPECT_NE(st.status().message().find("not georeferenced"), std::string::npos);
}

// A small file declaring a huge raster is refused from its header, quickly.
TEST_F(DemSecurityTest, DecompressionBombRefusedFromHeader) {
  TiffSpec spec;
  spec.rows = spec.cols = 30000;  // 3.4 GiB of Float32, sparse: no tile written
  spec.bands = {{}};
  spec.geotransform = TestSite(8, 8).GeoTransform();
  spec.srs = "EPSG:6677";
  spec.creation_options = {"SPARSE_OK=TRUE", "TILED=YES", "BLOCKXSIZE=1024", "BLOCKYSIZE=1024",
                           "COMPRESS=DEFLATE"};
  const auto bytes = testing::TiffBytes(spec);
  ASSERT_LT(bytes.size(), 64u << 10);
  const auto t0 = std::chrono::steady_clock::now();
  auto st = ReadDemFromBuffer(bytes, TestSite(8, 8));
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(st.status().code(), absl::StatusCode::kInvalidArgument) << st.status();
  EXPECT_NE(st.status().message().find("decompression bomb"), std::string::npos) << st.status();
  EXPECT_LT(ms, 200.0);
  // One strip decoding to more than the block limit.
  TiffSpec strip = OnGrid(TestSite(600, 600), 1.0);
  strip.creation_options = {"BLOCKYSIZE=600", "COMPRESS=DEFLATE"};
  DemReadOptions small_blocks;
  small_blocks.max_block_bytes = 1 << 20;
  EXPECT_EQ(ReadDemFromBuffer(testing::TiffBytes(strip), TestSite(600, 600), small_blocks)
                .status()
                .code(),
            absl::StatusCode::kResourceExhausted);
}

TEST_F(DemSecurityTest, CancelledReadStops) {
  const SiteGrid site = TestSite(64, 64);
  TiffSpec spec = OnGrid(site, 3.0);
  (*spec.geotransform)[0] += 0.1;  // off the grid: warped
  const auto bytes = testing::TiffBytes(spec);
  CancelToken cancel;
  cancel.Cancel();
  EXPECT_EQ(ReadDemFromBuffer(bytes, site, {}, cancel).status().code(),
            absl::StatusCode::kCancelled);
  EXPECT_EQ(
      ReadDemFromBuffer(testing::TiffBytes(OnGrid(site, 3.0)), site, {}, cancel).status().code(),
      absl::StatusCode::kCancelled);
  EXPECT_TRUE(ReadDemFromBuffer(bytes, site).ok());
}

TEST_F(DemSecurityTest, SiteCrsIsValidated) {
  EXPECT_TRUE(ValidateSiteCrs("EPSG:6677").ok());
  EXPECT_TRUE(ValidateSiteCrs("EPSG:32633").ok());
  for (const char* bad : {"EPSG:99999", "garbage", "", "EPSG:4326", "EPSG:2227", "EPSG:4978"}) {
    const absl::Status st = ValidateSiteCrs(bad);
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_FALSE(st.message().empty());
  }
  EXPECT_NE(ValidateSiteCrs("EPSG:4326").message().find("geographic"), std::string::npos);
  EXPECT_NE(ValidateSiteCrs("EPSG:2227").message().find("metres"), std::string::npos);
  // A path or a URL is not followed.
  Listener listener;
  EXPECT_EQ(ValidateSiteCrs("/etc/passwd").code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ValidateSiteCrs(absl::StrCat("http://127.0.0.1:", listener.port(), "/crs.wkt")).code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(listener.Connected());
  EXPECT_TRUE(ValidateInputCrs("EPSG:4326").ok());
  EXPECT_EQ(ValidateInputCrs("EPSG:99999").code(), absl::StatusCode::kInvalidArgument);
}

TEST(DemCrsSafetyTest, AGlobalCrsUploadDoesNotSendProjIntoUnboundedRecursion) {
  // fuzz_orthophoto's finding (kept in its seed corpus): a 16 x 16 orthophoto in EASE-Grid 2.0
  // Global (EPSG:6933) placed near the site. GDALWarp's own area of interest from its bounds
  // made PROJ 9.1 recurse in Extent::intersection until the stack overflowed (SIGSEGV: the
  // daemon died). The warp now works on the site's area of interest: an answer, no crash.
  std::ifstream f(std::string(DIGMAP_FUZZ_CORPUS) + "/orthophoto/proj_recursion_ease_grid.tif",
                  std::ios::binary);
  ASSERT_TRUE(f.good());
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)),
                                        std::istreambuf_iterator<char>());
  SiteGrid site;
  site.crs = "EPSG:6677";
  site.origin_x = 381000.0;
  site.origin_y = 3951000.0;
  site.cell_size = 0.25;
  site.rows = site.cols = 48;
  DemReadOptions options;
  options.max_source_cells = 1 << 22;
  const auto ortho = ReadOrthophotoFromBuffer(bytes, site, options);
  EXPECT_FALSE(ortho.ok());  // it lies nowhere near the site
  EXPECT_FALSE(ortho.status().message().empty());
  EXPECT_NE(ortho.status().code(), absl::StatusCode::kInternal) << ortho.status();
}

}  // namespace
}  // namespace digmap::io
