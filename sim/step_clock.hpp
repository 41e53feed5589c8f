// sim::StepClock: the one place where simulated time is converted. The simulator counts integer
// steps; State::step = k means k steps of dt have been taken (time k * dt).
//
// The rounding rule for every time given in seconds (--seconds, --time, --from, --to, frame
// times, every-N-seconds intervals): the step nearest to t / dt, halves rounded up (t >= 0), with
// t / dt computed in double: step_at(t) = llround(t / dt). A time between two steps therefore
// names the nearer one; 0.0015 s at dt = 1 ms names step 2. Times are checked finite and in range
// (cli/time_option.hpp, kMaxTimeS) before they reach the clock.
//
// Device time: step k's input window is (window_end_us(k - 1), window_end_us(k)] in device
// microseconds (sim::step_end_time_us; schemas/session.sql meta.dt_us).
#pragma once
#include <cmath>
#include <cstdint>

#include "sim/world.hpp"

namespace sim {

class StepClock {
 public:
  explicit StepClock(double dt) : dt_(dt) {}
  double dt() const { return dt_; }
  // The step (State::step) nearest to time t_s >= 0 (the rule above).
  int64_t step_at(double t_s) const { return static_cast<int64_t>(std::llround(t_s / dt_)); }
  // The number of steps in a duration, by the same rule, at least `min_steps`.
  int64_t steps_in(double seconds, int64_t min_steps = 0) const {
    const int64_t n = step_at(seconds);
    return n < min_steps ? min_steps : n;
  }
  // Time in seconds at State::step == step.
  double seconds(int64_t step) const { return static_cast<double>(step) * dt_; }
  // Device time (us) at the end of step k's input window.
  int64_t window_end_us(int64_t k) const { return step_end_time_us(dt_, k); }

 private:
  double dt_;
};

}  // namespace sim
