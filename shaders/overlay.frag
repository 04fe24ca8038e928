#version 330 core
in vec4 v_color;
in vec3 v_normal;
uniform vec4 u_color;
uniform int u_lit;
uniform vec3 u_light_direction;
uniform uint u_object_id;
layout(location = 0) out vec4 o_color;
layout(location = 1) out uint o_id;
void main() {
  vec4 c = u_color * v_color;
  if (u_lit != 0) {
    vec3 n = normalize(v_normal);
    c.rgb *= 0.45 + 0.55 * max(dot(n, u_light_direction), 0.0);
  }
  o_color = c;
  o_id = u_object_id;
}
