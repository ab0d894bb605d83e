// The direction grammar shared by the CLI and the service: axis letters, three finite numbers
// normalised, everything else refused.
#include <gtest/gtest.h>

#include "medmesh/direction_text.hpp"

namespace medmesh {
namespace {

TEST(DirectionText, AxesAndTripletsAreUnitVectors) {
  EXPECT_EQ(*parse_direction("x"), Vec3::UnitX());
  EXPECT_EQ(*parse_direction("y"), Vec3::UnitY());
  EXPECT_EQ(*parse_direction("z"), Vec3::UnitZ());
  EXPECT_TRUE(parse_direction("0,0,2")->isApprox(Vec3::UnitZ()));
  EXPECT_TRUE(parse_direction("-3,4,0")->isApprox(Vec3(-0.6, 0.8, 0.0)));
  EXPECT_TRUE(parse_direction("1e-3,0,0")->isApprox(Vec3::UnitX()));
}

TEST(DirectionText, EverythingElseIsRefused) {
  for (const char* text : {"", "X", "xy", "1,2", "1,2,3,4", "1,,2", "0,0,0", "nan,0,1", "inf,0,0", "1, 2, 3", "1,2,3 ",
                           "a,b,c", "1e999,0,0"})
    EXPECT_FALSE(parse_direction(text)) << "'" << text << "'";
}

}  // namespace
}  // namespace medmesh
