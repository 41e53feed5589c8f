// Tools and haptic input (issue 3). World::step calls, in this order:
//   apply_input            validate every sample of the frame, apply the last valid one per tool
//   update_tools           grasp / release, stapler insertion depth, lock, fire
//   (integrator)
//   resolve_tool_contacts  particles pushed out of tool colliders; tool forces
#pragma once
#include <string>
#include <vector>

#include "sim/event.hpp"
#include "sim/grid.hpp"
#include "sim/input.hpp"
#include "sim/scene.hpp"
#include "sim/state.hpp"

namespace sim {

// What happened to one sample of a frame (the recorder logs every one).
struct SampleOutcome {
  bool accepted = false;
  bool applied = false;  // the last accepted sample of its tool in this frame
  int tool = -1;         // index in Scene::tools, -1 if unknown
  std::string reason;    // why it was rejected
};

// Static facts the tools need: a view of the sim::Model (sim/model.hpp), made by Model::tool_context();
// the references live as long as the Model.
struct ToolContext {
  const Scene& scene;
  const std::vector<LimbLayout>& limbs;
  const std::vector<double>& particle_radius;  // per particle
  const std::vector<uint16_t>& particle_limb;  // per particle
};

std::vector<SampleOutcome> apply_input(const ToolContext& ctx, State& s, const InputFrame& frame, Events& ev);

// Tool states are created from the scene's start poses.
void init_tools(const Scene& sc, State& s);

// What the stapler hands to split and join when it fires (paper 4.1.1): the two limbs, the number
// of cut layers L_c (layers covered by both forks) and, per limb, the cut link (j_c, j_c + 1).
struct FireRequest {
  int limb_a = 0, limb_b = 1;  // limb_a holds the anvil fork, limb_b the cartridge fork
  int layers_cut = 0;          // L_c
  int jc_a = 0, jc_b = 0;      // cut in-layer link (j_c, j_c + 1 mod C) of each limb
};

// Returns true when the stapler fired this step; *fire then says where (split and join run in the
// same step, after this call and before the integrator).
bool update_tools(const ToolContext& ctx, State& s, Events& ev, FireRequest* fire);

// Returns the number of particles a collider moved (World::step: a tool that moved a particle did work).
size_t resolve_tool_contacts(const ToolContext& ctx, State& s);

}  // namespace sim
