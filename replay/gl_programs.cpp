// GLSL sources of the renderer and their compile/link (replay/gl_programs.hpp).
#include "replay/gl_programs.hpp"

#include <string>

namespace replay::detail {
namespace {

const char* kMeshVs = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_nrm;
uniform mat4 u_viewproj;
out vec3 v_pos;
out vec3 v_nrm;
void main() {
  v_pos = a_pos;
  v_nrm = a_nrm;
  gl_Position = u_viewproj * vec4(a_pos, 1.0);
}
)";

// Lights are fixed relative to the camera (key from upper left, fill from the right, a hemisphere
// ambient), so any camera gives a readable picture. Two-sided: a back face (the inside of an open
// tube) flips its normal and is darkened a little as a cavity.
const char* kMeshFs = R"(#version 330 core
in vec3 v_pos;
in vec3 v_nrm;
uniform vec3 u_eye;
uniform vec3 u_color;
uniform int u_material;   // 0 tissue, 1 metal, 2 table, 3 highlight
uniform vec3 u_key;       // unit vectors toward the lights, world space
uniform vec3 u_fill;
uniform vec3 u_up;        // camera up (world), for the hemisphere ambient
out vec4 o_color;

vec3 wrap3(float ndl, vec3 w) { return clamp((vec3(ndl) + w) / (vec3(1.0) + w), 0.0, 1.0); }

void main() {
  vec3 n = normalize(v_nrm);
  vec3 V = normalize(u_eye - v_pos);
  float cavity = 1.0;
  if (!gl_FrontFacing) { n = -n; cavity = 0.72; }
  float hemi = 0.5 + 0.5 * dot(n, u_up);
  float ndk = dot(n, u_key);
  float ndf = dot(n, u_fill);
  vec3 Hk = normalize(u_key + V);
  vec3 Hf = normalize(u_fill + V);
  vec3 c;
  if (u_material == 0) {
    // Tissue: per-channel wrap (red light scatters further under the surface), a red-shifted
    // terminator band, moist soft specular and a faint rim sheen.
    vec3 diff = 0.80 * wrap3(ndk, vec3(0.55, 0.30, 0.25)) + 0.30 * wrap3(ndf, vec3(0.45, 0.25, 0.2));
    float band = clamp(1.0 - abs(ndk), 0.0, 1.0);
    vec3 sss = vec3(0.22, 0.04, 0.03) * band * band;
    vec3 amb = mix(vec3(0.10, 0.06, 0.06), vec3(0.20, 0.16, 0.16), hemi);
    float spec = 0.30 * pow(max(dot(n, Hk), 0.0), 48.0) * step(0.0, ndk)
               + 0.08 * pow(max(dot(n, Hf), 0.0), 24.0) * step(0.0, ndf);
    float rim = 0.10 * pow(1.0 - max(dot(n, V), 0.0), 3.0);
    c = (u_color * (diff + amb) + sss) * cavity + vec3(spec + rim) * cavity;
  } else if (u_material == 1) {
    // Metal: little diffuse, sharp bright highlights, a sky/floor gradient in the reflection.
    vec3 R = reflect(-V, n);
    float env = 0.5 + 0.5 * dot(R, u_up);
    vec3 envc = mix(vec3(0.10, 0.10, 0.11), vec3(0.85, 0.87, 0.90), env * env);
    float spec = 1.10 * pow(max(dot(n, Hk), 0.0), 90.0) + 0.35 * pow(max(dot(n, Hf), 0.0), 40.0);
    c = u_color * (0.22 * max(ndk, 0.0) + 0.10 * max(ndf, 0.0) + 0.06) + 0.45 * envc * u_color + vec3(spec);
    c *= cavity;
  } else if (u_material == 2) {
    // Table: matte, with a faint 10 mm grid in the plane's two dominant world axes.
    vec3 an = abs(n);
    vec2 uv = an.z >= an.x && an.z >= an.y ? v_pos.xy : (an.y >= an.x ? v_pos.xz : v_pos.yz);
    vec2 g = abs(fract(uv / 0.01 + 0.5) - 0.5) / max(fwidth(uv / 0.01), vec2(1e-6));
    float line = 1.0 - clamp(min(g.x, g.y), 0.0, 1.0);
    float diff = 0.70 * max(ndk, 0.0) + 0.25 * max(ndf, 0.0) + 0.25 * hemi;
    c = u_color * diff * (1.0 - 0.18 * line);
  } else {
    c = u_color * (0.85 + 0.15 * max(ndk, 0.0));
  }
  o_color = vec4(clamp(c, 0.0, 1.0), 1.0);
}
)";

