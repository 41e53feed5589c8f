// Tool behaviour (grasp, stapler) and tool contact: the tools issue replaces these.
#include "sim/tools.hpp"

namespace sim {

bool update_tools(const ToolContext&, State&, Events&, FireRequest*) { return false; }
void resolve_tool_contacts(const ToolContext&, State&) {}

}  // namespace sim
