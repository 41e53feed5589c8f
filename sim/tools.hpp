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

// Static facts the tools need about the model, computed once by World.
struct ToolContext {
  const Scene& scene;
  const std::vector<LimbLayout>& limbs;
  const std::vector<double>& particle_radius;  // per particle
  const std::vector<uint16_t>& particle_limb;  // per particle
};

std::vector<SampleOutcome> apply_input(const ToolContext& ctx, State& s, const InputFrame& frame, Events& ev);

// Tool states are created from the scene's start poses.
void init_tools(const Scene& sc, State& s);

// Returns true when a fire event was produced this step (split and join then run in the same step).
bool update_tools(const ToolContext& ctx, State& s, Events& ev);

void resolve_tool_contacts(const ToolContext& ctx, State& s);

}  // namespace sim