const char* kLineVs = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
uniform mat4 u_viewproj;
void main() { gl_Position = u_viewproj * vec4(a_pos, 1.0); }
)";

// Expands each segment to a screen-space quad of u_width pixels, extended by half the width at
// both ends so consecutive segments of a polyline overlap at the joints. Segments with an end
// behind the eye are dropped (no near-plane clipping of lines).
const char* kLineGs = R"(#version 330 core
layout(lines) in;
layout(triangle_strip, max_vertices = 4) out;
uniform vec2 u_viewport;
uniform float u_width;
void main() {
  vec4 c0 = gl_in[0].gl_Position;
  vec4 c1 = gl_in[1].gl_Position;
  if (c0.w <= 0.0 || c1.w <= 0.0) return;
  vec2 s0 = c0.xy / c0.w * 0.5 * u_viewport;
  vec2 s1 = c1.xy / c1.w * 0.5 * u_viewport;
  vec2 d = s1 - s0;
  float len = length(d);
  d = len > 1e-6 ? d / len : vec2(1.0, 0.0);
  vec2 nrm = vec2(-d.y, d.x);
  float hw = 0.5 * u_width;
  vec2 toNdc = 2.0 / u_viewport;
  vec2 a0 = (s0 - d * hw) * toNdc, a1 = (s1 + d * hw) * toNdc;
  vec2 off = nrm * hw * toNdc;
  float z0 = c0.z / c0.w, z1 = c1.z / c1.w;
  gl_Position = vec4(a0 - off, z0, 1.0); EmitVertex();
  gl_Position = vec4(a0 + off, z0, 1.0); EmitVertex();
  gl_Position = vec4(a1 - off, z1, 1.0); EmitVertex();
  gl_Position = vec4(a1 + off, z1, 1.0); EmitVertex();
  EndPrimitive();
}
)";

const char* kLineFs = R"(#version 330 core
uniform vec3 u_color;
out vec4 o_color;
void main() { o_color = vec4(u_color, 1.0); }
)";

GLuint compile(const Gl& gl, GLenum type, const char* src, const char* what) {
  GLuint sh = gl.CreateShader(type);
  gl.ShaderSource(sh, 1, &src, nullptr);
  gl.CompileShader(sh);
  GLint ok = 0;
  gl.GetShaderiv(sh, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048] = {0};
    gl.GetShaderInfoLog(sh, sizeof log, nullptr, log);
    gl.DeleteShader(sh);
    throw std::runtime_error(std::string("render: compiling the ") + what + " shader failed: " + log);
  }
  return sh;
}

GLuint link(const Gl& gl, const char* vs, const char* gs, const char* fs, const char* what) {
  GLuint p = gl.CreateProgram();
  GLuint shaders[3] = {compile(gl, GL_VERTEX_SHADER, vs, what), gs ? compile(gl, GL_GEOMETRY_SHADER, gs, what) : 0,
                       compile(gl, GL_FRAGMENT_SHADER, fs, what)};
  for (GLuint s : shaders)
    if (s) gl.AttachShader(p, s);
  gl.LinkProgram(p);
  for (GLuint s : shaders)
    if (s) gl.DeleteShader(s);
  GLint ok = 0;
  gl.GetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048] = {0};
    gl.GetProgramInfoLog(p, sizeof log, nullptr, log);
    gl.DeleteProgram(p);
    throw std::runtime_error(std::string("render: linking the ") + what + " program failed: " + log);
  }
  return p;
}

}  // namespace

GLuint mesh_program(const Gl& gl) { return link(gl, kMeshVs, nullptr, kMeshFs, "mesh"); }
GLuint line_program(const Gl& gl) { return link(gl, kLineVs, kLineGs, kLineFs, "line"); }

}  // namespace replay::detail
