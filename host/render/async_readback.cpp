#include "host/render/async_readback.hpp"

#include <cstring>
#include <stdexcept>
#include <string>

#include "host/render/gl_check.hpp"

namespace vvs::render {

AsyncReadback::AsyncReadback(GlContext& context, int max_width, int max_height, int slots)
    : ctx_(context),
      bytes_(static_cast<std::size_t>(max_width) * static_cast<std::size_t>(max_height) * 4),
      slots_(slots) {
  ctx_.require_current("AsyncReadback::AsyncReadback");
  if (max_width < 1 || max_height < 1 || slots < 1 || slots > kMaxSlots)
    throw std::invalid_argument("AsyncReadback: a positive size and 1.." +
                                std::to_string(kMaxSlots) + " slots");
  // Persistent, coherent mapping: after the fence the CPU sees the GPU's
  // writes without mapping or unmapping per read.
  const GLbitfield flags = GL_MAP_READ_BIT | GL_MAP_PERSISTENT_BIT | GL_MAP_COHERENT_BIT;
  for (int i = 0; i < slots_; ++i) {
    Slot& s = ring_[static_cast<std::size_t>(i)];
    glCreateBuffers(1, &s.buffer);
    glNamedBufferStorage(s.buffer, static_cast<GLsizeiptr>(bytes_), nullptr, flags);
    s.mapped = glMapNamedBufferRange(s.buffer, 0, static_cast<GLsizeiptr>(bytes_), flags);
    if (s.mapped == nullptr) throw std::runtime_error("AsyncReadback: mapping a PBO failed");
  }
  gl_check("AsyncReadback set-up");
}

AsyncReadback::~AsyncReadback() {
  if (!ctx_.is_current()) return;  // the context's owner tears GL down (thread rule)
  for (int i = 0; i < slots_; ++i) {
    Slot& s = ring_[static_cast<std::size_t>(i)];
    if (s.fence) glDeleteSync(s.fence);
    glUnmapNamedBuffer(s.buffer);
    glDeleteBuffers(1, &s.buffer);
  }
}

int AsyncReadback::start(const PartRenderer& r, Target target, int layer) {
  ctx_.require_current("AsyncReadback::start");
  if (layer < 0 || layer >= r.last_layers())
    throw std::invalid_argument("AsyncReadback::start: layer " + std::to_string(layer) +
                                " was not rendered");
  const Window& win = r.last_window();
  const PixelFormat f = pixel_format(target);
  const std::size_t bytes = static_cast<std::size_t>(win.width) *
                            static_cast<std::size_t>(win.height) *
                            static_cast<std::size_t>(CV_ELEM_SIZE(f.cv_type));
  if (bytes > bytes_)
    throw std::invalid_argument("AsyncReadback::start: the window is larger than the buffers");
  for (int tries = 0; tries < slots_; ++tries) {
    const int ticket = next_;
    next_ = (next_ + 1) % slots_;
    Slot& s = ring_[static_cast<std::size_t>(ticket)];
    if (s.busy) continue;
    s.busy = true;
    s.width = win.width;
    s.height = win.height;
    s.cv_type = f.cv_type;
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glBindBuffer(GL_PIXEL_PACK_BUFFER, s.buffer);
    glGetTextureSubImage(r.texture(target), 0, 0, 0, layer, win.width, win.height, 1, f.format,
                         f.type, static_cast<GLsizei>(bytes), nullptr);  // offset 0 into the PBO
    glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
    s.fence = glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
    glFlush();  // so that the fence is reached without a later call's help
    gl_check("AsyncReadback::start");
    return ticket;
  }
  throw std::logic_error("AsyncReadback::start: all " + std::to_string(slots_) +
                         " slots are in flight; finish() one first");
}

AsyncReadback::Slot& AsyncReadback::slot(int ticket, const char* who) {
  ctx_.require_current(who);
  if (ticket < 0 || ticket >= slots_ || !ring_[static_cast<std::size_t>(ticket)].busy)
    throw std::invalid_argument(std::string(who) + ": ticket " + std::to_string(ticket) +
                                " is not in flight");
  return ring_[static_cast<std::size_t>(ticket)];
}

bool AsyncReadback::ready(int ticket) {
  Slot& s = slot(ticket, "AsyncReadback::ready");
  GLint status = GL_UNSIGNALED;
  glGetSynciv(s.fence, GL_SYNC_STATUS, 1, nullptr, &status);
  return status == GL_SIGNALED;
}

void AsyncReadback::finish(int ticket, cv::Mat& out, std::uint64_t timeout_ns) {
  Slot& s = slot(ticket, "AsyncReadback::finish");
  const GLenum waited = glClientWaitSync(s.fence, GL_SYNC_FLUSH_COMMANDS_BIT, timeout_ns);
  if (waited == GL_TIMEOUT_EXPIRED || waited == GL_WAIT_FAILED)
    throw std::runtime_error(waited == GL_TIMEOUT_EXPIRED
                                 ? "AsyncReadback::finish: the copy did not complete in time"
                                 : "AsyncReadback::finish: glClientWaitSync failed");
  glDeleteSync(s.fence);
  s.fence = nullptr;
  s.busy = false;
  out.create(s.height, s.width, s.cv_type);
  const std::size_t row = static_cast<std::size_t>(s.width) * out.elemSize();
  const auto* src = static_cast<const unsigned char*>(s.mapped);
  for (int y = 0; y < s.height; ++y)
    std::memcpy(out.ptr(y), src + row * static_cast<std::size_t>(y), row);
}

int AsyncReadback::in_flight() const {
  int n = 0;
  for (int i = 0; i < slots_; ++i) n += ring_[static_cast<std::size_t>(i)].busy ? 1 : 0;
  return n;
}

}  // namespace vvs::render
