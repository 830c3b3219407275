#!/usr/bin/env bash
# Tracking on images our renderer never drew: every photoreal set
# (tests/photoreal/make_sets.sh, Blender Cycles) through ours, ViSP 3.5's stereo
# model-based tracker with moving edges alone and with edges + KLT (when
# visp_track was built), and the paper's WLS on the first PAPER_FRAMES frames,
# one Markdown table, all in one run on this machine.
#   tests/bench/photoreal_benchmark.sh [BIN_DIR] [SETS_DIR] [PAPER_FRAMES]
# SETS_DIR holds the sets (default build/photoreal); sets missing there are
# skipped (make them with make_sets.sh first: about 18 s per stereo frame here).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
bin=${1:-build/bin}
sets=${2:-build/photoreal}
paper_frames=${3:-10}
# shellcheck source=tests/bench/track_rows.sh
source "$here/track_rows.sh"

table_header
for dir in "$sets"/*/; do
  s=$(basename "$dir")
  [[ -f $dir/sequence.yaml && -f $dir/look.yaml ]] || continue
  row "$s" ours all "$bin/vvs-track" --sequence "$dir" --method ours --quiet
  if [[ -x $bin/visp_track ]]; then
    row "$s" "visp edge" all "$bin/visp_track" --sequence "$dir" --features edge
    row "$s" "visp edge+klt" all "$bin/visp_track" --sequence "$dir" --features edge+klt
  fi
  if [[ $paper_frames -gt 0 ]]; then
    row "$s" ours "$paper_frames" "$bin/vvs-track" --sequence "$dir" --method ours \
      --frames "$paper_frames" --quiet
    row "$s" paper-wls "$paper_frames" "$bin/vvs-track" --sequence "$dir" --method paper-wls \
      --frames "$paper_frames" --quiet
  fi
done
