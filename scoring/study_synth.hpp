// Synthetic cohorts (issue 14): the shipped expert trajectory perturbed by seeded error models, so
// examples, tests and benchmarks have novice / intermediate / expert data. Everything made here is
// labelled synthetic (trajectory "generator" starts with kSynthGenerator; sessions recorded from it
// carry meta.synthetic = 1).
//
// The output feeds the simulation, so it is computed with + - * / sqrt and sim::det only, from a
// counter-based generator (sim::CounterRng, one stream per error model): the same expert file,
// scene, cohort, seed and deficit give the same bytes on every machine. The error models are in
// scoring/study_error_models.cpp, the keyframes they work on in scoring/study_synth_trajectory.hpp.
//
// Error models, each scaled by the skill deficit s (novice 1.0, intermediate 0.5, expert 0.1 by
// default; U(a, b) is a uniform draw). The rule: every model's size (a length, an angle, a time) is s
// times a draw, or its probability is proportional to s, so for the same seed a smaller s never gives
// a larger error of any kind, and for any seed the expected size of each error shrinks with s (see
// the learning rule below). Draws are made in a fixed count per candidate, whatever is used, so s
// changes only sizes, never which random number a decision gets.
// Every time change is a time warp applied to all tools at once, so the tools stay in step with each
// other; a keyframe is inserted wherever the warp bends.
//  1. firing soon after lock: the hold between the stapler locking (cartridge lever closed,
//     jaw -> 0) and the fire press is shortened by the factor 1 - s U(0.5, 0.85) (>= 0.1 s left);
//  2. shallow or unequal insertion: each fork's keyframes at its deepest insertion (within 1 mm of
//     the deepest along its own +x axis) are drawn back by s U(0, 6) mm (both forks, one draw) plus
//     s U(0, 4) mm (independently per fork), so the heels end at most 4 s mm apart: within the
//     stapler's 5 mm lock tolerance up to s = 1.25 (with U(0, 10) per fork, a quarter of the novice
//     sessions on the round limbs never locked and so never fired);
//  3. roll off the antimesenteric border: with probability min(1, 0.8 s) each fork rolled about ITS
//     OWN limb's axis (the scene limb's construction axis, through its mesh origin along its local
//     z, moved along the normal n below to the fork's level: the limbs sag, their lumens' centre
//     lines lie below the construction axes) by s U(15, 40) degrees: the same keyframes of each fork
//     (its deepest insertion) turn about that line, position and orientation together (the forks
//     enter unrolled; the roll comes in over the insertion), so the fork's centre moves by
//     r sin(angle), r its lateral distance from the axis (about 10 mm on the shipped scene), along n,
//     the normal of the plane through both forks (anvil -> cartridge across their mean axis; -z on
//     the shipped scene, down the facing walls towards the table). Both forks move the same way
//     (the limbs are mirror images), so the cutting plane through the fork centres crosses each
//     limb's layer-0 ring away from its antimesenteric border: the staple line lies at another clock
//     position of each bowel. Always downwards: on the sagging round limbs an upward roll drags the
//     antimesenteric walls pinched between the forks up with them (-33.5 deg, novice seed 14, cut
//     j_c 14 / 5: on both borders) while a downward one leaves them (+27.0 deg, novice seed 28: cut
//     j_c 1 / 0, 6.5 and 4.5 links off); rolling the stapler as one body about the line between its
//     forks, as before, pivots the cutting plane between the two antimesenteric walls (25 deg left
//     the cut on the borders; bench/RESULTS.md "study"). A lone fork rolls in the positive sense
//     about its limb's axis;
//  4. extra and corrective movements: a move of a tool of more than 5 mm overshoots its target, with
//     probability 0.6 s, by s U(2, 6) mm along the move and comes back over U(0.3, 0.7) s; a tool
//     parked at its start or end pose for at least 1.5 s wanders, with probability 0.7 s, s U(5, 15) mm
//     away and back over U(0.8, 1.6) s;
//  5. regrasping: a forceps grasp (jaw closing from > 0.5 to < 0.2) is, with probability min(1, 0.9 s),
//     released, moved by (U(-3, 3), U(-3, 3), U(0, 2)) mm, brought back and closed again: a pause of
//     U(1.2, 2.0) s for the others;
//  6. hesitation and idle pauses: floor(6 s U(0.5, 1) + 0.5) pauses of s U(2, 6) s each at random
//     times (never while a button is held) during which every tool holds still;
//  7. tremor: an action tremor, on the segments where a tool is carried (faster than 5 mm/s between
//     its keyframes): keyframes every 25 ms offset by a two-sine tremor per axis, 0.4 s mm amplitude
//     (0.7 at U(8, 10) Hz plus 0.3 at U(4, 6) Hz, random phases); a tool held still or moved slowly
//     (the plan's holds and fine adjustments, the compression, a pause, a tool parked) does not
//     tremble, so stillness and hesitation show as idle time (scoring: tips below 5 mm/s).
// Positions are clamped to the scene's device workspace (0.5 mm inside) and rounded to 1e-4 mm,
// orientations to 1e-7, jaws to 1e-4.
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "sim/scene.hpp"

