// The renderer's shader programs: GLSL sources (lit meshes; screen-space wide lines) and their
// compile/link with the driver's log in the error. Internal to replay/.
#pragma once
#include "replay/gl_functions.hpp"

namespace replay::detail {

// Each throws std::runtime_error("render: compiling/linking the <what> ... failed: <log>").
GLuint mesh_program(const Gl& gl);
GLuint line_program(const Gl& gl);

}  // namespace replay::detail
