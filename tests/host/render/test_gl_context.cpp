// GlContext on whatever EGL this machine has (llvmpipe in CI): the context really runs
// compute and render work, the thread rule holds, and failures name the platform.
#include <array>
#include <atomic>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "host/render/gl_check.hpp"
#include "host/render/gl_context.hpp"

namespace vvs::render {
namespace {

using ::testing::HasSubstr;

GLuint compile_compute(const char* source) {
  const GLuint shader = glCreateShader(GL_COMPUTE_SHADER);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    std::array<char, 2048> log{};
    glGetShaderInfoLog(shader, static_cast<GLsizei>(log.size()), nullptr, log.data());
    glDeleteShader(shader);
    throw std::runtime_error(std::string("compute shader: ") + log.data());
  }
  const GLuint program = glCreateProgram();
  glAttachShader(program, shader);
  glLinkProgram(program);
  glDeleteShader(shader);
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (ok != GL_TRUE) {
    glDeleteProgram(program);
    throw std::runtime_error("compute program did not link");
  }
  return program;
}

// Writes gl_GlobalInvocationID.x * factor into an SSBO of n uints and reads it back.
std::vector<std::uint32_t> run_compute(std::uint32_t n, std::uint32_t factor) {
  const GLuint program = compile_compute(R"(#version 450 core
    layout(local_size_x = 64) in;
    layout(std430, binding = 0) writeonly buffer Out { uint values[]; };
    uniform uint factor;
    void main() { values[gl_GlobalInvocationID.x] = gl_GlobalInvocationID.x * factor; })");
  GLuint buffer = 0;
  glCreateBuffers(1, &buffer);
  glNamedBufferStorage(buffer, static_cast<GLsizeiptr>(n * sizeof(std::uint32_t)), nullptr,
                       GL_MAP_READ_BIT);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, buffer);
  glUseProgram(program);
  glUniform1ui(glGetUniformLocation(program, "factor"), factor);
  glDispatchCompute(n / 64, 1, 1);
  gl_check("glDispatchCompute");
  glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
  std::vector<std::uint32_t> out(n);
  glGetNamedBufferSubData(buffer, 0, static_cast<GLsizeiptr>(n * sizeof(std::uint32_t)),
                          out.data());
  gl_check("glGetNamedBufferSubData");
  glUseProgram(0);
  glDeleteBuffers(1, &buffer);
  glDeleteProgram(program);
  return out;
}

void expect_compute_works(std::uint32_t factor) {
  const auto out = run_compute(256, factor);
  ASSERT_EQ(out.size(), 256u);
  for (std::uint32_t i = 0; i < 256; ++i) ASSERT_EQ(out[i], i * factor) << "at " << i;
}

// Clears an RGBA8 framebuffer object to a known colour and reads a pixel back.
std::array<std::uint8_t, 4> clear_and_read(float r, float g, float b, float a) {
  GLuint texture = 0;
  GLuint fbo = 0;
  glCreateTextures(GL_TEXTURE_2D, 1, &texture);
  glTextureStorage2D(texture, 1, GL_RGBA8, 16, 8);
  glCreateFramebuffers(1, &fbo);
  glNamedFramebufferTexture(fbo, GL_COLOR_ATTACHMENT0, texture, 0);
  EXPECT_EQ(glCheckNamedFramebufferStatus(fbo, GL_FRAMEBUFFER), GLenum{GL_FRAMEBUFFER_COMPLETE});
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  glViewport(0, 0, 16, 8);
  glClearColor(r, g, b, a);
  glClear(GL_COLOR_BUFFER_BIT);
  std::array<std::uint8_t, 4> pixel{};
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(15, 7, 1, 1, GL_RGBA, GL_UNSIGNED_BYTE, pixel.data());
  gl_check("glReadPixels");
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glDeleteFramebuffers(1, &fbo);
  glDeleteTextures(1, &texture);
  return pixel;
}

