#include "render/renderer.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "render/pose.hpp"
#include "render/shader_dir.hpp"

namespace comocap::render {
namespace {

// Per joint the top three rows of its affine skinning matrix (shaders/avatar.vert).
constexpr int kFloatsPerJoint = 12;
constexpr GLsizeiptr kSkinSlotBytes = kMaxJointsPerSkin * kFloatsPerJoint * sizeof(float);
constexpr GLuint kJointsBinding = 0;

// Interleaved avatar vertex (60 bytes).
struct AvatarVertex {
  float position[3];
  float normal[3];
  float uv[2];
  uint16_t joints[4];
  float weights[4];
  uint32_t node;
};

struct LineVertex {
  float position[3];
  float color[4];
};

struct Program {
  GLuint id = 0;
  GLint view_projection = -1, model = -1, skinned = -1, has_texture = -1, base_color = -1,
        tint = -1, instance_id = -1, light_direction = -1, base_texture = -1, eye = -1, color = -1, lit = -1,
        object_id = -1;
};

struct GpuPrimitive {
  GLuint vao = 0, vbo = 0, ibo = 0;
  GLsizei index_count = 0;
  int node = -1, skin = -1, material = -1;
  bool has_uvs = false;
};

struct GpuAvatar {
  std::string source;
  std::vector<GpuPrimitive> primitives;
  std::vector<GLuint> textures;
  std::vector<avatar::Material> materials;
  std::vector<size_t> skin_offsets, skin_sizes;
  size_t skin_matrix_count = 0, node_count = 0, triangles = 0;
  bool has_rigid = false;
};

const Eigen::Vector3f kLightDirection = Eigen::Vector3f(0.35f, 0.8f, 0.5f).normalized();

Status read_text(const std::string& path, std::string* out) {
  std::ifstream in(path);
  if (!in) return Status(COMOCAP_ERROR_FILE_IO, path + ": cannot open the shader source");
  std::stringstream ss;
  ss << in.rdbuf();
  *out = ss.str();
  return Status::ok();
}

bool all_finite(const Eigen::Matrix4f* m, size_t n) {
  for (size_t i = 0; i < n; ++i)
    if (!m[i].allFinite()) return false;
  return true;
}

Eigen::Vector4f user_color(int user) {
  static const float palette[6][3] = {{0.95f, 0.45f, 0.15f}, {0.20f, 0.55f, 0.95f}, {0.30f, 0.80f, 0.35f},
                                      {0.85f, 0.30f, 0.75f}, {0.90f, 0.85f, 0.20f}, {0.20f, 0.85f, 0.85f}};
  const float* c = palette[((user % 6) + 6) % 6];
  return {c[0], c[1], c[2], 1.0f};
}

}  // namespace

Eigen::Vector4f link_color(LinkKind kind) {
  switch (kind) {
    case LinkKind::Environment: return {1.0f, 0.80f, 0.10f, 1.0f};
    case LinkKind::IntraUser: return {0.10f, 0.85f, 1.0f, 1.0f};
    case LinkKind::InterUser: return {1.0f, 0.20f, 0.80f, 1.0f};
  }
  return Eigen::Vector4f::Ones();
}

Status parse_overlays(const std::string& list, unsigned* out) {
  unsigned flags = 0;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    if (item == "transceivers") flags |= kOverlayTransceivers;
    else if (item == "ellipsoids") flags |= kOverlayEllipsoids;
    else if (item == "links") flags |= kOverlayLinks;
    else
      return Status(COMOCAP_ERROR_INVALID_ARGUMENT,
                    "unknown overlay \"" + item + "\" (expected transceivers, ellipsoids or links)");
  }
  *out = flags;
  return Status::ok();
}

struct Renderer::Impl {
  const GlApi* gl = nullptr;
  Program avatar, floor, overlay;
  GLuint fbo = 0, color_rb = 0, id_rb = 0, depth_rb = 0;
  GLuint joints_ubo = 0;
  GLuint floor_vao = 0, floor_vbo = 0, floor_ibo = 0;
  GLuint sphere_vao = 0, sphere_vbo = 0, sphere_ibo = 0;
  GLsizei sphere_index_count = 0;
  GLuint lines_vao = 0, lines_vbo = 0;
  std::vector<GpuAvatar> avatars;
  std::vector<float> joint_staging;       // max_skins_per_frame slots of kMaxJointsPerSkin mat4
  std::vector<int> slot_of_instance_skin; // per frame: first slot of each instance
  std::vector<LineVertex> line_staging;
  std::vector<uint8_t> row;               // one image row, for the vertical flip

  ~Impl() = default;

  Status compile(GLenum type, const std::string& path, GLuint* shader) {
    std::string source;
    COMOCAP_RETURN_IF_ERROR(read_text(path, &source));
    const GLuint s = gl->CreateShader(type);
    const char* text = source.c_str();
    gl->ShaderSource(s, 1, &text, nullptr);
    gl->CompileShader(s);
    GLint ok = 0;
    gl->GetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (!ok) {
      GLint length = 0;
      gl->GetShaderiv(s, GL_INFO_LOG_LENGTH, &length);
      std::string log(static_cast<size_t>(std::max(length, 1)), '\0');
      gl->GetShaderInfoLog(s, length, nullptr, log.data());
      gl->DeleteShader(s);
      while (!log.empty() && (log.back() == '\0' || log.back() == '\n')) log.pop_back();
      return Status(COMOCAP_ERROR_SHADER, path + ": the shader does not compile:\n" + log);
    }
    *shader = s;
    return Status::ok();
  }

