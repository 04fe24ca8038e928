#version 330 core
// Linear-blend skinning: each vertex blends up to four joint matrices (joint world x inverse bind,
// uploaded per avatar instance into the Joints block). Skinning matrices are affine, so only their
// top three rows are stored (3 vec4 per joint: a quarter fewer loads than mat4 on llvmpipe, where
// vertex shading is serial). Rigid primitives use u_model alone.
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;
layout(location = 3) in uvec4 a_joints;
layout(location = 4) in vec4 a_weights;
layout(location = 5) in uint a_node;

layout(std140) uniform Joints {
  vec4 u_joint_rows[768];  // joint j: rows 3j, 3j+1, 3j+2
};

uniform mat4 u_view_projection;
uniform mat4 u_model;   // room from avatar (skinned) or room from node (rigid)
uniform int u_skinned;

out vec3 v_normal;
out vec2 v_uv;
flat out uint v_node;

void main() {
  vec3 position = a_position, normal = a_normal;
  if (u_skinned != 0) {
    uvec4 j = a_joints * 3u;
    vec4 w = a_weights;
    vec4 r0 = w.x * u_joint_rows[j.x] + w.y * u_joint_rows[j.y] + w.z * u_joint_rows[j.z] + w.w * u_joint_rows[j.w];
    vec4 r1 = w.x * u_joint_rows[j.x + 1u] + w.y * u_joint_rows[j.y + 1u] + w.z * u_joint_rows[j.z + 1u] +
              w.w * u_joint_rows[j.w + 1u];
    vec4 r2 = w.x * u_joint_rows[j.x + 2u] + w.y * u_joint_rows[j.y + 2u] + w.z * u_joint_rows[j.z + 2u] +
              w.w * u_joint_rows[j.w + 2u];
    vec4 p = vec4(a_position, 1.0);
    position = vec3(dot(r0, p), dot(r1, p), dot(r2, p));
    normal = vec3(dot(r0.xyz, a_normal), dot(r1.xyz, a_normal), dot(r2.xyz, a_normal));
  }
  vec4 world = u_model * vec4(position, 1.0);
  v_normal = mat3(u_model) * normal;
  v_uv = a_uv;
  v_node = a_node;
  gl_Position = u_view_projection * world;
}
