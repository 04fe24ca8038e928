#version 330 core
// Overlays: transceiver spheres and covariance ellipsoids (a unit sphere under u_model) and
// measurement links (lines in room coordinates with per-vertex colour, u_model = identity).
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec4 a_color;
uniform mat4 u_view_projection;
uniform mat4 u_model;
out vec4 v_color;
out vec3 v_normal;
void main() {
  v_color = a_color;
  v_normal = mat3(u_model) * a_position;  // only meaningful for the sphere
  gl_Position = u_view_projection * u_model * vec4(a_position, 1.0);
}
