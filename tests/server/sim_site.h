// A small simulated site and its first day as GeoTIFF bytes, for the tests that start the
// real daemon (daemon_test, access_matrix_test).
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "core/export/geotiff_writer.h"
#include "core/grid/site_grid.h"
#include "core/sim/site_simulator.h"

namespace digmap::server {

// A simulated site of `size_m` x `size_m` and its first day as GeoTIFF bytes.
struct SimSite {
  SiteGrid grid;
  sim::Pose2D entrance;
  std::string capture_time;
  std::string tiff;
};

inline SimSite MakeSimSite(double size_m) {
  auto cfg = sim::SimConfig::Tiny();
  cfg.width_m = size_m;
  cfg.height_m = size_m;
  cfg.num_days = 1;
  auto s = sim::SiteSimulator::Create(cfg);
  EXPECT_TRUE(s.ok());
  auto day = s->Day(0);
  EXPECT_TRUE(day.ok());
  auto tiff = exporting::EncodeDemGeoTiff(day->dem);
  EXPECT_TRUE(tiff.ok());
  return {s->site().grid, {s->site().entrance.position, s->site().entrance.yaw},
          s->site().dates[0], std::string(tiff->begin(), tiff->end())};
}

}  // namespace digmap::server
