#include "haptic_ctrl/contact_config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "core/check.h"

namespace tp::haptic {
namespace {

using ::testing::HasSubstr;

std::string ConfigText(const std::string& high, const std::string& rot, const std::string& extra) {
  return "levels:\n  low: {stiffness: 500, damping: 2}\n  medium: {stiffness: 1000, damping: 5}\n" +
         high + "laptop_size: [0.3, 0.22, 0.025]\nstation_from_task: " + rot +
         "\nslot_in_task: {min: [0, 0, 0], max: [1, 1, 1]}\n" + extra;
}

std::string ErrorOf(const std::string& text) {
  try {
    ParseContactConfig(text, "c.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(ContactConfigTest, BadConfigsNameTheField) {
  const std::string high = "  high: {stiffness: 2500, damping: 8}\n",
                    rot = "[0, -1, 0, 1, 0, 0, 0, 0, 1]";
  EXPECT_EQ(ErrorOf(ConfigText(high, rot, "")), "no error");
  EXPECT_THAT(ErrorOf(ConfigText("  high: {stiffness: -25, damping: 8}\n", rot, "")),
              HasSubstr("c.yaml: stiffness level 3 = -25 must be >= 0"));
  EXPECT_THAT(ErrorOf(ConfigText("", rot, "")), HasSubstr("high"));
  EXPECT_THAT(ErrorOf(ConfigText(high, "[0, -2, 0, 1, 0, 0, 0, 0, 1]", "")),
              HasSubstr("station_from_task is not a rotation"));
  EXPECT_THAT(ErrorOf(ConfigText(high, rot, "max_substep: 0.02\n")),
              HasSubstr("max_substep = 0.02"));
  EXPECT_THAT(ErrorOf(ConfigText(high, rot,
                                 "table:\n  free_space: [\"0\",\"0\",\"0\",\"0\",\"0\",\"0\"]\n")),
              HasSubstr("top_bottom"));
  EXPECT_THAT(ErrorOf(ConfigText(high, rot,
                                 "table:\n  free_space: [\"0\",\"0\",\"0\",\"0\",\"0\",\"X\"]\n")),
              HasSubstr("gain level 'X'"));
  EXPECT_THAT(ErrorOf(ConfigText(high, rot, "swap_fade_time: -0.1\n")),
              HasSubstr("c.yaml: swap_fade_time must be in [0, 10] s, got -0.1"));
  EXPECT_THAT(ErrorOf(ConfigText(high, rot, "swap_fade_min_force: -1\n")),
              HasSubstr("c.yaml: swap_fade_min_force must be >= 0, got -1"));
  EXPECT_THAT(ErrorOf(ConfigText(high, rot, "max_hit_triangles: 65\n")),
              HasSubstr("c.yaml: max_hit_triangles must be in [1, 64], got 65"));
}

}  // namespace
}  // namespace tp::haptic
