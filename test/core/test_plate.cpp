#include <gtest/gtest.h>
#include "granular_langevin/core/plate.hpp"
TEST(PlateSmoke, FallsOntoPlate) {
  granular_langevin::core::Plate p(1.0, 1.0, 1.0, 1.0);
  EXPECT_GT(p.time_of_impact(5.0, 0.0, 0.0), 0.0);
}