TEST(GlContext, AutoGivesOpenGl45CoreWithCompute) {
  const GlContext context;
  const auto& info = context.info();
  EXPECT_TRUE(context.is_current());
  EXPECT_TRUE(info.platform == EglPlatform::device || info.platform == EglPlatform::surfaceless);
  EXPECT_TRUE(info.gl_major > 4 || (info.gl_major == 4 && info.gl_minor >= 5)) << info.gl_version;
  EXPECT_TRUE(info.core_profile);
  EXPECT_TRUE(info.compute_shaders);
  EXPECT_GE(info.max_compute_invocations, 1024);  // the GL 4.3 minimum
  EXPECT_FALSE(info.gl_renderer.empty());
  EXPECT_FALSE(info.gl_vendor.empty());
  EXPECT_FALSE(info.egl_vendor.empty());
  EXPECT_THAT(info.gl_version, HasSubstr("4."));
  EXPECT_THAT(describe(info), HasSubstr("GL_RENDERER: " + info.gl_renderer));
}

TEST(GlContext, ComputeShaderWritesAnSsbo) {
  const GlContext context;
  expect_compute_works(2);
}

TEST(GlContext, ClearsAFramebufferObjectToAKnownColour) {
  GlContext context;
  const auto pixel = clear_and_read(1.0f, 0.5f, 0.0f, 1.0f);
  EXPECT_EQ(pixel[0], 255);
  EXPECT_NEAR(pixel[1], 128, 1);
  EXPECT_EQ(pixel[2], 0);
  EXPECT_EQ(pixel[3], 255);
  context.finish();
}

TEST(GlContext, AnotherThreadIsRefusedByTheThreadRule) {
  GlContext context;
  std::string finish_error;
  std::string take_error;
  std::thread other([&] {
    try {
      context.finish();
    } catch (const std::logic_error& e) {
      finish_error = e.what();
    }
    try {
      context.make_current();
    } catch (const std::logic_error& e) {
      take_error = e.what();
    }
  });
  other.join();
  EXPECT_THAT(finish_error, HasSubstr("GlContext::finish"));
  EXPECT_THAT(finish_error, HasSubstr("thread rule"));
  EXPECT_THAT(take_error, HasSubstr("current on another thread"));
  EXPECT_TRUE(context.is_current());
  context.finish();  // still usable here
}

TEST(GlContext, IsHandedToAnotherThreadExplicitly) {
  GlContext context;
  context.release();
  EXPECT_FALSE(context.is_current());
  EXPECT_THROW(context.finish(), std::logic_error);  // released: nobody may use it
  std::string error;
  std::thread worker([&] {
    try {
      context.make_current();
      const auto out = run_compute(256, 3);
      if (out[255] != 255u * 3u) error = "wrong compute result on the worker";
      context.release();
    } catch (const std::exception& e) {
      error = e.what();
    }
  });
  worker.join();
  EXPECT_EQ(error, "");
  context.make_current();
  expect_compute_works(5);
}

TEST(GlContext, OneThreadHoldsOneContext) {
  GlContext context;
  try {
    GlContext second;
    FAIL() << "a second context on one thread was accepted";
  } catch (const std::logic_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("already holds another GlContext"));
  }
  expect_compute_works(2);
}

TEST(GlContext, SurfacelessWorksWhenAskedFor) {
  GlContextOptions options;
  options.platform = EglPlatform::surfaceless;
  const GlContext context(options);
  EXPECT_EQ(context.info().platform, EglPlatform::surfaceless);
  EXPECT_EQ(context.info().device_index, -1);
  expect_compute_works(2);
}

TEST(GlContext, DeviceWorksOrNamesThePlatform) {
  GlContextOptions options;
  options.platform = EglPlatform::device;
  try {
    const GlContext context(options);
    EXPECT_EQ(context.info().platform, EglPlatform::device);
    EXPECT_GE(context.info().device_index, 0);
    EXPECT_LT(context.info().device_index, context.info().device_count);
    expect_compute_works(2);
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("EGL device platform (EGL_EXT_platform_device)"));
  }
}

TEST(GlContext, DeviceIndexOutOfRangeIsNamed) {
  GlContextOptions options;
  options.platform = EglPlatform::device;
  options.device_index = 4096;
  try {
    const GlContext context(options);
    FAIL() << "device 4096 was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("EGL device platform"));
    // Either there is no device platform at all, or the index is named as out of range.
    const std::string what = e.what();
    if (what.find("lacks") == std::string::npos &&
        what.find("no EGL devices") == std::string::npos) {
      EXPECT_THAT(what, HasSubstr("device index 4096 out of range"));
    }
  }
}

