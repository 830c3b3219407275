#pragma once
// Stage 2 of the GPU reductions (SSD, normal equations): stage 1 of a kernel
// writes, per layer, `runs` partials of `components` floats each (layout
// [layer][run][component]); this adds them per layer and component in double,
// one work group per layer, and reads the layers x components sums back.
// `components` is a power of two from 1 to 256 (the work group is 256 wide:
// 256 / components lanes per component, then a tree over the lanes).
// Thread rule: the GlContext's owner only. run() allocates nothing.

#include <epoxy/gl.h>

#include "host/render/gl_context.hpp"

namespace vvs::render {

class PartialSums {
 public:
  PartialSums(GlContext& context, int components, int max_layers);
  ~PartialSums();
  PartialSums(const PartialSums&) = delete;
  PartialSums& operator=(const PartialSums&) = delete;

  // `partials`: the stage-1 buffer (its writes made visible by a shader-storage
  // barrier, which run() issues). `sums` receives layers x components doubles.
  void run(GLuint partials, int runs, int layers, double* sums);

 private:
  GlContext& ctx_;
  int components_, max_layers_;
  GLuint program_ = 0, result_ = 0;
};

}  // namespace vvs::render
