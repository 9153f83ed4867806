#include <gtest/gtest.h>
#include "granular_langevin/core/run.hpp"
TEST(EngineSmoke, Runs) {
  auto s = granular_langevin::core::load_scene_file("config/scenes/thermal_1d_equilibrium.yaml");
  s.duration = 100;
  auto r = granular_langevin::core::run_scene(s);
  EXPECT_GT(r.events, 0);
}
