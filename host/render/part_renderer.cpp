#include "host/render/part_renderer.hpp"

#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "host/render/gl_check.hpp"
#include "host/render/gl_program.hpp"

namespace vvs::render {
namespace {

const char* kVertex = R"(#version 450 core
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;
layout(location = 3) in vec4 a_color;
uniform mat4 u_projection;
uniform mat4 u_camera_T_part[16];  // one per instance: instance k renders into layer k
out vec3 g_camera;
out vec3 g_normal;
out vec2 g_uv;
out vec4 g_color;
flat out int g_instance;
void main() {
  mat4 m = u_camera_T_part[gl_InstanceID];
  vec4 p = m * vec4(a_position, 1.0);
  g_camera = p.xyz;
  g_normal = mat3(m) * a_normal;
  g_uv = a_uv;
  g_color = a_color;
  g_instance = gl_InstanceID;
  gl_Position = u_projection * p;
}
)";

// Routes each instance's triangles to its own layer of the array targets
// (core GL, no extension needed).
const char* kGeometry = R"(#version 450 core
layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;
in vec3 g_camera[];
in vec3 g_normal[];
in vec2 g_uv[];
in vec4 g_color[];
flat in int g_instance[];
uniform int u_layer0;
out vec3 v_camera;
out vec3 v_normal;
out vec2 v_uv;
out vec4 v_color;
void main() {
  for (int i = 0; i < 3; ++i) {
    gl_Layer = u_layer0 + g_instance[0];
    gl_PrimitiveID = gl_PrimitiveIDIn;
    gl_Position = gl_in[i].gl_Position;
    v_camera = g_camera[i];
    v_normal = g_normal[i];
    v_uv = g_uv[i];
    v_color = g_color[i];
    EmitVertex();
  }
  EndPrimitive();
}
)";

// Shading (part_renderer.hpp, Shading): ambient + diffuse + specular (Blinn-Phong)
// for one directional light; with no direction given the light is at the
// camera (a headlight), so intensity depends on the surface's angle to the
// viewer only. Two-sided: a normal facing away is flipped.
const char* kFragment = R"(#version 450 core
in vec3 v_camera;
in vec3 v_normal;
in vec2 v_uv;
in vec4 v_color;
uniform sampler2D u_texture;
uniform int u_mode;
uniform vec3 u_base_color;
uniform uint u_id;
uniform vec3 u_light;    // towards the light, camera frame; zero: the headlight
uniform vec4 u_shading;  // ambient, diffuse, specular, shininess
layout(location = 0) out vec4 o_color;
layout(location = 1) out float o_depth;
layout(location = 2) out uint o_id;
layout(location = 3) out uint o_face;
void main() {
  vec3 albedo = u_mode == 0 ? texture(u_texture, v_uv).rgb
              : u_mode == 1 ? v_color.rgb : u_base_color;
  vec3 n = normalize(v_normal);
  vec3 v = normalize(-v_camera);
  if (dot(n, v) < 0.0) n = -n;
  vec3 l = dot(u_light, u_light) > 0.0 ? normalize(u_light) : v;
  float diffuse = max(dot(n, l), 0.0);
  float specular = diffuse > 0.0 ? pow(max(dot(n, normalize(l + v)), 0.0), u_shading.w) : 0.0;
  vec3 c = albedo * (u_shading.x + u_shading.y * diffuse) + vec3(u_shading.z * specular);
  o_color = vec4(min(c, vec3(1.0)), 1.0);
  o_depth = v_camera.z;
  o_id = u_id;
  o_face = uint(min(gl_PrimitiveID + 1, 65535));
}
)";

struct Vertex {
  float position[3], normal[3], uv[2], color[4];
};

}  // namespace