  Status link(const std::string& dir, const std::string& name, Program* program) {
    GLuint vs = 0, fs = 0;
    COMOCAP_RETURN_IF_ERROR(compile(GL_VERTEX_SHADER, dir + "/" + name + ".vert", &vs));
    Status fs_status = compile(GL_FRAGMENT_SHADER, dir + "/" + name + ".frag", &fs);
    if (!fs_status) {
      gl->DeleteShader(vs);
      return fs_status;
    }
    const GLuint p = gl->CreateProgram();
    gl->AttachShader(p, vs);
    gl->AttachShader(p, fs);
    gl->LinkProgram(p);
    gl->DeleteShader(vs);
    gl->DeleteShader(fs);
    GLint ok = 0;
    gl->GetProgramiv(p, GL_LINK_STATUS, &ok);
    if (!ok) {
      GLint length = 0;
      gl->GetProgramiv(p, GL_INFO_LOG_LENGTH, &length);
      std::string log(static_cast<size_t>(std::max(length, 1)), '\0');
      gl->GetProgramInfoLog(p, length, nullptr, log.data());
      gl->DeleteProgram(p);
      return Status(COMOCAP_ERROR_SHADER, dir + "/" + name + ".{vert,frag}: the program does not link:\n" + log);
    }
    program->id = p;
    auto loc = [&](const char* n) { return gl->GetUniformLocation(p, n); };
    program->view_projection = loc("u_view_projection");
    program->model = loc("u_model");
    program->skinned = loc("u_skinned");
    program->has_texture = loc("u_has_texture");
    program->base_color = loc("u_base_color");
    program->tint = loc("u_tint");
    program->instance_id = loc("u_instance_id");
    program->light_direction = loc("u_light_direction");
    program->base_texture = loc("u_base_texture");
    program->eye = loc("u_eye");
    program->color = loc("u_color");
    program->lit = loc("u_lit");
    program->object_id = loc("u_object_id");
    const GLuint block = gl->GetUniformBlockIndex(p, "Joints");
    if (block != GL_INVALID_INDEX) gl->UniformBlockBinding(p, block, kJointsBinding);
    return Status::ok();
  }

  void release_avatar(GpuAvatar& a) {
    for (auto& p : a.primitives) {
      gl->DeleteVertexArrays(1, &p.vao);
      gl->DeleteBuffers(1, &p.vbo);
      gl->DeleteBuffers(1, &p.ibo);
    }
    if (!a.textures.empty()) gl->DeleteTextures(static_cast<GLsizei>(a.textures.size()), a.textures.data());
    a.primitives.clear();
    a.textures.clear();
  }

  void release_framebuffer() {
    if (fbo) gl->DeleteFramebuffers(1, &fbo);
    GLuint rbs[3] = {color_rb, id_rb, depth_rb};
    for (GLuint rb : rbs)
      if (rb) gl->DeleteRenderbuffers(1, &rb);
    fbo = color_rb = id_rb = depth_rb = 0;
  }

  void make_static_geometry() {
    // Floor quad, 40 m square.
    const float s = 20.0f;
    const float floor_vertices[] = {-s, 0, -s, s, 0, -s, s, 0, s, -s, 0, s};
    const uint32_t floor_indices[] = {0, 2, 1, 0, 3, 2};
    gl->GenVertexArrays(1, &floor_vao);
    gl->BindVertexArray(floor_vao);
    gl->GenBuffers(1, &floor_vbo);
    gl->BindBuffer(GL_ARRAY_BUFFER, floor_vbo);
    gl->BufferData(GL_ARRAY_BUFFER, sizeof(floor_vertices), floor_vertices, GL_STATIC_DRAW);
    gl->GenBuffers(1, &floor_ibo);
    gl->BindBuffer(GL_ELEMENT_ARRAY_BUFFER, floor_ibo);
    gl->BufferData(GL_ELEMENT_ARRAY_BUFFER, sizeof(floor_indices), floor_indices, GL_STATIC_DRAW);
    gl->EnableVertexAttribArray(0);
    gl->VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 12, nullptr);

    // Unit sphere (position = normal), white vertex colour.
    const int rings = 12, segments = 24;
    std::vector<LineVertex> v;
    std::vector<uint32_t> idx;
    for (int r = 0; r <= rings; ++r) {
      const double phi = M_PI * r / rings;
      for (int k = 0; k <= segments; ++k) {
        const double theta = 2.0 * M_PI * k / segments;
        v.push_back({{float(std::sin(phi) * std::cos(theta)), float(std::cos(phi)), float(std::sin(phi) * std::sin(theta))},
                     {1, 1, 1, 1}});
      }
    }
    for (int r = 0; r < rings; ++r)
      for (int k = 0; k < segments; ++k) {
        const uint32_t a = r * (segments + 1) + k, b = a + segments + 1;
        idx.insert(idx.end(), {a, a + 1, b, a + 1, b + 1, b});
      }
    sphere_index_count = static_cast<GLsizei>(idx.size());
    gl->GenVertexArrays(1, &sphere_vao);
    gl->BindVertexArray(sphere_vao);
    gl->GenBuffers(1, &sphere_vbo);
    gl->BindBuffer(GL_ARRAY_BUFFER, sphere_vbo);
    gl->BufferData(GL_ARRAY_BUFFER, v.size() * sizeof(LineVertex), v.data(), GL_STATIC_DRAW);
    gl->GenBuffers(1, &sphere_ibo);
    gl->BindBuffer(GL_ELEMENT_ARRAY_BUFFER, sphere_ibo);
    gl->BufferData(GL_ELEMENT_ARRAY_BUFFER, idx.size() * 4, idx.data(), GL_STATIC_DRAW);
    gl->EnableVertexAttribArray(0);
    gl->VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(LineVertex), nullptr);
    gl->EnableVertexAttribArray(1);
    gl->VertexAttribPointer(1, 4, GL_FLOAT, GL_FALSE, sizeof(LineVertex),
                            reinterpret_cast<const void*>(offsetof(LineVertex, color)));

    // Link lines: a dynamic buffer sized once.
    gl->GenVertexArrays(1, &lines_vao);
    gl->BindVertexArray(lines_vao);
    gl->GenBuffers(1, &lines_vbo);
    gl->BindBuffer(GL_ARRAY_BUFFER, lines_vbo);
    gl->BufferData(GL_ARRAY_BUFFER, line_staging.size() * sizeof(LineVertex), nullptr, GL_DYNAMIC_DRAW);
    gl->EnableVertexAttribArray(0);
    gl->VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(LineVertex), nullptr);
    gl->EnableVertexAttribArray(1);
    gl->VertexAttribPointer(1, 4, GL_FLOAT, GL_FALSE, sizeof(LineVertex),
                            reinterpret_cast<const void*>(offsetof(LineVertex, color)));
    gl->BindVertexArray(0);
  }
};

