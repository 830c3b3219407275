#include "host/render/part_renderer.hpp"

#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "host/render/gl_check.hpp"

namespace vvs::render {
namespace {

const char* kVertex = R"(#version 450 core
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;
layout(location = 3) in vec4 a_color;
uniform mat4 u_projection;
uniform mat4 u_camera_T_part;
out vec3 v_camera;
out vec3 v_normal;
out vec2 v_uv;
out vec4 v_color;
void main() {
  vec4 p = u_camera_T_part * vec4(a_position, 1.0);
  v_camera = p.xyz;
  v_normal = mat3(u_camera_T_part) * a_normal;
  v_uv = a_uv;
  v_color = a_color;
  gl_Position = u_projection * p;
}
)";

// Headlight shading: a light at the camera, so intensity depends on the
// surface's angle to the viewer only (no scene lighting to model).
const char* kFragment = R"(#version 450 core
in vec3 v_camera;
in vec3 v_normal;
in vec2 v_uv;
in vec4 v_color;
uniform sampler2D u_texture;
uniform int u_mode;
uniform vec3 u_base_color;
uniform uint u_id;
layout(location = 0) out vec4 o_color;
layout(location = 1) out float o_depth;
layout(location = 2) out uint o_id;
void main() {
  vec3 albedo = u_mode == 0 ? texture(u_texture, v_uv).rgb
              : u_mode == 1 ? v_color.rgb : u_base_color;
  float shade = 0.35 + 0.65 * abs(dot(normalize(v_normal), normalize(-v_camera)));
  o_color = vec4(albedo * shade, 1.0);
  o_depth = v_camera.z;
  o_id = u_id;
}
)";

GLuint compile(GLenum kind, const char* source) {
  const GLuint s = glCreateShader(kind);
  glShaderSource(s, 1, &source, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    glDeleteShader(s);
    throw std::runtime_error(std::string("PartRenderer: shader does not compile: ") + log);
  }
  return s;
}

struct Vertex {
  float position[3], normal[3], uv[2], color[4];
};

}  // namespace

