#version 330 core
// A grid with lines every 0.5 m (bolder every 1 m), anti-aliased with screen-space derivatives and
// faded with distance so that it does not alias far away.
in vec3 v_world;
uniform vec3 u_eye;
layout(location = 0) out vec4 o_color;
layout(location = 1) out uint o_id;

float grid_line(vec2 p, float spacing, float width_px) {
  vec2 cell = p / spacing;
  vec2 d = abs(fract(cell - 0.5) - 0.5) / fwidth(cell);
  return 1.0 - clamp(min(d.x, d.y) - 0.5 * width_px + 0.5, 0.0, 1.0);
}

void main() {
  vec2 p = v_world.xz;
  float fine = grid_line(p, 0.5, 1.0);
  float major = grid_line(p, 1.0, 2.0);
  float fade = clamp(1.0 - length(v_world - u_eye) / 25.0, 0.0, 1.0);
  vec3 ground = vec3(0.36, 0.37, 0.40);
  vec3 color = mix(ground, vec3(0.62, 0.64, 0.68), max(fine * 0.6, major) * fade);
  o_color = vec4(color, 1.0);
  o_id = 0u;
}