PartRenderer::PartRenderer(GlContext& context, const camera::Intrinsics& camera, int max_batch,
                           double near_m, double far_m)
    : ctx_(context), camera_(camera), max_batch_(max_batch), near_m_(near_m), far_m_(far_m) {
  ctx_.require_current("PartRenderer::PartRenderer");
  if (max_batch < 1 || max_batch > kMaxBatch)
    throw std::invalid_argument("PartRenderer: batch size must be 1.." + std::to_string(kMaxBatch));
  program_ = link_program({{GL_VERTEX_SHADER, kVertex},
                           {GL_GEOMETRY_SHADER, kGeometry},
                           {GL_FRAGMENT_SHADER, kFragment}},
                          "PartRenderer");
  // Layered targets: one layer per batch element (a single render uses layer 0).
  const GLsizei w = camera_.width, h = camera_.height, layers = max_batch;
  const GLenum formats[] = {GL_RGBA8, GL_R32F, GL_R8UI, GL_R16UI, GL_DEPTH_COMPONENT32F};
  GLuint* targets[] = {&color_, &depth_, &mask_, &face_, &zbuffer_};
  for (int i = 0; i < 5; ++i) {
    glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, targets[i]);
    glTextureStorage3D(*targets[i], 1, formats[i], w, h, layers);
    // Kernels texelFetch these; an integer texture with a LINEAR filter (the
    // default min filter is NEAREST_MIPMAP_LINEAR) is incomplete and reads 0.
    glTextureParameteri(*targets[i], GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTextureParameteri(*targets[i], GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  }
  glCreateFramebuffers(1, &fbo_);
  glNamedFramebufferTexture(fbo_, GL_COLOR_ATTACHMENT0, color_, 0);
  glNamedFramebufferTexture(fbo_, GL_COLOR_ATTACHMENT1, depth_, 0);
  glNamedFramebufferTexture(fbo_, GL_COLOR_ATTACHMENT2, mask_, 0);
  glNamedFramebufferTexture(fbo_, GL_COLOR_ATTACHMENT3, face_, 0);
  glNamedFramebufferTexture(fbo_, GL_DEPTH_ATTACHMENT, zbuffer_, 0);
  const GLenum draw[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2,
                         GL_COLOR_ATTACHMENT3};
  glNamedFramebufferDrawBuffers(fbo_, 4, draw);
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
  glDeleteTextures(1, &zbuffer_);
  glDeleteTextures(1, &color_);
  glDeleteTextures(1, &depth_);
  glDeleteTextures(1, &mask_);
  glDeleteTextures(1, &face_);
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

void PartRenderer::begin(const Window& win, int layers) {
  ctx_.require_current("PartRenderer::render");
  if (win.width <= 0 || win.height <= 0 || win.width > camera_.width || win.height > camera_.height)
    throw std::invalid_argument("PartRenderer::render: window larger than the camera image");
  last_ = win;
  layers_ = layers;
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glViewport(0, 0, win.width, win.height);
  glEnable(GL_SCISSOR_TEST);
  glScissor(0, 0, win.width, win.height);
  // Only the window of the layers in use: a framebuffer clear would clear every
  // layer of the array targets, 16 full images for one render.
  const GLubyte zero_rgba[4] = {0, 0, 0, 0};
  const GLfloat zero_f = 0.0f, far_depth = 1.0f;
  const GLubyte zero_id = 0;
  glClearTexSubImage(color_, 0, 0, 0, 0, win.width, win.height, layers, GL_RGBA, GL_UNSIGNED_BYTE,
                     zero_rgba);
  glClearTexSubImage(depth_, 0, 0, 0, 0, win.width, win.height, layers, GL_RED, GL_FLOAT, &zero_f);
  glClearTexSubImage(mask_, 0, 0, 0, 0, win.width, win.height, layers, GL_RED_INTEGER,
                     GL_UNSIGNED_BYTE, &zero_id);
  const GLushort zero_face = 0;
  glClearTexSubImage(face_, 0, 0, 0, 0, win.width, win.height, layers, GL_RED_INTEGER,
                     GL_UNSIGNED_SHORT, &zero_face);
  glClearTexSubImage(zbuffer_, 0, 0, 0, 0, win.width, win.height, layers, GL_DEPTH_COMPONENT,
                     GL_FLOAT, &far_depth);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);
  glUseProgram(program_);
  const Eigen::Matrix4f p =
      projection(camera_.fx, camera_.fy, camera_.cx, camera_.cy, win, near_m_, far_m_);
  glProgramUniformMatrix4fv(program_, glGetUniformLocation(program_, "u_projection"), 1, GL_FALSE,
                            p.data());
  const Eigen::Vector3f light = shading_.light_direction.cast<float>();
  glProgramUniform3fv(program_, glGetUniformLocation(program_, "u_light"), 1, light.data());
  glProgramUniform4f(program_, glGetUniformLocation(program_, "u_shading"),
                     static_cast<float>(shading_.ambient), static_cast<float>(shading_.diffuse),
                     static_cast<float>(shading_.specular), static_cast<float>(shading_.shininess));
}

void PartRenderer::set_shading(const Shading& shading) {
  check_shading(shading);
  shading_ = shading;
}

void PartRenderer::draw(int part, const Eigen::Isometry3d* poses, int count, int layer0) {
  if (part < 0 || part >= static_cast<int>(meshes_.size()))
    throw std::invalid_argument("PartRenderer::render: unknown part " + std::to_string(part));
  const GpuMesh& m = meshes_[static_cast<std::size_t>(part)];
  for (int k = 0; k < count; ++k)
    matrices_[static_cast<std::size_t>(k)] = poses[k].matrix().cast<float>();
  glProgramUniformMatrix4fv(program_, glGetUniformLocation(program_, "u_camera_T_part"), count,
                            GL_FALSE, matrices_[0].data());
  glProgramUniform1i(program_, glGetUniformLocation(program_, "u_layer0"), layer0);
  glProgramUniform1i(program_, glGetUniformLocation(program_, "u_mode"), m.mode);
  glProgramUniform3fv(program_, glGetUniformLocation(program_, "u_base_color"), 1,
                      m.base_color.data());
  glProgramUniform1ui(program_, glGetUniformLocation(program_, "u_id"),
                      static_cast<GLuint>(part + 1));
  if (m.texture) glBindTextureUnit(0, m.texture);
  glBindVertexArray(m.vao);
  glDrawElementsInstanced(GL_TRIANGLES, m.indices, GL_UNSIGNED_INT, nullptr, count);
}

void PartRenderer::render(const std::vector<SceneItem>& scene, const Window& win) {
  begin(win, 1);
  for (const auto& item : scene) draw(item.part, &item.camera_T_part, 1, 0);
  glDisable(GL_SCISSOR_TEST);
  gl_check("PartRenderer::render");
}

void PartRenderer::render_batch(int part, const std::vector<Eigen::Isometry3d>& poses,
                                const Window& win) {
  if (poses.empty() || static_cast<int>(poses.size()) > max_batch_)
    throw std::invalid_argument("PartRenderer::render_batch: 1.." + std::to_string(max_batch_) +
                                " poses, got " + std::to_string(poses.size()));
  begin(win, static_cast<int>(poses.size()));
  draw(part, poses.data(), static_cast<int>(poses.size()), 0);
  glDisable(GL_SCISSOR_TEST);
  gl_check("PartRenderer::render_batch");
}

PixelFormat pixel_format(Target target) {
  switch (target) {
    case Target::color:
      return {GL_RGB, GL_UNSIGNED_BYTE, CV_8UC3};
    case Target::depth:
      return {GL_RED, GL_FLOAT, CV_32FC1};
    case Target::face:
      return {GL_RED_INTEGER, GL_UNSIGNED_SHORT, CV_16UC1};
    case Target::mask:
      break;
  }
  return {GL_RED_INTEGER, GL_UNSIGNED_BYTE, CV_8UC1};
}

void PartRenderer::read(Target target, cv::Mat& out, int layer) {
  ctx_.require_current("PartRenderer::read");
  if (layer < 0 || layer >= layers_)
    throw std::invalid_argument("PartRenderer::read: layer " + std::to_string(layer) +
                                " was not rendered (" + std::to_string(layers_) + ")");
  const PixelFormat f = pixel_format(target);
  out.create(last_.height, last_.width, f.cv_type);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glPixelStorei(GL_PACK_ROW_LENGTH, static_cast<GLint>(out.step[0] / out.elemSize()));
  glGetTextureSubImage(
      texture(target), 0, 0, 0, layer, last_.width, last_.height, 1, f.format, f.type,
      static_cast<GLsizei>(out.step[0] * static_cast<std::size_t>(out.rows)), out.data);
  glPixelStorei(GL_PACK_ROW_LENGTH, 0);
  gl_check("glGetTextureSubImage");
}

void PartRenderer::read_intensity(cv::Mat& grey, int layer) {
  read_color(rgb_, layer);
  cv::cvtColor(rgb_, grey, cv::COLOR_RGB2GRAY);
}

}  // namespace vvs::render
