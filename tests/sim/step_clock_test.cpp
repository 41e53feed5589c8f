// sim::StepClock: the one rounding rule from seconds to steps, and the device-time windows.
#include <gtest/gtest.h>

#include "sim/step_clock.hpp"

namespace {

TEST(StepClock, NearestStepHalvesUp) {
  const sim::StepClock c(1e-3);
  EXPECT_EQ(c.step_at(0), 0);
  EXPECT_EQ(c.step_at(1.0), 1000);
  EXPECT_EQ(c.step_at(0.0014), 1);
  EXPECT_EQ(c.step_at(0.0015), 2);  // half: up
  EXPECT_EQ(c.step_at(0.0016), 2);
  EXPECT_EQ(c.step_at(47.999), 47999);  // 47.999 / 0.001 = 47998.99999999999: nearest, not truncated
  EXPECT_EQ(c.steps_in(0.0001, 1), 1);  // at least one step
  EXPECT_EQ(c.steps_in(1.0 / 30), 33);
  EXPECT_DOUBLE_EQ(c.seconds(1500), 1.5);
  // Step k's input window ends at (k + 1) * dt_us.
  EXPECT_EQ(c.window_end_us(0), 1000);
  EXPECT_EQ(c.window_end_us(41), 42000);
  const sim::StepClock odd(1.0 / 3000);  // dt_us = 333.33...: floor((k + 1) * dt_us)
  EXPECT_EQ(odd.window_end_us(0), 333);
  EXPECT_EQ(odd.window_end_us(2), 1000);
  EXPECT_EQ(odd.step_at(1.0), 3000);
}

}  // namespace
