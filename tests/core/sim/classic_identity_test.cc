// The classic site (every family 0, layouts 0 and 1) stays byte-identical: hashes of whole
// days (DEM layers, labels, ground, objects, orthophoto) recorded before the simulator was
// split into layout / terrain / objects / sensor and grew its families.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <string>

#include "core/sim/site_simulator.h"

namespace digmap::sim {
namespace {

// FNV-1a over bytes.
class Hasher {
 public:
  void Bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h_ = (h_ ^ b[i]) * 1099511628211ull;
  }
  template <typename T>
  void Pod(const T& v) {
    Bytes(&v, sizeof(v));
  }
  void Str(const std::string& s) {
    Pod(s.size());
    Bytes(s.data(), s.size());
  }
  void Floats(const std::vector<float>& v) {
    Pod(v.size());
    Bytes(v.data(), v.size() * sizeof(float));
  }
  [[nodiscard]] std::uint64_t value() const { return h_; }

 private:
  std::uint64_t h_ = 14695981039346656037ull;
};

std::uint64_t HashDay(const DayFlight& f) {
  Hasher h;
  h.Str(f.date);
  for (const std::string& name : f.dem.LayerNames()) {
    h.Str(name);
    h.Floats(f.dem.at(name).values());
  }
  h.Floats(f.truth.labels.values());
  h.Floats(f.truth.ground.values());
  for (const TruthObject& o : f.truth.objects) {
    h.Pod(o.id);
    h.Pod(static_cast<int>(o.object_class));
    h.Str(o.kind);
    h.Pod(o.box.center.x);
    h.Pod(o.box.center.y);
    h.Pod(o.box.length);
    h.Pod(o.box.width);
    h.Pod(o.box.yaw);
    h.Pod(o.height);
    h.Pod(o.in_usual_area);
    for (const CellIndex& c : o.cells) h.Pod(c);
    for (const WorldPoint& p : o.footprint) h.Pod(p);
  }
  if (f.ortho.has_value()) {
    h.Bytes(f.ortho->rgb.data(), f.ortho->rgb.size());
    h.Bytes(f.ortho->surface.data(), f.ortho->surface.size());
  }
  return h.value();
}

std::uint64_t HashSite(const SiteTruth& s) {
  Hasher h;
  h.Floats(s.true_terrain.values());
  for (const UsualArea& a : s.areas) {
    h.Pod(static_cast<int>(a.object_class));
    for (const WorldPoint& p : a.polygon) h.Pod(p);
    h.Pod(a.first_day);
    h.Pod(a.last_day);
  }
  for (const Landmark& l : s.landmarks) {
    h.Str(l.category);
    h.Pod(l.position);
  }
  for (const auto& road : s.roads)
    for (const WorldPoint& p : road) h.Pod(p);
  for (const std::string& d : s.dates) h.Str(d);
  h.Pod(s.entrance.position);
  h.Pod(s.entrance.yaw);
  h.Pod(s.change_day);
  return h.value();
}

struct Case {
  const char* name;
  SimConfig config;
  std::uint64_t site_hash;
  std::vector<std::uint64_t> day_hashes;
};

SimConfig With(SimConfig c, int layout, bool three_band, bool ortho, std::uint64_t seed) {
  c.layout = layout;
  c.three_band = three_band;
  c.with_ortho = ortho;
  c.seed = seed;
  return c;
}

TEST(ClassicIdentityTest, DaysMatchTheRecordedHashes) {
  const Case cases[] = {
      {"tiny",
       With(SimConfig::Tiny(), 0, true, true, 1),
       0x9cde2d238da6d896ull,
       {0xa6db29f997dc8cfbull, 0x6a63d3df5ba7837eull}},
      {"tiny_one_band_layout1",
       With(SimConfig::Tiny(), 1, false, false, 3),
       0xd6e9a49c5dab2fd1ull,
       {0xb9d8192e4135b95dull, 0x3f5d1f906e3d466eull}},
      {"default",
       With(SimConfig::Default(), 0, true, false, 1),
       0xa906fee0e181cc54ull,
       {0x9cf00632736029c0ull, 0x6552571810a3a429ull, 0x282a7318d91336c2ull, 0x39024761d572e25eull,
        0xab73284c1388a868ull, 0x2ec65f67629f01c0ull}},
      {"default_layout1_ortho",
       With(SimConfig::Default(), 1, true, true, 7),
       0x553d41b6cf4925f3ull,
       {0x9713c53c72c905aaull, 0x441afdaea3aedd87ull}},
  };
  for (const Case& k : cases) {
    auto sim = SiteSimulator::Create(k.config);
    ASSERT_TRUE(sim.ok()) << sim.status();
    const std::uint64_t site = HashSite(sim->site());
    EXPECT_EQ(site, k.site_hash) << k.name << std::hex << " got 0x" << site;
    for (std::size_t d = 0; d < k.day_hashes.size(); ++d) {
      auto f = sim->Day(static_cast<int>(d));
      ASSERT_TRUE(f.ok());
      const std::uint64_t h = HashDay(*f);
      EXPECT_EQ(h, k.day_hashes[d]) << k.name << " day " << d << std::hex << " got 0x" << h;
    }
  }
}

}  // namespace
}  // namespace digmap::sim
