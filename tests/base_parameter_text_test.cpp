// The parameter grammar shared by the CLI and the service: a number is the whole text as one finite
// decimal; a direction is an axis letter or three such numbers, normalised; everything else refused.
#include <gtest/gtest.h>

#include "medmesh/parameter_text.hpp"

namespace medmesh {
namespace {

TEST(NumberText, WholeFiniteDecimalsOnly) {
  EXPECT_EQ(*parse_number("0.5"), 0.5);
  EXPECT_EQ(*parse_number("-12"), -12.0);
  EXPECT_EQ(*parse_number("2.5e-3"), 0.0025);
  for (const char* text : {"", " 1", "1 ", "+1", "1x", "0x10", "1,5", "nan", "inf", "-inf", "1e999", "."})
    EXPECT_FALSE(parse_number(text)) << "'" << text << "'";
}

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
