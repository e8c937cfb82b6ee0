// The OpenGL 3.3 core entry points the renderer uses, loaded through the context backend's own
// GetProcAddress: EGL (through libglvnd) and OSMesa (its own dispatch) cannot share one set of
// linked symbols, so nothing here links libGL.
#pragma once

#include <GL/glcorearb.h>

namespace at {

#define AT_GL_FUNCTIONS(X)                                                                              \
  X(PFNGLGETSTRINGPROC, GetString)                                                                      \
  X(PFNGLGETINTEGERVPROC, GetIntegerv)                                                                  \
  X(PFNGLGETERRORPROC, GetError)                                                                        \
  X(PFNGLVIEWPORTPROC, Viewport)                                                                        \
  X(PFNGLSCISSORPROC, Scissor)                                                                          \
  X(PFNGLCLEARCOLORPROC, ClearColor)                                                                    \
  X(PFNGLCLEARPROC, Clear)                                                                              \
  X(PFNGLENABLEPROC, Enable)                                                                            \
  X(PFNGLDISABLEPROC, Disable)                                                                          \
  X(PFNGLDEPTHFUNCPROC, DepthFunc)                                                                      \
  X(PFNGLDEPTHMASKPROC, DepthMask)                                                                      \
  X(PFNGLFRONTFACEPROC, FrontFace)                                                                      \
  X(PFNGLCULLFACEPROC, CullFace)                                                                        \
  X(PFNGLFINISHPROC, Finish)                                                                            \
  X(PFNGLPIXELSTOREIPROC, PixelStorei)                                                                  \
  X(PFNGLREADPIXELSPROC, ReadPixels)                                                                    \
  X(PFNGLREADBUFFERPROC, ReadBuffer)                                                                    \
  X(PFNGLGENFRAMEBUFFERSPROC, GenFramebuffers)                                                          \
  X(PFNGLDELETEFRAMEBUFFERSPROC, DeleteFramebuffers)                                                    \
  X(PFNGLBINDFRAMEBUFFERPROC, BindFramebuffer)                                                          \
  X(PFNGLFRAMEBUFFERRENDERBUFFERPROC, FramebufferRenderbuffer)                                          \
  X(PFNGLCHECKFRAMEBUFFERSTATUSPROC, CheckFramebufferStatus)                                            \
  X(PFNGLBLITFRAMEBUFFERPROC, BlitFramebuffer)                                                          \
  X(PFNGLGENRENDERBUFFERSPROC, GenRenderbuffers)                                                        \
  X(PFNGLDELETERENDERBUFFERSPROC, DeleteRenderbuffers)                                                  \
  X(PFNGLBINDRENDERBUFFERPROC, BindRenderbuffer)                                                        \
  X(PFNGLRENDERBUFFERSTORAGEPROC, RenderbufferStorage)                                                  \
  X(PFNGLRENDERBUFFERSTORAGEMULTISAMPLEPROC, RenderbufferStorageMultisample)                            \
  X(PFNGLGENBUFFERSPROC, GenBuffers)                                                                    \
  X(PFNGLDELETEBUFFERSPROC, DeleteBuffers)                                                              \
  X(PFNGLBINDBUFFERPROC, BindBuffer)                                                                    \
  X(PFNGLBUFFERDATAPROC, BufferData)                                                                    \
  X(PFNGLBUFFERSUBDATAPROC, BufferSubData)                                                              \
  X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays)                                                          \
  X(PFNGLDELETEVERTEXARRAYSPROC, DeleteVertexArrays)                                                    \
  X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray)                                                          \
  X(PFNGLENABLEVERTEXATTRIBARRAYPROC, EnableVertexAttribArray)                                          \
  X(PFNGLDISABLEVERTEXATTRIBARRAYPROC, DisableVertexAttribArray)                                        \
  X(PFNGLVERTEXATTRIBPOINTERPROC, VertexAttribPointer)                                                  \
  X(PFNGLVERTEXATTRIBIPOINTERPROC, VertexAttribIPointer)                                                \
  X(PFNGLGENTEXTURESPROC, GenTextures)                                                                  \
  X(PFNGLDELETETEXTURESPROC, DeleteTextures)                                                            \
  X(PFNGLBINDTEXTUREPROC, BindTexture)                                                                  \
  X(PFNGLACTIVETEXTUREPROC, ActiveTexture)                                                              \
  X(PFNGLTEXIMAGE2DPROC, TexImage2D)                                                                    \
  X(PFNGLTEXIMAGE3DPROC, TexImage3D)                                                                    \
  X(PFNGLTEXPARAMETERIPROC, TexParameteri)                                                              \
  X(PFNGLGENERATEMIPMAPPROC, GenerateMipmap)                                                            \
  X(PFNGLCREATESHADERPROC, CreateShader)                                                                \
  X(PFNGLSHADERSOURCEPROC, ShaderSource)                                                                \
  X(PFNGLCOMPILESHADERPROC, CompileShader)                                                              \
  X(PFNGLGETSHADERIVPROC, GetShaderiv)                                                                  \
  X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog)                                                        \
  X(PFNGLDELETESHADERPROC, DeleteShader)                                                                \
  X(PFNGLCREATEPROGRAMPROC, CreateProgram)                                                              \
  X(PFNGLATTACHSHADERPROC, AttachShader)                                                                \
  X(PFNGLLINKPROGRAMPROC, LinkProgram)                                                                  \
  X(PFNGLGETPROGRAMIVPROC, GetProgramiv)                                                                \
  X(PFNGLGETPROGRAMINFOLOGPROC, GetProgramInfoLog)                                                      \
  X(PFNGLDELETEPROGRAMPROC, DeleteProgram)                                                              \
  X(PFNGLUSEPROGRAMPROC, UseProgram)                                                                    \
  X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation)                                                    \
  X(PFNGLUNIFORMMATRIX4FVPROC, UniformMatrix4fv)                                                        \
  X(PFNGLUNIFORM3FVPROC, Uniform3fv)                                                                    \
  X(PFNGLUNIFORM1IPROC, Uniform1i)                                                                      \
  X(PFNGLUNIFORM1FPROC, Uniform1f)                                                                      \
  X(PFNGLUNIFORM2FPROC, Uniform2f)                                                                      \
  X(PFNGLDRAWELEMENTSPROC, DrawElements)                                                                \
  X(PFNGLDRAWARRAYSPROC, DrawArrays)                                                                    \
  X(PFNGLISBUFFERPROC, IsBuffer)                                                                        \
  X(PFNGLISTEXTUREPROC, IsTexture)

struct GlFunctions {
#define AT_GL_DECLARE(type, name) type name = nullptr;
  AT_GL_FUNCTIONS(AT_GL_DECLARE)
#undef AT_GL_DECLARE
};

}  // namespace at
