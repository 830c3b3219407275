#pragma once
// Asynchronous readback of PartRenderer targets through pixel buffer objects:
// start() queues the copy of one layer of the last render into a PBO and
// returns at once (the GPU copies while the CPU goes on: render the other
// camera, run a kernel); finish() waits on the copy's fence and hands the
// image over. A ring of `slots` persistently mapped PBOs, so several reads can
// be in flight and nothing is mapped or allocated per frame.
//
// Thread rule: the GlContext's owner only. start()/ready()/finish() allocate
// nothing once `out` has its size. A read must be finished before its slot is
// started again (start() throws when every slot is in flight).

#include <array>
#include <cstddef>

#include <epoxy/gl.h>
#include <opencv2/core.hpp>

#include "host/render/part_renderer.hpp"

namespace vvs::render {

class AsyncReadback {
 public:
  static constexpr int kMaxSlots = 8;
  AsyncReadback(GlContext& context, int max_width, int max_height, int slots = 4);
  ~AsyncReadback();
  AsyncReadback(const AsyncReadback&) = delete;
  AsyncReadback& operator=(const AsyncReadback&) = delete;

  // Queues `target` of `layer` of the renderer's last render; returns a ticket.
  int start(const PartRenderer& renderer, Target target, int layer = 0);
  // True once the copy is done (never blocks).
  bool ready(int ticket);
  // Waits for the copy (up to `timeout_ns`; throws std::runtime_error past it)
  // and copies the image into `out` (window-sized). Frees the slot.
  void finish(int ticket, cv::Mat& out, std::uint64_t timeout_ns = 1'000'000'000);

  int in_flight() const;

 private:
  struct Slot {
    GLuint buffer = 0;
    void* mapped = nullptr;
    GLsync fence = nullptr;
    int width = 0, height = 0, cv_type = 0;
    bool busy = false;
  };
  Slot& slot(int ticket, const char* who);

  GlContext& ctx_;
  std::size_t bytes_;
  int slots_;
  int next_ = 0;
  std::array<Slot, kMaxSlots> ring_{};
};

}  // namespace vvs::render
