// The seeded error models of scoring/study_error_models.hpp (documented in scoring/study_synth.hpp).
#include "scoring/study_error_models.hpp"

#include <algorithm>
#include <cmath>

#include "sim/detmath.hpp"
#include "sim/rng.hpp"
#include "sim/vec3.hpp"

namespace scoring::synth {
namespace {

// One random stream per error model, so adding draws to one model leaves the others unchanged.
enum Stream : uint64_t { kCompress = 1, kShallow, kRoll, kRegrasp, kOvershoot, kWander, kPause, kTremor };

bool parked(const Track& tr, const Vec3& p) {
  auto same = [](const Vec3& a, const Vec3& b) { return sim::norm(a - b) < 1e-9; };
  return same(p, tr.keys.front().pos) || same(p, tr.keys.back().pos);
}

Vec3 axis_x(const Quat& q) { return sim::rotate(q, Vec3{1, 0, 0}); }

constexpr double kRollMinDeg = 15.0, kRollMaxDeg = 40.0;  // model 3's draw, times the deficit
constexpr double kShallowMaxMm = 6.0, kUnequalMaxMm = 4.0;  // model 2's draws, times the deficit

// 1. Firing soon after lock.
void model_compress(Trajectory& tj, double s, uint64_t seed) {
  sim::CounterRng rng(seed, kCompress);
  int64_t t_lock = -1, t_fire = -1;
  for (const Track& tr : tj.tracks) {
    if (tr.kind != sim::ToolKind::StaplerCartridge) continue;
    for (size_t i = 1; i < tr.keys.size(); ++i)
      if (tr.keys[i].jaw == 0 && tr.keys[i - 1].jaw > 0) { t_lock = tr.keys[i].t_us; break; }
  }
  if (t_lock < 0) return;
  for (const Track& tr : tj.tracks)
    for (const Key& k : tr.keys)
      if ((k.buttons & 1u) && k.t_us > t_lock && (t_fire < 0 || k.t_us < t_fire)) t_fire = k.t_us;
  if (t_fire < 0) return;
  const double factor = 1.0 - s * rng.uniform(0.5, 0.85);
  const int64_t gap = t_fire - t_lock;
  const int64_t new_len = std::max<int64_t>(std::min<int64_t>(gap, 100000), std::llround(static_cast<double>(gap) * factor));
  if (new_len >= gap) return;
  tj.compress(t_lock, t_fire, new_len);
  tj.errors.hold_cut_s = secs(gap - new_len);
  tj.applied.push_back("fire soon after lock: lock-to-fire hold " + fmt(secs(gap)) + " s -> " + fmt(secs(new_len)) + " s");
}

bool is_fork(const Track& tr) { return tr.kind != sim::ToolKind::Forceps; }

// Rotation by `rad` about the unit axis u.
Quat axis_angle(const Vec3& u, double rad) {
  double sn = 0, cs = 1;
  sim::det::sincos(rad * 0.5, &sn, &cs);
  return {cs, sn * u[0], sn * u[1], sn * u[2]};
}

// A limb's axis line at construction (mm): through the mesh origin (the centre of layer 0) along the
// limb's local z axis.
struct AxisLine {
  Vec3 point, dir;
};

AxisLine limb_axis(const sim::LimbSpec& l) {
  return {1000.0 * l.position, sim::normalized(sim::rotate(l.orientation, Vec3{0, 0, 1}))};
}

// The limb a fork goes into: the one its scene entry names, else the one whose axis passes nearest
// its centre at `c` (mm).
int fork_limb(const Track& tr, const sim::Scene& scene, const Vec3& c) {
  for (size_t l = 0; l < scene.limbs.size(); ++l)
    if (!tr.limb.empty() && scene.limbs[l].name == tr.limb) return static_cast<int>(l);
  int best = -1;
  double best_d = 1e300;
  for (size_t l = 0; l < scene.limbs.size(); ++l) {
    const AxisLine a = limb_axis(scene.limbs[l]);
    const Vec3 d = c - a.point;
    const double dist = sim::norm2(d - sim::dot(d, a.dir) * a.dir);
    if (dist < best_d) { best_d = dist; best = static_cast<int>(l); }
  }
  return best;
}

// 2 and 3. Shallow / unequal insertion and the roll off the antimesenteric borders, on each fork's
// deepest keyframes.
void model_insertion(Trajectory& tj, const sim::Scene& scene, double s, uint64_t seed) {
  sim::CounterRng rs(seed, kShallow), rr(seed, kRoll);
  const double roll_p = rr.uniform(), roll_u = rr.uniform(kRollMinDeg, kRollMaxDeg);
  const bool roll_on = roll_p < std::min(1.0, 0.8 * s);
  const double roll_size = roll_on ? s * roll_u : 0.0;
  const double roll_deg = roll_size;  // always down the facing walls (study_synth.hpp, model 3)
  // Shallow: both forks by the same amount; unequal: each fork by its own, at most kUnequalMaxMm * s
  // apart, so up to s = 1.25 the heels stay within the stapler's 5 mm lock tolerance.
  const double shallow = s * rs.uniform(0.0, kShallowMaxMm);
  const std::vector<Track> plan = tj.tracks;  // the partner fork's unmodified keys: the shared direction
  bool rolled = false;
  for (size_t ti = 0; ti < tj.tracks.size(); ++ti) {
    Track& tr = tj.tracks[ti];
    if (!is_fork(tr)) continue;
    int partner = -1;
    for (size_t k = 0; k < plan.size() && partner < 0; ++k)
      if (k != ti && is_fork(plan[k])) partner = static_cast<int>(k);
    double deepest = -1e300;
    size_t deepest_i = 0;
    for (size_t i = 0; i < tr.keys.size(); ++i) {
      const double d = sim::dot(tr.keys[i].pos, axis_x(tr.keys[i].q));
      if (d > deepest) { deepest = d; deepest_i = i; }
    }
    const Key& kd = tr.keys[deepest_i];
    const int limb = fork_limb(tr, scene, kd.pos + (0.5 * tr.length_mm) * axis_x(kd.q));
    const double loss = shallow + s * rs.uniform(0.0, kUnequalMaxMm);
    int n = 0;
    for (Key& k : tr.keys) {
      const Vec3 ax = axis_x(k.q);
      if (sim::dot(k.pos, ax) < deepest - 1.0) continue;
      Quat r{1, 0, 0, 0};
      Vec3 pivot = k.pos;
      if (limb >= 0 && roll_deg != 0.0) {
        // About the fork's own limb axis, in the sense that moves its centre along the direction n
        // shared by both forks (normal of the plane through the two forks: the cutting plane), so
        // both cuts leave their borders the same way (up or down the facing walls; the limbs are
        // mirror images). The limbs sag on the table, so their lumens' centre lines lie below the
        // construction axes: the axis is taken at the fork's own level (moved along n to the fork
        // centre), and a roll moves the fork along n by r sin(angle) either way, r its lateral
        // distance from the axis. A lone fork rolls in the positive sense about its limb's axis.
        const AxisLine a = limb_axis(scene.limbs[static_cast<size_t>(limb)]);
        const Vec3 c = k.pos + (0.5 * tr.length_mm) * ax;
        pivot = a.point;
        double sense = 1;
        if (partner >= 0) {
          const Key o = interp(plan[static_cast<size_t>(partner)], k.t_us);
          const Vec3 co = o.pos + (0.5 * tr.length_mm) * axis_x(o.q);
          Vec3 u = ax + axis_x(o.q);
          u = sim::norm(u) > 1e-9 ? (1.0 / sim::norm(u)) * u : ax;
          // Anvil -> cartridge, whichever fork this is.
          const Vec3 across = tr.kind == sim::ToolKind::StaplerAnvil ? co - c : c - co;
          Vec3 nrm = sim::cross(u, across);
          if (sim::norm(nrm) > 1e-9) {
            nrm = (1.0 / sim::norm(nrm)) * nrm;
            pivot = a.point + sim::dot(c - a.point, nrm) * nrm;
            const Vec3 off = (c - pivot) - sim::dot(c - pivot, a.dir) * a.dir;
            if (sim::dot(sim::cross(a.dir, off), nrm) < 0) sense = -1;
          }
        }
        r = axis_angle(a.dir, sim::det::deg2rad(sense * roll_deg));
      }
      k.pos = pivot + sim::rotate(r, k.pos - pivot) - loss * ax;
      k.q = sim::qnormalized(r * k.q);
      ++n;
    }
    if (n > 0) {
      rolled = true;
      tj.errors.insertion_loss_mm += loss;
      tj.applied.push_back(tr.name + ": insertion " + fmt(loss) + " mm shallower (" + std::to_string(n) + " keyframes)");
    }
  }
  if (rolled && roll_on) {
    tj.errors.roll_deg = roll_size;
    tj.applied.push_back("forks rolled " + fmt(roll_deg) + " deg about their limbs' axes, off the antimesenteric borders");
  }
}

// 5. Regrasping.
void model_regrasp(Trajectory& tj, double s, uint64_t seed) {
  sim::CounterRng rng(seed, kRegrasp);
  for (size_t ti = 0; ti < tj.tracks.size(); ++ti) {
    if (is_fork(tj.tracks[ti])) continue;
    std::vector<int64_t> closes;
    const auto& ks = tj.tracks[ti].keys;
    for (size_t i = 1; i < ks.size(); ++i)
      if (ks[i].jaw < 0.2 && ks[i - 1].jaw > 0.5) closes.push_back(ks[i].t_us);
    // Later grasps first, so the earlier times stay valid while inserting.
    for (auto it = closes.rbegin(); it != closes.rend(); ++it) {
      const double p = rng.uniform();
      const double dur_s = rng.uniform(1.2, 2.0);
      const Vec3 off{rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0), rng.uniform(0.0, 2.0)};
      if (p >= std::min(1.0, 0.9 * s)) continue;
      const int64_t T = *it;
      const int64_t D = std::llround(dur_s * 1e6);
      const Key at = interp(tj.tracks[ti], T);
      std::vector<Key> inner;
      Key k = at;
      k.t_us = D * 3 / 10; k.jaw = 1; inner.push_back(k);
      k.t_us = D * 6 / 10; k.pos = at.pos + off; inner.push_back(k);
      k.t_us = D * 8 / 10; k.pos = at.pos; inner.push_back(k);
      k.t_us = D; k.jaw = at.jaw; inner.push_back(k);
      tj.insert_time(T, D, static_cast<int>(ti), inner);
      ++tj.errors.regrasps;
      tj.applied.push_back(tj.tracks[ti].name + ": regrasp at " + fmt(secs(T)) + " s (" + fmt(dur_s) + " s)");
    }
  }
}

// 4. Corrective (overshoot) and extra (wandering) movements.
void model_movements(Trajectory& tj, double s, uint64_t seed) {
  sim::CounterRng ro(seed, kOvershoot), rw(seed, kWander);
  struct Plan { int64_t T; int tool; int kind; Vec3 v; int64_t D; };  // kind 0 overshoot, 1 wander
  std::vector<Plan> plans;
  for (size_t ti = 0; ti < tj.tracks.size(); ++ti) {
    const auto& ks = tj.tracks[ti].keys;
    for (size_t i = 1; i < ks.size(); ++i) {
      const Vec3 d = ks[i].pos - ks[i - 1].pos;
      const double len = sim::norm(d);
      // Draws happen for every candidate, used or not, so one decision does not shift the others.
      const double p = ro.uniform(), mag = s * ro.uniform(2.0, 6.0), dur = ro.uniform(0.3, 0.7);
      if (len > 5.0 && p < 0.6 * s && ks[i].buttons == 0)
        plans.push_back({ks[i].t_us, static_cast<int>(ti), 0, (mag / len) * d, std::llround(dur * 1e6)});
      const bool hold = len < 1e-9 && ks[i].t_us - ks[i - 1].t_us >= 1500000 && parked(tj.tracks[ti], ks[i].pos);
      const double pw = rw.uniform(), wm = s * rw.uniform(5.0, 15.0), wd = rw.uniform(0.8, 1.6);
      const double ux = rw.uniform(-1.0, 1.0), uy = rw.uniform(-1.0, 1.0), uz = rw.uniform(0.0, 1.0);
      const double tu = rw.uniform(0.2, 0.8);
      if (hold && pw < 0.7 * s) {
        Vec3 dir{ux, uy, uz};
        const double n = sim::norm(dir);
        if (n > 1e-6) {
          const int64_t T = ks[i - 1].t_us + std::llround(tu * static_cast<double>(ks[i].t_us - ks[i - 1].t_us));
          plans.push_back({T, static_cast<int>(ti), 1, (wm / n) * dir, std::llround(wd * 1e6)});
        }
      }
    }
  }
  // Latest first: an insertion only moves what comes after it.
  std::stable_sort(plans.begin(), plans.end(), [](const Plan& a, const Plan& b) { return a.T > b.T; });
  for (const Plan& pl : plans) {
    Track& tr = tj.tracks[static_cast<size_t>(pl.tool)];
    const Key at = interp(tr, pl.T);
    std::vector<Key> inner;
    Key k = at;
    if (pl.kind == 0) {
      k.t_us = pl.D;
      inner.push_back(k);  // back on target at the end
      tj.insert_time(pl.T, pl.D, pl.tool, inner);
      const int i = ensure_key(tr, pl.T);
      tr.keys[static_cast<size_t>(i)].pos = at.pos + pl.v;  // arrives overshot at T
      tj.errors.overshoot_mm += sim::norm(pl.v);
      tj.applied.push_back(tr.name + ": overshoot " + fmt(sim::norm(pl.v)) + " mm at " + fmt(secs(pl.T)) + " s, corrected");
    } else {
      k.t_us = pl.D / 2; k.pos = at.pos + pl.v; inner.push_back(k);
      k.t_us = pl.D; k.pos = at.pos; inner.push_back(k);
      tj.insert_time(pl.T, pl.D, pl.tool, inner);
      tj.errors.wander_mm += sim::norm(pl.v);
      tj.applied.push_back(tr.name + ": extra movement " + fmt(sim::norm(pl.v)) + " mm at " + fmt(secs(pl.T)) + " s");
    }
  }
}

// 6. Hesitation and idle pauses.
void model_pauses(Trajectory& tj, double s, uint64_t seed) {
  sim::CounterRng rng(seed, kPause);
  constexpr int kTries = 16;
  const int n = static_cast<int>(std::floor(6.0 * s * rng.uniform(0.5, 1.0) + 0.5));
  std::vector<std::pair<int64_t, int64_t>> pauses;
  const int64_t end = tj.end();
  for (int i = 0; i < n; ++i) {
    const double dur = s * rng.uniform(2.0, 6.0);
    int64_t T = -1;
    for (int tries = 0; tries < kTries; ++tries) {  // the first time when no button is held
      const int64_t c = std::llround(static_cast<double>(end) * rng.uniform(0.05, 0.95));
      if (T < 0 && tj.buttons_at(c) == 0) T = c;
    }
    if (T >= 0 && dur > 0.001) pauses.push_back({T, std::llround(dur * 1e6)});
  }
  std::stable_sort(pauses.begin(), pauses.end(), [](auto& a, auto& b) { return a.first > b.first; });
  for (const auto& [T, D] : pauses) {
    tj.insert_time(T, D);
    tj.errors.pause_s += secs(D);
    tj.applied.push_back("pause " + fmt(secs(D)) + " s at " + fmt(secs(T)) + " s");
  }
  // On the final timeline a pause starts later by every pause inserted before it.
  for (const auto& [T, D] : pauses) {
    int64_t shift = 0;
    for (const auto& [T2, D2] : pauses)
      if (T2 < T) shift += D2;
    tj.pauses.push_back({T + shift, T + shift + D});
  }
  std::sort(tj.pauses.begin(), tj.pauses.end());
}

// 7. Tremor (last: on the final timeline), on the segments where the tool is carried.
constexpr double kTremorMinSpeed_mm_s = 5.0;

void model_tremor(Trajectory& tj, double s, uint64_t seed) {
  sim::CounterRng rng(seed, kTremor);
  const double amp = 0.4 * s;
  if (amp <= 0) return;
  constexpr double kTwoPi = 2.0 * sim::det::kPi;
  for (Track& tr : tj.tracks) {
    double f[3][2], ph[3][2];
    for (int a = 0; a < 3; ++a) {
      f[a][0] = rng.uniform(8.0, 10.0);
      f[a][1] = rng.uniform(4.0, 6.0);
      ph[a][0] = rng.uniform(0.0, kTwoPi);
      ph[a][1] = rng.uniform(0.0, kTwoPi);
    }
    auto offset = [&](int64_t t) {
      const double ts = secs(t);
      Vec3 o;
      for (int a = 0; a < 3; ++a)
        o[a] = amp * (0.7 * sim::det::sin(kTwoPi * f[a][0] * ts + ph[a][0]) +
                      0.3 * sim::det::sin(kTwoPi * f[a][1] * ts + ph[a][1]));
      return o;
    };
    const std::vector<Key>& ks = tr.keys;
    // Segment i (keys i, i + 1) is a movement when the tool is carried faster than kTremorMinSpeed;
    // a key trembles only inside a movement (both its segments move), so a hold or a slow fine
    // adjustment starts and ends exactly on the plan's pose.
    auto moves = [&](size_t i) {
      if (i + 1 >= ks.size()) return false;
      const double dt_s = secs(ks[i + 1].t_us - ks[i].t_us);
      return sim::norm(ks[i + 1].pos - ks[i].pos) > kTremorMinSpeed_mm_s * dt_s;
    };
    std::vector<Key> out;
    for (size_t i = 0; i < ks.size(); ++i) {
      Key k = ks[i];
      if (i > 0 && moves(i - 1) && moves(i)) k.pos += offset(k.t_us);
      out.push_back(k);
      if (!moves(i)) continue;
      for (int64_t t = (ks[i].t_us / 25000 + 1) * 25000; t < ks[i + 1].t_us; t += 25000) {
        Key m = interp(tr, t);
        m.pos += offset(t);
        out.push_back(m);
      }
    }
    tr.keys = out;
  }
  tj.errors.tremor_mm = amp;
  tj.applied.push_back("tremor " + fmt(amp, 3) + " mm (8-10 Hz and 4-6 Hz) while carried");
}

}  // namespace

void apply_error_models(Trajectory& tj, const sim::Scene& scene, double s, uint64_t seed) {
  model_compress(tj, s, seed);
  model_insertion(tj, scene, s, seed);
  model_movements(tj, s, seed);  // on the plan's own moves, before regrasps add keyframes
  model_regrasp(tj, s, seed);
  model_pauses(tj, s, seed);
  model_tremor(tj, s, seed);
}

}  // namespace scoring::synth