TEST(GlContext, DeviceIndexWithSurfacelessIsRefused) {
  GlContextOptions options;
  options.platform = EglPlatform::surfaceless;
  options.device_index = 0;
  EXPECT_THROW(GlContext{options}, std::invalid_argument);
}

TEST(GlContext, TwoContextsOnePerThreadBothWork) {
  std::atomic<int> ready{0};
  std::array<std::string, 2> errors;
  std::array<std::uint32_t, 2> last{};
  const auto work = [&](int k) {
    try {
      GlContextOptions options;
      options.platform = k == 0 ? EglPlatform::automatic : EglPlatform::surfaceless;
      GlContext context(options);
      ready.fetch_add(1);
      while (ready.load() < 2) std::this_thread::yield();  // both alive at once
      const auto factor = static_cast<std::uint32_t>(k + 7);
      for (int round = 0; round < 3; ++round) {
        const auto out = run_compute(256, factor);
        for (std::uint32_t i = 0; i < 256; ++i)
          if (out[i] != i * factor) throw std::runtime_error("wrong value at " + std::to_string(i));
        last[static_cast<std::size_t>(k)] = out[255];
        const auto pixel = clear_and_read(0.0f, 1.0f, k == 0 ? 0.0f : 1.0f, 1.0f);
        if (pixel[2] != (k == 0 ? 0 : 255)) throw std::runtime_error("wrong colour");
      }
    } catch (const std::exception& e) {
      errors[static_cast<std::size_t>(k)] = e.what();
      ready.fetch_add(1);
    }
  };
  std::thread a(work, 0);
  std::thread b(work, 1);
  a.join();
  b.join();
  EXPECT_EQ(errors[0], "");
  EXPECT_EQ(errors[1], "");
  EXPECT_EQ(last[0], 255u * 7u);
  EXPECT_EQ(last[1], 255u * 8u);
}

// Two contexts may share one EGL display: destroying one must not terminate it under the
// other.
TEST(GlContext, DestroyingOneContextLeavesTheOtherWorking) {
  GlContextOptions options;
  options.platform = EglPlatform::surfaceless;
  GlContext kept(options);
  std::string error;
  std::thread other([&] {
    try {
      GlContext gone(options);
      expect_compute_works(2);
    } catch (const std::exception& e) {
      error = e.what();
    }
  });
  other.join();
  EXPECT_EQ(error, "");
  expect_compute_works(9);
  kept.release();
  kept.make_current();
  expect_compute_works(4);
}

TEST(GlCheck, NamesTheCallAndTheError) {
  const GlContext context;
  glEnable(0xDEAD);  // not a capability: GL_INVALID_ENUM
  try {
    gl_check("glEnable");
    FAIL() << "the GL error was not reported";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "glEnable failed: GL_INVALID_ENUM");
  }
  EXPECT_NO_THROW(gl_check("glGetError"));  // drained
}

TEST(GlCheck, DebugOutputReachesAUserSink) {
  GlContextOptions options;
  options.debug_context = true;
  GlContext context(options);
  EXPECT_TRUE(context.info().debug_context);
  std::vector<GlDebugMessage> seen;
  std::vector<std::string> texts;
  context.enable_debug_output([&](const GlDebugMessage& m) {
    seen.push_back(m);
    texts.emplace_back(m.text);
  });
  glEnable(0xDEAD);
  glGetError();
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.front().type, GLenum{GL_DEBUG_TYPE_ERROR});
  EXPECT_EQ(gl_debug_type_name(seen.front().type), "GL_DEBUG_TYPE_ERROR");
  EXPECT_FALSE(texts.front().empty());
  context.disable_debug_output();
  seen.clear();
  glEnable(0xDEAD);
  glGetError();
  EXPECT_TRUE(seen.empty());
  std::thread other([&] { EXPECT_THROW(context.enable_debug_output(), std::logic_error); });
  other.join();
}

TEST(GlContextOptions, PlatformNamesParseStrictly) {
  EXPECT_EQ(parse_egl_platform("auto"), EglPlatform::automatic);
  EXPECT_EQ(parse_egl_platform("device"), EglPlatform::device);
  EXPECT_EQ(parse_egl_platform("surfaceless"), EglPlatform::surfaceless);
  try {
    parse_egl_platform("x11");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("expected auto, device or surfaceless"));
  }
  EXPECT_EQ(to_string(EglPlatform::surfaceless), "surfaceless");
}

}  // namespace
}  // namespace vvs::render