namespace scoring {

inline constexpr const char* kSynthGenerator = "staplesim synth";

enum class SynthCohort { Novice, Intermediate, Expert };
std::optional<SynthCohort> parse_synth_cohort(const std::string& name);
const char* synth_cohort_name(SynthCohort c);
// Default skill deficit of a cohort (1.0, 0.5, 0.1).
double cohort_deficit(SynthCohort c);

struct SynthOptions {
  SynthCohort cohort = SynthCohort::Novice;
  uint64_t seed = 1;
  double deficit = -1;  // skill deficit s >= 0; < 0: the cohort's default
};

// The size of what each error model did (sums over its instances), for tests and people.
struct SynthErrors {
  double hold_cut_s = 0;          // 1. lock-to-fire hold removed
  double insertion_loss_mm = 0;   // 2. both forks' shallow insertion
  double roll_deg = 0;            // 3. |roll of each fork about its limb's axis|
  double overshoot_mm = 0;        // 4. corrective movements
  double wander_mm = 0;           // 4. extra movements
  int regrasps = 0;               // 5.
  double pause_s = 0;             // 6. all pauses
  double tremor_mm = 0;           // 7. amplitude
};

struct SynthResult {
  std::string json;                 // the trajectory file text (schemas/trajectory.schema.json)
  std::vector<std::string> applied;  // one line per error model instance applied, for people
  double duration_s = 0;            // last keyframe time
  SynthErrors errors;
  std::vector<std::pair<double, double>> pauses_s;  // model 6's pauses on the output timeline [start, end]
};

// `expert_text` is a keyframe trajectory ("tools") for `scene` (read from `expert_file`, named in
// errors). Throws sim::InputError for a trajectory that is not keyframes.
SynthResult synthesize_trajectory(const std::string& expert_text, const std::string& expert_file,
                                  const sim::Scene& scene, const SynthOptions& options);

// True when the trajectory file's "generator" starts with kSynthGenerator (false when unreadable).
bool trajectory_is_synthetic(const std::string& path);

// The documented learning rule of synth-study: participant p's deficit on attempt a (1-based) is
// cohort_deficit(c) * f_p * r_c^(a - 1), with f_p = 0.8 + 0.4 U (per participant, from the study
// seed) and r_c = 0.7 for novices and intermediates, 0.95 for experts (already proficient). Every
// error model above scales with the deficit, so each headline metric (task time, compression time,
// antimesenteric error, depth mismatch, path lengths, idle time, leak-risk index) improves over
// attempts in expectation; each session has its own seed (synth_session_seed), so single sessions
// scatter about that trend as real attempts do.
double learning_deficit(SynthCohort c, uint64_t study_seed, int participant, int attempt);
// Seed of one synthetic session, from the study seed and the session's coordinates.
uint64_t synth_session_seed(uint64_t study_seed, SynthCohort c, int participant, int attempt);

}  // namespace scoring