Renderer::Renderer(GlContext& context, const RendererOptions& options)
    : context_(context), options_(options), impl_(std::make_unique<Impl>()) {
  impl_->gl = &context.gl();
}

Renderer::~Renderer() {
  if (!impl_) return;
  const GlApi& gl = *impl_->gl;
  for (auto& a : impl_->avatars) impl_->release_avatar(a);
  impl_->release_framebuffer();
  GLuint vaos[] = {impl_->floor_vao, impl_->sphere_vao, impl_->lines_vao};
  GLuint buffers[] = {impl_->floor_vbo, impl_->floor_ibo, impl_->sphere_vbo, impl_->sphere_ibo, impl_->lines_vbo,
                      impl_->joints_ubo};
  gl.DeleteVertexArrays(3, vaos);
  gl.DeleteBuffers(6, buffers);
  for (GLuint p : {impl_->avatar.id, impl_->floor.id, impl_->overlay.id})
    if (p) gl.DeleteProgram(p);
}

Status Renderer::create(GlContext& context, const RendererOptions& requested, std::unique_ptr<Renderer>* out) {
  if (out == nullptr) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "Renderer::create: out is NULL");
  if (requested.max_skins_per_frame < 1 || requested.max_markers < 0 || requested.max_links < 0)
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "Renderer::create: negative or zero capacities");
  RendererOptions options = requested;
  COMOCAP_RETURN_IF_ERROR(find_shader_dir(requested.shader_dir, &options.shader_dir));
  COMOCAP_RETURN_IF_ERROR(context.make_current());
  std::unique_ptr<Renderer> r(new Renderer(context, options));
  Impl& im = *r->impl_;
  const GlApi& gl = *im.gl;
  GLint max_block = 0;
  gl.GetIntegerv(GL_MAX_UNIFORM_BLOCK_SIZE, &max_block);
  if (max_block < kSkinSlotBytes)
    return Status(COMOCAP_ERROR_GL_CONTEXT, "GL_MAX_UNIFORM_BLOCK_SIZE " + std::to_string(max_block) +
                                                " is below the " + std::to_string(kSkinSlotBytes) + " bytes of 256 joints");
  COMOCAP_RETURN_IF_ERROR(im.link(options.shader_dir, "avatar", &im.avatar));
  COMOCAP_RETURN_IF_ERROR(im.link(options.shader_dir, "floor", &im.floor));
  COMOCAP_RETURN_IF_ERROR(im.link(options.shader_dir, "overlay", &im.overlay));

  im.joint_staging.assign(static_cast<size_t>(options.max_skins_per_frame) * kMaxJointsPerSkin * kFloatsPerJoint, 0.0f);
  im.line_staging.resize(std::max<size_t>(2, static_cast<size_t>(options.max_links) * 2));
  gl.GenBuffers(1, &im.joints_ubo);
  gl.BindBuffer(GL_UNIFORM_BUFFER, im.joints_ubo);
  gl.BufferData(GL_UNIFORM_BUFFER, options.max_skins_per_frame * kSkinSlotBytes, nullptr, GL_DYNAMIC_DRAW);
  im.make_static_geometry();
  COMOCAP_RETURN_IF_ERROR(r->resize(options.width, options.height));
  const GLenum error = gl.GetError();
  if (error != GL_NO_ERROR)
    return Status(COMOCAP_ERROR_GL_CONTEXT, "OpenGL error " + std::to_string(error) + " while setting up the renderer");
  *out = std::move(r);
  return Status::ok();
}

Status Renderer::resize(int width, int height) {
  const GlApi& gl = *impl_->gl;
  GLint max_rb = 0, max_vp[2] = {0, 0};
  gl.GetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_rb);
  gl.GetIntegerv(GL_MAX_VIEWPORT_DIMS, max_vp);
  const int limit = std::min({kMaxImageSize, int(max_rb), int(max_vp[0]), int(max_vp[1])});
  if (width < 1 || height < 1 || width > limit || height > limit)
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "image size " + std::to_string(width) + "x" + std::to_string(height) +
                                                      " is outside 1.." + std::to_string(limit) + " per side");
  if (width == width_ && height == height_ && impl_->fbo) return Status::ok();
  impl_->release_framebuffer();
  Impl& im = *impl_;
  gl.GenFramebuffers(1, &im.fbo);
  gl.BindFramebuffer(GL_FRAMEBUFFER, im.fbo);
  auto storage = [&](GLuint* rb, GLenum format, GLenum attachment) {
    gl.GenRenderbuffers(1, rb);
    gl.BindRenderbuffer(GL_RENDERBUFFER, *rb);
    gl.RenderbufferStorage(GL_RENDERBUFFER, format, width, height);
    gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, attachment, GL_RENDERBUFFER, *rb);
  };
  storage(&im.color_rb, GL_RGBA8, GL_COLOR_ATTACHMENT0);
  storage(&im.id_rb, GL_R32UI, GL_COLOR_ATTACHMENT1);
  storage(&im.depth_rb, GL_DEPTH_COMPONENT24, GL_DEPTH_ATTACHMENT);
  const GLenum status = gl.CheckFramebufferStatus(GL_FRAMEBUFFER);
  if (status != GL_FRAMEBUFFER_COMPLETE) {
    im.release_framebuffer();
    width_ = height_ = 0;
    return Status(COMOCAP_ERROR_GL_CONTEXT, "the " + std::to_string(width) + "x" + std::to_string(height) +
                                                " framebuffer is incomplete (status " + std::to_string(status) + ")");
  }
  width_ = width, height_ = height;
  im.row.resize(static_cast<size_t>(width) * 4);
  return Status::ok();
}

