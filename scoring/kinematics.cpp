// Tool-tip kinematics: the zero-phase low-pass, speed, movements and the log dimensionless jerk.
#include <algorithm>
#include <cmath>

#include "scoring/metrics.hpp"

namespace scoring {

std::vector<double> lowpass_zero_phase(const std::vector<double>& x, double dt, double fc) {
  if (x.empty()) return {};
  // 2nd-order Butterworth, bilinear transform with the cutoff pre-warped.
  const double K = std::tan(M_PI * fc * dt), r2 = std::sqrt(2.0);
  const double nrm = 1 / (1 + r2 * K + K * K);
  const double b0 = K * K * nrm, b1 = 2 * b0, b2 = b0;
  const double a1 = 2 * (K * K - 1) * nrm, a2 = (1 - r2 * K + K * K) * nrm;
  auto pass = [&](std::vector<double>& v) {
    double x1 = v[0], x2 = v[0], y1 = v[0], y2 = v[0];  // at rest on the first sample
    for (double& s : v) {
      const double y = b0 * s + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
      x2 = x1;
      x1 = s;
      y2 = y1;
      y1 = y;
      s = y;
    }
  };
  std::vector<double> y = x;
  pass(y);
  std::reverse(y.begin(), y.end());
  pass(y);
  std::reverse(y.begin(), y.end());
  return y;
}

namespace {
std::vector<double> speeds(const std::vector<sim::Vec3>& p, double dt) {
  const size_t n = p.size();
  std::vector<double> v(n, 0.0);
  if (n < 2) return v;
  for (size_t k = 0; k < n; ++k) {
    const size_t a = k == 0 ? 0 : k - 1, b = k + 1 == n ? k : k + 1;
    v[k] = sim::norm(p[b] - p[a]) / (static_cast<double>(b - a) * dt);
  }
  return v;
}
}  // namespace

Kinematics kinematics(const ToolTrack& t, double dt, const ScoringConfig& cfg) {
  Kinematics k;
  const size_t n = t.tip_mm.size();
  std::vector<double> c[3];
  for (int d = 0; d < 3; ++d) c[d].resize(n);
  for (size_t i = 0; i < n; ++i) {
    c[0][i] = t.tip_mm[i].x;
    c[1][i] = t.tip_mm[i].y;
    c[2][i] = t.tip_mm[i].z;
  }
  for (int d = 0; d < 3; ++d) c[d] = lowpass_zero_phase(c[d], dt, cfg.lowpass_cutoff_hz);
  k.pos_mm.resize(n);
  for (size_t i = 0; i < n; ++i) k.pos_mm[i] = {c[0][i], c[1][i], c[2][i]};
  k.speed_mm_s = speeds(k.pos_mm, dt);
  for (size_t i = 0; i < n; ++i)
    if (sim::norm(t.tip_mm[i] - t.tip_mm[0]) > cfg.motion_start_mm) {
      k.first_motion = static_cast<int64_t>(i);
      break;
    }
  return k;
}

std::vector<std::pair<int64_t, int64_t>> movements(const std::vector<double>& speed, double dt, double threshold,
                                                   double min_s, int64_t from, int64_t to) {
  std::vector<std::pair<int64_t, int64_t>> out;
  from = std::max<int64_t>(from, 0);
  to = std::min<int64_t>(to, static_cast<int64_t>(speed.size()) - 1);
  int64_t a = -1;
  for (int64_t k = from; k <= to + 1; ++k) {
    const bool on = k <= to && speed[k] > threshold;
    if (on && a < 0) a = k;
    if (!on && a >= 0) {
      if (static_cast<double>(k - 1 - a) * dt >= min_s) out.push_back({a, k - 1});
      a = -1;
    }
  }
  return out;
}

double ldlj(const std::vector<sim::Vec3>& p, double dt, int64_t a, int64_t b) {
  const int64_t n = static_cast<int64_t>(p.size());
  if (b <= a || n < 5) return NAN;
  double vpeak = 0, integral = 0;
  for (int64_t k = a; k <= b; ++k) {
    const int64_t k0 = std::clamp<int64_t>(k, 1, n - 2);
    vpeak = std::max(vpeak, sim::norm(p[k0 + 1] - p[k0 - 1]) / (2 * dt));
    const int64_t j = std::clamp<int64_t>(k, 2, n - 3);
    // Third derivative of position (= second derivative of velocity), central, O(dt^2).
    const sim::Vec3 jerk = (p[j + 2] - p[j + 1] * 2.0 + p[j - 1] * 2.0 - p[j - 2]) / (2 * dt * dt * dt);
    integral += sim::dot(jerk, jerk) * dt;
  }
  const double T = static_cast<double>(b - a) * dt;
  if (!(vpeak > 0) || !(integral > 0)) return NAN;
  return -std::log(T * T * T / (vpeak * vpeak) * integral);
}

}  // namespace scoring