PartRenderer::PartRenderer(GlContext& context, const camera::Intrinsics& camera, double near_m,
                           double far_m)
    : ctx_(context), camera_(camera), near_m_(near_m), far_m_(far_m) {
  ctx_.require_current("PartRenderer::PartRenderer");
  const GLuint vs = compile(GL_VERTEX_SHADER, kVertex), fs = compile(GL_FRAGMENT_SHADER, kFragment);
  program_ = glCreateProgram();
  glAttachShader(program_, vs);
  glAttachShader(program_, fs);
  glLinkProgram(program_);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(program_, GL_LINK_STATUS, &ok);
  if (!ok) throw std::runtime_error("PartRenderer: shader program does not link");
  const GLsizei w = camera_.width, h = camera_.height;
  glCreateTextures(GL_TEXTURE_2D, 1, &color_);
  glTextureStorage2D(color_, 1, GL_RGBA8, w, h);
  glCreateTextures(GL_TEXTURE_2D, 1, &depth_);
  glTextureStorage2D(depth_, 1, GL_R32F, w, h);
  glCreateTextures(GL_TEXTURE_2D, 1, &mask_);
  glTextureStorage2D(mask_, 1, GL_R8UI, w, h);
  glCreateRenderbuffers(1, &zbuffer_);
  glNamedRenderbufferStorage(zbuffer_, GL_DEPTH_COMPONENT32F, w, h);
  glCreateFramebuffers(1, &fbo_);
  glNamedFramebufferTexture(fbo_, GL_COLOR_ATTACHMENT0, color_, 0);
  glNamedFramebufferTexture(fbo_, GL_COLOR_ATTACHMENT1, depth_, 0);
  glNamedFramebufferTexture(fbo_, GL_COLOR_ATTACHMENT2, mask_, 0);
  glNamedFramebufferRenderbuffer(fbo_, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, zbuffer_);
  const GLenum draw[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2};
  glNamedFramebufferDrawBuffers(fbo_, 3, draw);
  if (glCheckNamedFramebufferStatus(fbo_, GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw std::runtime_error("PartRenderer: the offscreen framebuffer is incomplete");
  gl_check("PartRenderer set-up");
}

PartRenderer::~PartRenderer() {
  if (!ctx_.is_current()) return;  // the context's owner tears GL down (thread rule)
  for (auto& m : meshes_) {
    glDeleteVertexArrays(1, &m.vao);
    glDeleteBuffers(1, &m.vbo);
    glDeleteBuffers(1, &m.ibo);
    if (m.texture) glDeleteTextures(1, &m.texture);
  }
  glDeleteFramebuffers(1, &fbo_);
  glDeleteRenderbuffers(1, &zbuffer_);
  glDeleteTextures(1, &color_);
  glDeleteTextures(1, &depth_);
  glDeleteTextures(1, &mask_);
  glDeleteProgram(program_);
}

int PartRenderer::add_part(const parts::Mesh& mesh) {
  ctx_.require_current("PartRenderer::add_part");
  if (meshes_.size() >= 254) throw std::invalid_argument("PartRenderer: at most 254 parts");
  std::vector<Vertex> v(mesh.positions.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    Vertex& x = v[i];
    for (int k = 0; k < 3; ++k) {
      x.position[k] = mesh.positions[i][k];
      x.normal[k] = mesh.normals[i][k];
    }
    for (int k = 0; k < 2; ++k) x.uv[k] = mesh.uvs.empty() ? 0.0f : mesh.uvs[i][k];
    for (int k = 0; k < 4; ++k) x.color[k] = mesh.colors.empty() ? 1.0f : mesh.colors[i][k];
  }
  GpuMesh g;
  g.indices = static_cast<GLsizei>(mesh.indices.size());
  g.base_color = mesh.base_color;
  g.mode = !mesh.texture.empty() && !mesh.uvs.empty() ? 0 : !mesh.colors.empty() ? 1 : 2;
  glCreateBuffers(1, &g.vbo);
  glNamedBufferStorage(g.vbo, static_cast<GLsizeiptr>(v.size() * sizeof(Vertex)), v.data(), 0);
  glCreateBuffers(1, &g.ibo);
  glNamedBufferStorage(g.ibo, static_cast<GLsizeiptr>(mesh.indices.size() * sizeof(std::uint32_t)),
                       mesh.indices.data(), 0);
  glCreateVertexArrays(1, &g.vao);
  glVertexArrayVertexBuffer(g.vao, 0, g.vbo, 0, sizeof(Vertex));
  glVertexArrayElementBuffer(g.vao, g.ibo);
  const GLuint offsets[] = {offsetof(Vertex, position), offsetof(Vertex, normal),
                            offsetof(Vertex, uv), offsetof(Vertex, color)};
  const GLint sizes[] = {3, 3, 2, 4};
  for (GLuint a = 0; a < 4; ++a) {
    glEnableVertexArrayAttrib(g.vao, a);
    glVertexArrayAttribFormat(g.vao, a, sizes[a], GL_FLOAT, GL_FALSE, offsets[a]);
    glVertexArrayAttribBinding(g.vao, a, 0);
  }
  if (g.mode == 0) {
    // assimp's v = 0 is the image's bottom row, GL's first uploaded row: flip.
    cv::Mat flipped;
    cv::flip(mesh.texture, flipped, 0);
    glCreateTextures(GL_TEXTURE_2D, 1, &g.texture);
    const int levels = 1 + static_cast<int>(std::log2(std::max(flipped.cols, flipped.rows)));
    glTextureStorage2D(g.texture, levels, GL_RGB8, flipped.cols, flipped.rows);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTextureSubImage2D(g.texture, 0, 0, 0, flipped.cols, flipped.rows, GL_RGB, GL_UNSIGNED_BYTE,
                        flipped.data);
    glGenerateTextureMipmap(g.texture);
    glTextureParameteri(g.texture, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
    glTextureParameteri(g.texture, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  }
  gl_check("PartRenderer::add_part");
  meshes_.push_back(g);
  return static_cast<int>(meshes_.size()) - 1;
}

void PartRenderer::render(const std::vector<SceneItem>& scene, const Window& win) {
  ctx_.require_current("PartRenderer::render");
  if (win.width <= 0 || win.height <= 0 || win.width > camera_.width || win.height > camera_.height)
    throw std::invalid_argument("PartRenderer::render: window larger than the camera image");
  last_ = win;
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glViewport(0, 0, win.width, win.height);
  glEnable(GL_SCISSOR_TEST);
  glScissor(0, 0, win.width, win.height);
  const GLfloat zero[4] = {0, 0, 0, 0};
  const GLuint zero_id[4] = {0, 0, 0, 0};
  const GLfloat far_depth = 1.0f;
  glClearNamedFramebufferfv(fbo_, GL_COLOR, 0, zero);
  glClearNamedFramebufferfv(fbo_, GL_COLOR, 1, zero);
  glClearNamedFramebufferuiv(fbo_, GL_COLOR, 2, zero_id);
  glClearNamedFramebufferfv(fbo_, GL_DEPTH, 0, &far_depth);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);
  glUseProgram(program_);
  const Eigen::Matrix4f p =
      projection(camera_.fx, camera_.fy, camera_.cx, camera_.cy, win, near_m_, far_m_);
  glProgramUniformMatrix4fv(program_, glGetUniformLocation(program_, "u_projection"), 1, GL_FALSE,
                            p.data());
  const GLint l_model = glGetUniformLocation(program_, "u_camera_T_part");
  const GLint l_mode = glGetUniformLocation(program_, "u_mode");
  const GLint l_base = glGetUniformLocation(program_, "u_base_color");
  const GLint l_id = glGetUniformLocation(program_, "u_id");
  for (const auto& item : scene) {
    if (item.part < 0 || item.part >= static_cast<int>(meshes_.size()))
      throw std::invalid_argument("PartRenderer::render: unknown part " +
                                  std::to_string(item.part));
    const GpuMesh& m = meshes_[static_cast<std::size_t>(item.part)];
    const Eigen::Matrix4f mv = item.camera_T_part.matrix().cast<float>();
    glProgramUniformMatrix4fv(program_, l_model, 1, GL_FALSE, mv.data());
    glProgramUniform1i(program_, l_mode, m.mode);
    glProgramUniform3fv(program_, l_base, 1, m.base_color.data());
    glProgramUniform1ui(program_, l_id, static_cast<GLuint>(item.part + 1));
    if (m.texture) glBindTextureUnit(0, m.texture);
    glBindVertexArray(m.vao);
    glDrawElements(GL_TRIANGLES, m.indices, GL_UNSIGNED_INT, nullptr);
  }
  glDisable(GL_SCISSOR_TEST);
  gl_check("PartRenderer::render");
}

void PartRenderer::read(GLenum attachment, GLenum format, GLenum type, cv::Mat& out, int cv_type) {
  ctx_.require_current("PartRenderer::read");
  out.create(last_.height, last_.width, cv_type);
  glNamedFramebufferReadBuffer(fbo_, attachment);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glPixelStorei(GL_PACK_ROW_LENGTH, static_cast<GLint>(out.step[0] / out.elemSize()));
  glReadPixels(0, 0, last_.width, last_.height, format, type, out.data);
  glPixelStorei(GL_PACK_ROW_LENGTH, 0);
  gl_check("glReadPixels");
}

void PartRenderer::read_color(cv::Mat& rgb) {
  read(GL_COLOR_ATTACHMENT0, GL_RGB, GL_UNSIGNED_BYTE, rgb, CV_8UC3);
}

void PartRenderer::read_intensity(cv::Mat& grey) {
  cv::Mat rgb;
  read_color(rgb);
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
}

void PartRenderer::read_depth(cv::Mat& depth_m) {
  read(GL_COLOR_ATTACHMENT1, GL_RED, GL_FLOAT, depth_m, CV_32FC1);
}

void PartRenderer::read_mask(cv::Mat& ids) {
  read(GL_COLOR_ATTACHMENT2, GL_RED_INTEGER, GL_UNSIGNED_BYTE, ids, CV_8UC1);
}

}  // namespace vvs::render