Status Renderer::add_avatar(const avatar::Model& model, int* id) {
  if (id == nullptr) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "add_avatar: id is NULL");
  Impl& im = *impl_;
  const GlApi& gl = *im.gl;
  const std::string& src = model.source.empty() ? std::string("avatar") : model.source;
  if (model.nodes.size() >= 0xFFFF)
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, src + ": more than 65534 nodes");
  // Validate everything before touching GL, so that a bad model leaves nothing behind.
  for (size_t t = 0; t < model.textures.size(); ++t) {
    const avatar::Texture& tex = model.textures[t];
    if (tex.width < 1 || tex.height < 1 || tex.width > kMaxImageSize || tex.height > kMaxImageSize ||
        tex.rgba.size() != static_cast<size_t>(tex.width) * tex.height * 4)
      return Status(COMOCAP_ERROR_IMAGE, src + ": texture " + std::to_string(t) + " (" + std::to_string(tex.width) +
                                             "x" + std::to_string(tex.height) + ", " + std::to_string(tex.rgba.size()) +
                                             " bytes) is not a decoded RGBA image");
  }
  for (size_t m = 0; m < model.materials.size(); ++m) {
    const int t = model.materials[m].base_color_texture;
    if (t >= static_cast<int>(model.textures.size()))
      return Status(COMOCAP_ERROR_INVALID_ARGUMENT, src + ": material " + std::to_string(m) + " uses texture " +
                                                        std::to_string(t) + " of " + std::to_string(model.textures.size()));
  }
  for (size_t s = 0; s < model.skins.size(); ++s) {
    const avatar::Skin& skin = model.skins[s];
    if (skin.joints.size() > static_cast<size_t>(kMaxJointsPerSkin))
      return Status(COMOCAP_ERROR_INVALID_ARGUMENT, src + ": skin " + std::to_string(s) + " has " +
                                                        std::to_string(skin.joints.size()) + " joints (at most 256)");
    for (int j : skin.joints)
      if (j < 0 || j >= static_cast<int>(model.nodes.size()))
        return Status(COMOCAP_ERROR_INVALID_ARGUMENT, src + ": skin " + std::to_string(s) + " names node " +
                                                          std::to_string(j) + " out of range");
  }
  for (size_t n = 0; n < model.nodes.size(); ++n) {
    const avatar::Node& node = model.nodes[n];
    if (node.mesh < 0) continue;
    if (node.mesh >= static_cast<int>(model.meshes.size()) || node.skin >= static_cast<int>(model.skins.size()))
      return Status(COMOCAP_ERROR_INVALID_ARGUMENT, src + ": node " + std::to_string(n) + " names a mesh or skin out of range");
    const avatar::Mesh& mesh = model.meshes[node.mesh];
    for (size_t p = 0; p < mesh.primitives.size(); ++p) {
      const avatar::Primitive& prim = mesh.primitives[p];
      const size_t nv = prim.positions.size();
      const std::string where = src + ": mesh " + std::to_string(node.mesh) + " primitive " + std::to_string(p);
      if ((!prim.normals.empty() && prim.normals.size() != nv) || (!prim.uvs.empty() && prim.uvs.size() != nv) ||
          (!prim.joints.empty() && prim.joints.size() != nv) || prim.weights.size() != prim.joints.size())
        return Status(COMOCAP_ERROR_INVALID_ARGUMENT, where + ": attribute arrays differ in length from the positions");
      if (prim.indices.size() % 3 != 0)
        return Status(COMOCAP_ERROR_INVALID_ARGUMENT, where + ": index count is not a multiple of 3");
      for (uint32_t i : prim.indices)
        if (i >= nv)
          return Status(COMOCAP_ERROR_INVALID_ARGUMENT, where + ": index " + std::to_string(i) + " >= " +
                                                            std::to_string(nv) + " vertices");
      if (prim.material >= static_cast<int>(model.materials.size()))
        return Status(COMOCAP_ERROR_INVALID_ARGUMENT, where + ": material out of range");
      if (node.skin >= 0 && !prim.joints.empty()) {
        const size_t nj = model.skins[node.skin].joints.size();
        for (const auto& j : prim.joints)
          for (uint16_t k : j)
            if (k >= nj)
              return Status(COMOCAP_ERROR_INVALID_ARGUMENT, where + ": joint index " + std::to_string(k) +
                                                                " >= " + std::to_string(nj) + " skin joints");
      }
    }
  }

  GpuAvatar a;
  a.source = src;
  a.materials = model.materials;
  a.node_count = model.nodes.size();
  for (size_t s = 0; s < model.skins.size(); ++s) {
    a.skin_offsets.push_back(a.skin_matrix_count);
    a.skin_sizes.push_back(model.skins[s].joints.size());
    a.skin_matrix_count += model.skins[s].joints.size();
  }
  for (const avatar::Texture& tex : model.textures) {
    GLuint t = 0;
    gl.GenTextures(1, &t);
    gl.BindTexture(GL_TEXTURE_2D, t);
    gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
    // Rows top first, as glTF's uv (0, 0) is the image's top-left: no flip needed.
    gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, tex.width, tex.height, 0, GL_RGBA, GL_UNSIGNED_BYTE, tex.rgba.data());
    gl.GenerateMipmap(GL_TEXTURE_2D);
    // Bilinear within the nearest mip level: on llvmpipe trilinear costs a second lookup per pixel.
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_NEAREST);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
    a.textures.push_back(t);
  }
  std::vector<AvatarVertex> vertices;
  std::vector<Eigen::Vector3f> computed_normals;
  for (size_t n = 0; n < model.nodes.size(); ++n) {
    const avatar::Node& node = model.nodes[n];
    if (node.mesh < 0) continue;
    for (const avatar::Primitive& prim : model.meshes[node.mesh].primitives) {
      if (prim.indices.empty()) continue;
      const bool skinned = node.skin >= 0 && !prim.joints.empty();
      vertices.resize(prim.positions.size());
      const std::vector<Eigen::Vector3f>* normals = &prim.normals;
      if (prim.normals.empty()) {
        // Area-weighted vertex normals of the faces (rest pose), so the shader needs no derivatives.
        computed_normals.assign(prim.positions.size(), Eigen::Vector3f::Zero());
        for (size_t t = 0; t + 2 < prim.indices.size(); t += 3) {
          const uint32_t i0 = prim.indices[t], i1 = prim.indices[t + 1], i2 = prim.indices[t + 2];
          const Eigen::Vector3f face = (prim.positions[i1] - prim.positions[i0]).cross(prim.positions[i2] - prim.positions[i0]);
          computed_normals[i0] += face, computed_normals[i1] += face, computed_normals[i2] += face;
        }
        for (auto& vn : computed_normals) vn = vn.norm() > 0 ? Eigen::Vector3f(vn.normalized()) : Eigen::Vector3f::UnitY();
        normals = &computed_normals;
      }
      for (size_t v = 0; v < prim.positions.size(); ++v) {
        AvatarVertex& out = vertices[v];
        std::memset(&out, 0, sizeof(out));
        for (int k = 0; k < 3; ++k) out.position[k] = prim.positions[v][k];
        for (int k = 0; k < 3; ++k) out.normal[k] = (*normals)[v][k];
        if (!prim.uvs.empty()) out.uv[0] = prim.uvs[v][0], out.uv[1] = prim.uvs[v][1];
        if (skinned) {
          // Normalised weights (all-zero weights fall back to the first joint), as pose.cpp does.
          const float sum = prim.weights[v].sum();
          for (int k = 0; k < 4; ++k) {
            out.joints[k] = prim.joints[v][k];
            out.weights[k] = sum > 0 ? prim.weights[v][k] / sum : (k == 0 ? 1.0f : 0.0f);
          }
        }
        out.node = static_cast<uint32_t>(dominant_node(model, prim, skinned ? node.skin : -1, static_cast<int>(n), v));
      }
      GpuPrimitive g;
      g.node = static_cast<int>(n);
      g.skin = skinned ? node.skin : -1;
      g.material = prim.material;
      g.has_uvs = !prim.uvs.empty();
      g.index_count = static_cast<GLsizei>(prim.indices.size());
      gl.GenVertexArrays(1, &g.vao);
      gl.BindVertexArray(g.vao);
      gl.GenBuffers(1, &g.vbo);
      gl.BindBuffer(GL_ARRAY_BUFFER, g.vbo);
      gl.BufferData(GL_ARRAY_BUFFER, vertices.size() * sizeof(AvatarVertex), vertices.data(), GL_STATIC_DRAW);
      gl.GenBuffers(1, &g.ibo);
      gl.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.ibo);
      gl.BufferData(GL_ELEMENT_ARRAY_BUFFER, prim.indices.size() * 4, prim.indices.data(), GL_STATIC_DRAW);
      const GLsizei stride = sizeof(AvatarVertex);
      auto at = [](size_t offset) { return reinterpret_cast<const void*>(offset); };
      gl.EnableVertexAttribArray(0);
      gl.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride, at(offsetof(AvatarVertex, position)));
      gl.EnableVertexAttribArray(1);
      gl.VertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride, at(offsetof(AvatarVertex, normal)));
      gl.EnableVertexAttribArray(2);
      gl.VertexAttribPointer(2, 2, GL_FLOAT, GL_FALSE, stride, at(offsetof(AvatarVertex, uv)));
      gl.EnableVertexAttribArray(3);
      gl.VertexAttribIPointer(3, 4, GL_UNSIGNED_SHORT, stride, at(offsetof(AvatarVertex, joints)));
      gl.EnableVertexAttribArray(4);
      gl.VertexAttribPointer(4, 4, GL_FLOAT, GL_FALSE, stride, at(offsetof(AvatarVertex, weights)));
      gl.EnableVertexAttribArray(5);
      gl.VertexAttribIPointer(5, 1, GL_UNSIGNED_INT, stride, at(offsetof(AvatarVertex, node)));
      gl.BindVertexArray(0);
      a.primitives.push_back(g);
      a.triangles += prim.indices.size() / 3;
      if (!skinned) a.has_rigid = true;
    }
  }
  const GLenum error = gl.GetError();
  if (error != GL_NO_ERROR) {
    im.release_avatar(a);
    return Status(COMOCAP_ERROR_GL_CONTEXT, src + ": OpenGL error " + std::to_string(error) + " while uploading");
  }
  im.avatars.push_back(std::move(a));
  *id = static_cast<int>(im.avatars.size()) - 1;
  return Status::ok();
}

