#version 330 core
// Linear-blend skinning: each vertex blends up to four joint matrices (joint world x inverse bind,
// uploaded per avatar instance into the Joints block). Rigid primitives use u_model alone.
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;
layout(location = 3) in uvec4 a_joints;
layout(location = 4) in vec4 a_weights;
layout(location = 5) in uint a_node;

layout(std140) uniform Joints {
  mat4 u_joints[256];
};

uniform mat4 u_view_projection;
uniform mat4 u_model;   // room from avatar (skinned) or room from node (rigid)
uniform int u_skinned;

out vec3 v_world;
out vec3 v_normal;
out vec2 v_uv;
flat out uint v_node;

void main() {
  mat4 m = u_model;
  if (u_skinned != 0) {
    mat4 skin = a_weights.x * u_joints[a_joints.x] + a_weights.y * u_joints[a_joints.y] +
                a_weights.z * u_joints[a_joints.z] + a_weights.w * u_joints[a_joints.w];
    m = u_model * skin;
  }
  vec4 world = m * vec4(a_position, 1.0);
  v_world = world.xyz;
  v_normal = mat3(m) * a_normal;
  v_uv = a_uv;
  v_node = a_node;
  gl_Position = u_view_projection * world;
}
