// Tests for the object class names.
#include "core/common/object_class.h"

#include <set>
#include <string>

#include <gtest/gtest.h>

namespace digmap {
namespace {

TEST(ObjectClassTest, NamesRoundTrip) {
  std::set<std::string_view> seen;
  for (ObjectClass c : kAllObjectClasses) {
    const std::string_view name = ObjectClassName(c);
    EXPECT_TRUE(seen.insert(name).second) << "duplicate name " << name;
    auto back = ObjectClassFromName(name);
    ASSERT_TRUE(back.has_value()) << name;
    EXPECT_EQ(*back, c);
    EXPECT_EQ(ObjectClassFromInt(ToIndex(c)), c);
  }
  EXPECT_EQ(seen.size(), static_cast<std::size_t>(kNumObjectClasses));
}

TEST(ObjectClassTest, StableNamesAndValues) {
  // These are stored and sent over the wire: changing them breaks old data.
  EXPECT_EQ(ObjectClassName(ObjectClass::kSediment), "sediment");
  EXPECT_EQ(ObjectClassName(ObjectClass::kDumpTruck), "dump_truck");
  EXPECT_EQ(ObjectClassName(ObjectClass::kConstructionMaterial), "construction_material");
  EXPECT_EQ(ToIndex(ObjectClass::kNoise), 6);
}

TEST(ObjectClassTest, RejectsUnknown) {
  EXPECT_FALSE(ObjectClassFromName("Dump_Truck").has_value());
  EXPECT_FALSE(ObjectClassFromName("").has_value());
  EXPECT_FALSE(ObjectClassFromInt(-1).has_value());
  EXPECT_FALSE(ObjectClassFromInt(7).has_value());
}

}  // namespace
}  // namespace digmap