size_t Renderer::triangle_count(int avatar) const {
  if (avatar < 0 || avatar >= static_cast<int>(impl_->avatars.size())) return 0;
  return impl_->avatars[avatar].triangles;
}

Status Renderer::draw(const Scene& scene) {
  Impl& im = *impl_;
  const GlApi& gl = *im.gl;
  if (!im.fbo) return Status(COMOCAP_ERROR_CALL_ORDER, "draw: the renderer has no framebuffer");
  // ---- validate the whole frame first: a rejected frame draws nothing ----
  if ((scene.avatar_count && !scene.avatars) || (scene.marker_count && !scene.markers) ||
      (scene.link_count && !scene.links))
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "draw: a NULL array with a non-zero count");
  if (scene.marker_count > static_cast<size_t>(options_.max_markers) ||
      scene.link_count > static_cast<size_t>(options_.max_links))
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "draw: " + std::to_string(scene.marker_count) + " markers / " +
                                                      std::to_string(scene.link_count) + " links exceed the renderer's capacity");
  size_t slots = 0;
  for (size_t i = 0; i < scene.avatar_count; ++i) {
    const AvatarInstance& inst = scene.avatars[i];
    if (inst.avatar < 0 || inst.avatar >= static_cast<int>(im.avatars.size()))
      return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "draw: instance " + std::to_string(i) + " names avatar " +
                                                        std::to_string(inst.avatar) + ", not added");
    const GpuAvatar& a = im.avatars[inst.avatar];
    if (inst.skin_matrix_count != a.skin_matrix_count || (a.skin_matrix_count && !inst.skin_matrices))
      return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "draw: instance " + std::to_string(i) + " (" + a.source + ") has " +
                                                        std::to_string(inst.skin_matrix_count) + " skinning matrices, the model " +
                                                        std::to_string(a.skin_matrix_count));
    if (a.has_rigid && (inst.node_world_count != a.node_count || !inst.node_world))
      return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "draw: instance " + std::to_string(i) + " (" + a.source +
                                                        ") has rigid meshes and needs " + std::to_string(a.node_count) +
                                                        " node matrices, got " + std::to_string(inst.node_world_count));
    if (!all_finite(inst.skin_matrices, inst.skin_matrix_count) || !all_finite(inst.node_world, inst.node_world_count) ||
        !inst.room_from_avatar.allFinite() || !inst.tint.allFinite())
      return Status(COMOCAP_ERROR_NOT_FINITE, "draw: instance " + std::to_string(i) + " has a NaN or infinite matrix");
    slots += a.skin_sizes.size();
  }
  if (slots > static_cast<size_t>(options_.max_skins_per_frame))
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "draw: " + std::to_string(slots) + " skins in one frame, capacity " +
                                                      std::to_string(options_.max_skins_per_frame));
  for (size_t i = 0; i < scene.marker_count; ++i)
    if (!scene.markers[i].position.allFinite() || !scene.markers[i].covariance.allFinite())
      return Status(COMOCAP_ERROR_NOT_FINITE, "draw: marker " + std::to_string(i) + " is not finite");
  for (size_t i = 0; i < scene.link_count; ++i)
    if (!scene.links[i].from.allFinite() || !scene.links[i].to.allFinite())
      return Status(COMOCAP_ERROR_NOT_FINITE, "draw: link " + std::to_string(i) + " is not finite");
  if (!scene.camera.eye.allFinite() || !scene.camera.target.allFinite() || (scene.camera.eye - scene.camera.target).norm() < 1e-6f)
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "draw: the camera's eye and target coincide or are not finite");

  // ---- upload this frame's joint matrices in one call ----
  size_t slot = 0;
  for (size_t i = 0; i < scene.avatar_count; ++i) {
    const AvatarInstance& inst = scene.avatars[i];
    const GpuAvatar& a = im.avatars[inst.avatar];
    for (size_t s = 0; s < a.skin_sizes.size(); ++s, ++slot) {
      float* out = &im.joint_staging[slot * kMaxJointsPerSkin * kFloatsPerJoint];
      const Eigen::Matrix4f* m = inst.skin_matrices + a.skin_offsets[s];
      for (size_t j = 0; j < a.skin_sizes[s]; ++j)
        for (int row = 0; row < 3; ++row)
          for (int col = 0; col < 4; ++col) *out++ = m[j](row, col);
    }
  }
  gl.BindBuffer(GL_UNIFORM_BUFFER, im.joints_ubo);
  if (slot) gl.BufferSubData(GL_UNIFORM_BUFFER, 0, slot * kSkinSlotBytes, im.joint_staging.data());

  const Eigen::Matrix4f view_projection = scene.camera.projection(float(width_) / float(height_)) * scene.camera.view();
  gl.BindFramebuffer(GL_FRAMEBUFFER, im.fbo);
  const GLenum both[2] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
  const GLenum color_only[2] = {GL_COLOR_ATTACHMENT0, GL_NONE};
  gl.DrawBuffers(2, scene.id_pass ? both : color_only);
  gl.Viewport(0, 0, width_, height_);
  gl.DepthMask(GL_TRUE);
  gl.Disable(GL_BLEND);
  const GLfloat background[4] = {0.16f, 0.17f, 0.20f, 1.0f};
  const GLfloat far_depth = 1.0f;
  const GLuint no_id[4] = {0, 0, 0, 0};
  gl.ClearBufferfv(GL_COLOR, 0, background);
  if (scene.id_pass) gl.ClearBufferuiv(GL_COLOR, 1, no_id);
  gl.ClearBufferfv(GL_DEPTH, 0, &far_depth);
  gl.Enable(GL_DEPTH_TEST);
  gl.DepthFunc(GL_LESS);

  if (scene.floor) {
    gl.Disable(GL_CULL_FACE);
    gl.UseProgram(im.floor.id);
    gl.UniformMatrix4fv(im.floor.view_projection, 1, GL_FALSE, view_projection.data());
    gl.Uniform3f(im.floor.eye, scene.camera.eye.x(), scene.camera.eye.y(), scene.camera.eye.z());
    // Push the floor back a little so that feet standing on y = 0 win the depth test.
    gl.Enable(GL_POLYGON_OFFSET_FILL);
    gl.PolygonOffset(1.0f, 1.0f);
    gl.BindVertexArray(im.floor_vao);
    gl.DrawElements(GL_TRIANGLES, 6, GL_UNSIGNED_INT, nullptr);
    gl.Disable(GL_POLYGON_OFFSET_FILL);
  }

  // ---- avatars ----
  // glTF meshes are single-sided unless a material says otherwise: cull back faces (half the work).
  gl.Enable(GL_CULL_FACE);
  gl.CullFace(GL_BACK);
  gl.UseProgram(im.avatar.id);
  gl.UniformMatrix4fv(im.avatar.view_projection, 1, GL_FALSE, view_projection.data());
  gl.Uniform3f(im.avatar.light_direction, kLightDirection.x(), kLightDirection.y(), kLightDirection.z());
  gl.Uniform1i(im.avatar.base_texture, 0);
  gl.ActiveTexture(GL_TEXTURE0);
  slot = 0;
  for (size_t i = 0; i < scene.avatar_count; ++i) {
    const AvatarInstance& inst = scene.avatars[i];
    const GpuAvatar& a = im.avatars[inst.avatar];
    const size_t first_slot = slot;
    slot += a.skin_sizes.size();
    gl.Uniform4f(im.avatar.tint, inst.tint[0], inst.tint[1], inst.tint[2], inst.tint[3]);
    gl.Uniform1ui(im.avatar.instance_id, static_cast<GLuint>(i + 1));
    int bound_skin = -1;
    for (const GpuPrimitive& p : a.primitives) {
      if (p.skin >= 0) {
        if (p.skin != bound_skin) {
          gl.BindBufferRange(GL_UNIFORM_BUFFER, kJointsBinding, im.joints_ubo,
                             static_cast<GLintptr>(first_slot + p.skin) * kSkinSlotBytes, kSkinSlotBytes);
          bound_skin = p.skin;
        }
        gl.UniformMatrix4fv(im.avatar.model, 1, GL_FALSE, inst.room_from_avatar.data());
      } else {
        const Eigen::Matrix4f m = inst.room_from_avatar * inst.node_world[p.node];
        gl.UniformMatrix4fv(im.avatar.model, 1, GL_FALSE, m.data());
      }
      gl.Uniform1i(im.avatar.skinned, p.skin >= 0 ? 1 : 0);
      const avatar::Material* mat = p.material >= 0 ? &a.materials[p.material] : nullptr;
      const Eigen::Vector4f base = mat ? mat->base_color : Eigen::Vector4f(0.8f, 0.8f, 0.8f, 1.0f);
      gl.Uniform4f(im.avatar.base_color, base[0], base[1], base[2], base[3]);
      const bool textured = mat && mat->base_color_texture >= 0 && p.has_uvs;
      gl.Uniform1i(im.avatar.has_texture, textured ? 1 : 0);
      if (textured) gl.BindTexture(GL_TEXTURE_2D, a.textures[mat->base_color_texture]);
      gl.BindVertexArray(p.vao);
      gl.DrawElements(GL_TRIANGLES, p.index_count, GL_UNSIGNED_INT, nullptr);
    }
  }

  // ---- overlays ----
  if (scene.overlays != 0) {
    gl.UseProgram(im.overlay.id);
    gl.UniformMatrix4fv(im.overlay.view_projection, 1, GL_FALSE, view_projection.data());
    gl.Uniform3f(im.overlay.light_direction, kLightDirection.x(), kLightDirection.y(), kLightDirection.z());
    if ((scene.overlays & kOverlayLinks) && scene.link_count) {
      for (size_t i = 0; i < scene.link_count; ++i) {
        const MeasurementLink& l = scene.links[i];
        const Eigen::Vector4f c = link_color(l.kind);
        LineVertex* v = &im.line_staging[2 * i];
        for (int k = 0; k < 3; ++k) v[0].position[k] = l.from[k], v[1].position[k] = l.to[k];
        for (int k = 0; k < 4; ++k) v[0].color[k] = v[1].color[k] = c[k];
      }
      gl.BindBuffer(GL_ARRAY_BUFFER, im.lines_vbo);
      gl.BufferSubData(GL_ARRAY_BUFFER, 0, scene.link_count * 2 * sizeof(LineVertex), im.line_staging.data());
      const Eigen::Matrix4f identity = Eigen::Matrix4f::Identity();
      gl.UniformMatrix4fv(im.overlay.model, 1, GL_FALSE, identity.data());
      gl.Uniform4f(im.overlay.color, 1, 1, 1, 1);
      gl.Uniform1i(im.overlay.lit, 0);
      gl.Uniform1ui(im.overlay.object_id, kOverlayIdBase | 1u);
      gl.BindVertexArray(im.lines_vao);
      gl.DrawArrays(GL_LINES, 0, static_cast<GLsizei>(scene.link_count * 2));
    }
    gl.BindVertexArray(im.sphere_vao);
    if (scene.overlays & kOverlayTransceivers) {
      gl.Uniform1i(im.overlay.lit, 1);
      gl.Uniform1ui(im.overlay.object_id, kOverlayIdBase | 2u);
      for (size_t i = 0; i < scene.marker_count; ++i) {
        const TransceiverMarker& t = scene.markers[i];
        const Eigen::Vector4f c = t.environment ? Eigen::Vector4f(0.75f, 0.75f, 0.75f, 1.0f) : user_color(t.user);
        Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
        m.topLeftCorner<3, 3>() *= (t.environment ? 2.0f : 1.0f) * scene.marker_radius;
        m.topRightCorner<3, 1>() = t.position;
        gl.UniformMatrix4fv(im.overlay.model, 1, GL_FALSE, m.data());
        gl.Uniform4f(im.overlay.color, c[0], c[1], c[2], c[3]);
        gl.DrawElements(GL_TRIANGLES, im.sphere_index_count, GL_UNSIGNED_INT, nullptr);
      }
    }
    if (scene.overlays & kOverlayEllipsoids) {
      // Translucent, after everything opaque, without writing depth.
      gl.Enable(GL_BLEND);
      gl.BlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ZERO, GL_ONE);
      gl.DepthMask(GL_FALSE);
      gl.Uniform1i(im.overlay.lit, 0);
      gl.Uniform1ui(im.overlay.object_id, kOverlayIdBase | 3u);
      for (size_t i = 0; i < scene.marker_count; ++i) {
        const TransceiverMarker& t = scene.markers[i];
        if (t.environment || t.covariance.isZero(0.0f)) continue;
        // Half-axes: the Cholesky factor L (L L^T = covariance) maps the unit sphere onto the
        // 1-sigma ellipsoid. A covariance that is not positive definite is skipped.
        const Eigen::LLT<Eigen::Matrix3f> llt(t.covariance);
        if (llt.info() != Eigen::Success) continue;
        Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
        m.topLeftCorner<3, 3>() = scene.ellipsoid_sigmas * Eigen::Matrix3f(llt.matrixL());
        m.topRightCorner<3, 1>() = t.position;
        const Eigen::Vector4f c = user_color(t.user);
        gl.UniformMatrix4fv(im.overlay.model, 1, GL_FALSE, m.data());
        gl.Uniform4f(im.overlay.color, c[0], c[1], c[2], 0.35f);
        gl.DrawElements(GL_TRIANGLES, im.sphere_index_count, GL_UNSIGNED_INT, nullptr);
      }
      gl.DepthMask(GL_TRUE);
      gl.Disable(GL_BLEND);
    }
  }
  gl.BindVertexArray(0);
  const GLenum error = gl.GetError();
  if (error != GL_NO_ERROR)
    return Status(COMOCAP_ERROR_RUNTIME_FAILURE, "draw: OpenGL error " + std::to_string(error));
  return Status::ok();
}

