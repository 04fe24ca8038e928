#version 330 core
// Base colour (factor x texture) with a key light, a sky/ground hemisphere term and ambient.
// Few varyings on purpose: llvmpipe sets up every interpolated component per triangle, and with
// ~19k small triangles that setup, not the shading, is what a frame costs.
in vec3 v_normal;
in vec2 v_uv;
flat in uint v_node;

uniform sampler2D u_base_texture;
uniform int u_has_texture;
uniform vec4 u_base_color;
uniform vec4 u_tint;
uniform uint u_instance_id;   // instance index + 1
uniform vec3 u_light_direction;  // towards the light, normalised

layout(location = 0) out vec4 o_color;
layout(location = 1) out uint o_id;

void main() {
  vec4 base = u_base_color * u_tint;
  if (u_has_texture != 0) base *= texture(u_base_texture, v_uv);
  vec3 n = normalize(v_normal);
  if (!gl_FrontFacing) n = -n;
  float key = max(dot(n, u_light_direction), 0.0);
  float hemisphere = 0.5 + 0.5 * n.y;
  vec3 color = base.rgb * (0.22 + 0.18 * hemisphere + 0.65 * key);
  o_color = vec4(clamp(color, 0.0, 1.0), 1.0);
  o_id = (u_instance_id << 16) | (v_node + 1u);
}
