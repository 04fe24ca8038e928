// The OpenGL 3.3 core entry points the renderer uses, loaded per context through that context's
// GetProcAddress. The renderer never calls a gl* symbol directly, so libOSMesa (loaded at run time)
// and GLFW's libGL can live in one process without the link-order trap of docs/renderer.md.
#pragma once

#include <GL/glcorearb.h>

#include "core/status.hpp"

namespace comocap::render {

// X-macro: return type, name, parameter list. One line per entry point used anywhere in render/.
#define COMOCAP_GL_FUNCTIONS(X)                                                                   \
  X(const GLubyte*, GetString, (GLenum name))                                                    \
  X(void, GetIntegerv, (GLenum pname, GLint * data))                                             \
  X(GLenum, GetError, (void))                                                                    \
  X(void, Viewport, (GLint x, GLint y, GLsizei w, GLsizei h))                                    \
  X(void, ClearColor, (GLfloat r, GLfloat g, GLfloat b, GLfloat a))                              \
  X(void, Clear, (GLbitfield mask))                                                              \
  X(void, ClearBufferuiv, (GLenum buffer, GLint drawbuffer, const GLuint* value))                \
  X(void, ClearBufferfv, (GLenum buffer, GLint drawbuffer, const GLfloat* value))                \
  X(void, Enable, (GLenum cap))                                                                  \
  X(void, Disable, (GLenum cap))                                                                 \
  X(void, CullFace, (GLenum mode))                                                               \
  X(void, DepthFunc, (GLenum func))                                                              \
  X(void, DepthMask, (GLboolean flag))                                                           \
  X(void, BlendFuncSeparate, (GLenum src_rgb, GLenum dst_rgb, GLenum src_alpha, GLenum dst_alpha))\
  X(void, PolygonOffset, (GLfloat factor, GLfloat units))                                        \
  X(void, Finish, (void))                                                                        \
  X(void, PixelStorei, (GLenum pname, GLint param))                                              \
  X(void, ReadPixels, (GLint x, GLint y, GLsizei w, GLsizei h, GLenum format, GLenum type,       \
                       void* pixels))                                                            \
  X(void, DrawElements, (GLenum mode, GLsizei count, GLenum type, const void* indices))          \
  X(void, DrawArrays, (GLenum mode, GLint first, GLsizei count))                                 \
  X(void, GenVertexArrays, (GLsizei n, GLuint * arrays))                                         \
  X(void, BindVertexArray, (GLuint array))                                                       \
  X(void, DeleteVertexArrays, (GLsizei n, const GLuint* arrays))                                 \
  X(void, GenBuffers, (GLsizei n, GLuint * buffers))                                             \
  X(void, BindBuffer, (GLenum target, GLuint buffer))                                            \
  X(void, BufferData, (GLenum target, GLsizeiptr size, const void* data, GLenum usage))          \
  X(void, BufferSubData, (GLenum target, GLintptr offset, GLsizeiptr size, const void* data))    \
  X(void, DeleteBuffers, (GLsizei n, const GLuint* buffers))                                     \
  X(void, BindBufferRange, (GLenum target, GLuint index, GLuint buffer, GLintptr offset,         \
                            GLsizeiptr size))                                                    \
  X(void, VertexAttribPointer, (GLuint index, GLint size, GLenum type, GLboolean normalized,      \
                                GLsizei stride, const void* pointer))                            \
  X(void, VertexAttribIPointer, (GLuint index, GLint size, GLenum type, GLsizei stride,          \
                                 const void* pointer))                                           \
  X(void, EnableVertexAttribArray, (GLuint index))                                               \
  X(GLuint, CreateShader, (GLenum type))                                                         \
  X(void, ShaderSource, (GLuint shader, GLsizei count, const GLchar* const* string,              \
                         const GLint* length))                                                   \
  X(void, CompileShader, (GLuint shader))                                                        \
  X(void, GetShaderiv, (GLuint shader, GLenum pname, GLint * params))                            \
  X(void, GetShaderInfoLog, (GLuint shader, GLsizei size, GLsizei * length, GLchar * log))       \
  X(void, DeleteShader, (GLuint shader))                                                         \
  X(GLuint, CreateProgram, (void))                                                               \
  X(void, AttachShader, (GLuint program, GLuint shader))                                         \
  X(void, LinkProgram, (GLuint program))                                                         \
  X(void, GetProgramiv, (GLuint program, GLenum pname, GLint * params))                          \
  X(void, GetProgramInfoLog, (GLuint program, GLsizei size, GLsizei * length, GLchar * log))     \
  X(void, DeleteProgram, (GLuint program))                                                       \
  X(void, UseProgram, (GLuint program))                                                          \
  X(GLint, GetUniformLocation, (GLuint program, const GLchar* name))                             \
  X(GLuint, GetUniformBlockIndex, (GLuint program, const GLchar* name))                          \
  X(void, UniformBlockBinding, (GLuint program, GLuint block, GLuint binding))                   \
  X(void, Uniform1i, (GLint location, GLint v0))                                                 \
  X(void, Uniform1ui, (GLint location, GLuint v0))                                               \
  X(void, Uniform1f, (GLint location, GLfloat v0))                                               \
  X(void, Uniform3f, (GLint location, GLfloat v0, GLfloat v1, GLfloat v2))                       \
  X(void, Uniform4f, (GLint location, GLfloat v0, GLfloat v1, GLfloat v2, GLfloat v3))           \
  X(void, UniformMatrix4fv, (GLint location, GLsizei count, GLboolean transpose,                 \
                             const GLfloat* value))                                              \
  X(void, GenTextures, (GLsizei n, GLuint * textures))                                           \
  X(void, BindTexture, (GLenum target, GLuint texture))                                          \
  X(void, TexImage2D, (GLenum target, GLint level, GLint internalformat, GLsizei width,          \
                       GLsizei height, GLint border, GLenum format, GLenum type,                 \
                       const void* pixels))                                                      \
  X(void, TexParameteri, (GLenum target, GLenum pname, GLint param))                             \
  X(void, ActiveTexture, (GLenum texture))                                                       \
  X(void, GenerateMipmap, (GLenum target))                                                       \
  X(void, DeleteTextures, (GLsizei n, const GLuint* textures))                                   \
  X(void, GenFramebuffers, (GLsizei n, GLuint * framebuffers))                                   \
  X(void, BindFramebuffer, (GLenum target, GLuint framebuffer))                                  \
  X(void, FramebufferRenderbuffer, (GLenum target, GLenum attachment, GLenum rbtarget,           \
                                    GLuint renderbuffer))                                        \
  X(GLenum, CheckFramebufferStatus, (GLenum target))                                             \
  X(void, DeleteFramebuffers, (GLsizei n, const GLuint* framebuffers))                           \
  X(void, GenRenderbuffers, (GLsizei n, GLuint * renderbuffers))                                 \
  X(void, BindRenderbuffer, (GLenum target, GLuint renderbuffer))                                \
  X(void, RenderbufferStorage, (GLenum target, GLenum internalformat, GLsizei width,             \
                                GLsizei height))                                                 \
  X(void, DeleteRenderbuffers, (GLsizei n, const GLuint* renderbuffers))                         \
  X(void, DrawBuffers, (GLsizei n, const GLenum* bufs))                                          \
  X(void, ReadBuffer, (GLenum src))                                                              \
  X(void, BlitFramebuffer, (GLint sx0, GLint sy0, GLint sx1, GLint sy1, GLint dx0, GLint dy0,    \
                            GLint dx1, GLint dy1, GLbitfield mask, GLenum filter))

// One table per context: pointers are only valid while that context is current.
struct GlApi {
#define COMOCAP_GL_DECLARE(ret, name, params) ret(APIENTRY* name) params = nullptr;
  COMOCAP_GL_FUNCTIONS(COMOCAP_GL_DECLARE)
#undef COMOCAP_GL_DECLARE
};

using GlProcLoader = void* (*)(const char* name, void* user);

// Fills every entry through `loader`; a missing entry point is a COMOCAP_ERROR_GL_CONTEXT naming it.
Status load_gl_api(GlProcLoader loader, void* user, GlApi* out);

}  // namespace comocap::render