void Renderer::finish() { impl_->gl->Finish(); }

Status Renderer::read_color(Image* out) {
  if (out == nullptr) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "read_color: out is NULL");
  const GlApi& gl = *impl_->gl;
  const size_t bytes = static_cast<size_t>(width_) * height_ * 4;
  if (out->rgba.size() != bytes) out->rgba.resize(bytes);  // only when the size changes
  out->width = width_, out->height = height_;
  gl.Finish();
  gl.BindFramebuffer(GL_READ_FRAMEBUFFER, impl_->fbo);
  gl.ReadBuffer(GL_COLOR_ATTACHMENT0);
  gl.PixelStorei(GL_PACK_ALIGNMENT, 1);
  gl.ReadPixels(0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, out->rgba.data());
  // GL rows are bottom-up; images are top-down.
  const size_t stride = static_cast<size_t>(width_) * 4;
  uint8_t* row = impl_->row.data();
  for (int y = 0; y < height_ / 2; ++y) {
    uint8_t* a = &out->rgba[y * stride];
    uint8_t* b = &out->rgba[(height_ - 1 - y) * stride];
    std::memcpy(row, a, stride);
    std::memcpy(a, b, stride);
    std::memcpy(b, row, stride);
  }
  return Status::ok();
}

Status Renderer::read_ids(IdImage* out) {
  if (out == nullptr) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "read_ids: out is NULL");
  const GlApi& gl = *impl_->gl;
  const size_t count = static_cast<size_t>(width_) * height_;
  if (out->ids.size() != count) out->ids.resize(count);
  out->width = width_, out->height = height_;
  gl.Finish();
  gl.BindFramebuffer(GL_READ_FRAMEBUFFER, impl_->fbo);
  gl.ReadBuffer(GL_COLOR_ATTACHMENT1);
  gl.PixelStorei(GL_PACK_ALIGNMENT, 4);
  gl.ReadPixels(0, 0, width_, height_, GL_RED_INTEGER, GL_UNSIGNED_INT, out->ids.data());
  for (int y = 0; y < height_ / 2; ++y)
    std::swap_ranges(out->ids.begin() + static_cast<ptrdiff_t>(y) * width_,
                     out->ids.begin() + static_cast<ptrdiff_t>(y + 1) * width_,
                     out->ids.begin() + static_cast<ptrdiff_t>(height_ - 1 - y) * width_);
  const GLenum error = gl.GetError();
  if (error != GL_NO_ERROR) return Status(COMOCAP_ERROR_RUNTIME_FAILURE, "read_ids: OpenGL error " + std::to_string(error));
  return Status::ok();
}

void Renderer::present(int window_width, int window_height) {
  const GlApi& gl = *impl_->gl;
  // Letterbox: keep the frame's aspect ratio inside the window.
  const float scale = std::min(float(window_width) / width_, float(window_height) / height_);
  const int w = int(width_ * scale), h = int(height_ * scale);
  const int x = (window_width - w) / 2, y = (window_height - h) / 2;
  gl.BindFramebuffer(GL_READ_FRAMEBUFFER, impl_->fbo);
  gl.ReadBuffer(GL_COLOR_ATTACHMENT0);
  gl.BindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  gl.Viewport(0, 0, window_width, window_height);
  gl.ClearColor(0.05f, 0.05f, 0.06f, 1.0f);
  gl.Clear(GL_COLOR_BUFFER_BIT);
  gl.BlitFramebuffer(0, 0, width_, height_, x, y, x + w, y + h, GL_COLOR_BUFFER_BIT, GL_LINEAR);
}

}  // namespace comocap::render
