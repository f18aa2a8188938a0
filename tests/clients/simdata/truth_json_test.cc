// Ground-truth JSON and drive CSV text.
#include "clients/simdata/truth_json.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>

namespace digmap::exporting {
namespace {

int Count(const std::string& s, const std::string& what) {
  int n = 0;
  for (std::size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

const sim::SiteSimulator& Tiny() {
  static const sim::SiteSimulator* s =
      new sim::SiteSimulator(*sim::SiteSimulator::Create(sim::SimConfig::Tiny()));
  return *s;
}

TEST(TruthJsonTest, SiteJsonHasGridAreasAndLandmarks) {
  const std::string s = SiteJson(Tiny().config(), Tiny().site());
  EXPECT_NE(s.find("\"crs\": \"EPSG:6691\""), std::string::npos);
  EXPECT_NE(s.find("\"rows\": 160"), std::string::npos);
  EXPECT_NE(s.find("\"change_day\": 0"), std::string::npos);
  EXPECT_EQ(Count(s, "\"polygon\""), static_cast<int>(Tiny().site().areas.size()));
  EXPECT_EQ(Count(s, "\"category\""), static_cast<int>(Tiny().site().landmarks.size()));
  EXPECT_NE(s.find("\"dump_truck\": [2.70, 3.50]"), std::string::npos);
  EXPECT_EQ(std::count(s.begin(), s.end(), '{'), std::count(s.begin(), s.end(), '}'));
  EXPECT_EQ(std::count(s.begin(), s.end(), '['), std::count(s.begin(), s.end(), ']'));
}

TEST(TruthJsonTest, DayJsonRunsCoverAllCells) {
  const sim::DayFlight f = *Tiny().Day(0);
  const std::string s = DayTruthJson(f.truth, f.date);
  EXPECT_EQ(Count(s, "\"id\":"), static_cast<int>(f.truth.objects.size()));
  EXPECT_NE(s.find("\"date\": \"2026-04-01\""), std::string::npos);
  // Sum of run lengths over all objects == all object cells.
  std::int64_t cells = 0, runs = 0;
  for (const auto& o : f.truth.objects) cells += static_cast<std::int64_t>(o.cells.size());
  for (std::size_t p = s.find("\"cells_rle\": ["); p != std::string::npos;
       p = s.find("\"cells_rle\": [", p + 1)) {
    std::size_t q = p + 14;
    while (s[q] == '[') {
      int r, c0, c1;
      ASSERT_EQ(std::sscanf(s.c_str() + q, "[%d, %d, %d]", &r, &c0, &c1), 3);
      runs += c1 - c0 + 1;
      q = s.find(']', q) + 1;
      if (s[q] == ',') q += 2;
    }
  }
  EXPECT_EQ(runs, cells);
  EXPECT_EQ(std::count(s.begin(), s.end(), '{'), std::count(s.begin(), s.end(), '}'));
}

TEST(TruthJsonTest, DriveCsvOneLinePerStep) {
  const auto steps = Tiny().Drive(2.0, 60.0);
  const std::string s = DriveCsv(steps, Tiny().site().landmarks);
  EXPECT_EQ(Count(s, "\n"), static_cast<int>(steps.size()) + 1);
  EXPECT_EQ(s.rfind("step,x,y,yaw,", 0), 0u);
}

TEST(TruthJsonTest, WriteTextFileFailsOnBadPath) {
  EXPECT_EQ(WriteTextFile("/nonexistent-dir/a.json", "x").code(), absl::StatusCode::kInternal);
  EXPECT_TRUE(WriteTextFile(testing::TempDir() + "/a.json", "{}").ok());
}

}  // namespace
}  // namespace digmap::exporting
