// GeoTIFF writer for the io tests.
#include "tests/core/io/test_rasters.h"

#include <fstream>
#include <iterator>
#include <stdexcept>

#include "cpl_conv.h"
#include "cpl_string.h"
#include "cpl_vsi.h"
#include "ogr_srs_api.h"

namespace digmap::io::testing {

SiteGrid TestSite(int rows, int cols, double cell) {
  SiteGrid g;
  g.crs = "EPSG:6677";
  g.origin_x = 381000.0;
  g.origin_y = 3951000.0;
  g.cell_size = cell;
  g.rows = rows;
  g.cols = cols;
  return g;
}

TiffSpec OnGrid(const SiteGrid& site, double fill) {
  TiffSpec s;
  s.rows = site.rows;
  s.cols = site.cols;
  s.bands = {std::vector<double>(static_cast<std::size_t>(site.num_cells()), fill)};
  s.geotransform = site.GeoTransform();
  s.srs = site.crs;
  return s;
}

void WriteTiff(const std::string& path, const TiffSpec& spec) {
  GDALAllRegister();
  CPLStringList co;
  for (const auto& o : spec.creation_options) co.AddString(o.c_str());
  GDALDatasetH ds = GDALCreate(GDALGetDriverByName("GTiff"), path.c_str(), spec.cols, spec.rows,
                               static_cast<int>(spec.bands.size()), spec.type, co.List());
  if (ds == nullptr) throw std::runtime_error("GDALCreate failed: " + path);
  if (spec.geotransform) {
    std::array<double, 6> gt = *spec.geotransform;
    GDALSetGeoTransform(ds, gt.data());
  }
  if (!spec.srs.empty()) {
    OGRSpatialReferenceH s = OSRNewSpatialReference(nullptr);
    if (OSRSetFromUserInput(s, spec.srs.c_str()) != OGRERR_NONE)
      throw std::runtime_error("bad srs " + spec.srs);
    GDALSetSpatialRef(ds, s);
    OSRDestroySpatialReference(s);
  }
  for (std::size_t b = 0; b < spec.bands.size(); ++b) {
    GDALRasterBandH band = GDALGetRasterBand(ds, static_cast<int>(b) + 1);
    if (spec.nodata) GDALSetRasterNoDataValue(band, *spec.nodata);
    if (!spec.unit.empty()) GDALSetRasterUnitType(band, spec.unit.c_str());
    if (spec.scale_offset) {
      GDALSetRasterScale(band, spec.scale_offset->first);
      GDALSetRasterOffset(band, spec.scale_offset->second);
    }
    if (b < spec.interp.size()) GDALSetRasterColorInterpretation(band, spec.interp[b]);
    if (b == 0 && !spec.palette.empty()) {
      GDALColorTableH t = GDALCreateColorTable(GPI_RGB);
      for (std::size_t i = 0; i < spec.palette.size(); ++i) {
        const GDALColorEntry e{spec.palette[i][0], spec.palette[i][1], spec.palette[i][2],
                               spec.palette[i][3]};
        GDALSetColorEntry(t, static_cast<int>(i), &e);
      }
      GDALSetRasterColorTable(band, t);
      GDALDestroyColorTable(t);
    }
    if (!spec.bands[b].empty() && GDALRasterIO(band, GF_Write, 0, 0, spec.cols, spec.rows,
                                               const_cast<double*>(spec.bands[b].data()), spec.cols,
                                               spec.rows, GDT_Float64, 0, 0) != CE_None)
      throw std::runtime_error("GDALRasterIO failed");
  }
  GDALClose(ds);
}

std::vector<std::uint8_t> TiffBytes(const TiffSpec& spec) {
  static int counter = 0;
  const std::string name = "/vsimem/io_test_" + std::to_string(counter++) + ".tif";
  WriteTiff(name, spec);
  vsi_l_offset size = 0;
  GByte* data = VSIGetMemFileBuffer(name.c_str(), &size, FALSE);
  std::vector<std::uint8_t> out(data, data + size);
  VSIUnlink(name.c_str());
  return out;
}

std::vector<std::uint8_t> FileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), {});
}

}  // namespace digmap::io::testing
