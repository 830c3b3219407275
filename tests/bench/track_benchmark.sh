#!/usr/bin/env bash
# Tracking benchmark: the same synthetic sequences through every
# estimator in one run, as a Markdown table of mean/max error per axis,
# tracked frames and time per stereo frame.
#   tests/bench/track_benchmark.sh [BIN_DIR] [WORK_DIR] [PAPER_FRAMES]
# The paper's methods take about a second per frame on llvmpipe, so every
# method runs on the first PAPER_FRAMES frames of each sequence (default 60);
# ours and the ViSP peer (build/bin/visp_track, when ViSP was found) also run
# the whole sequences.
set -euo pipefail
bin=${1:-build/bin}
work=${2:-/tmp/vvs-track-bench}
paper_frames=${3:-60}
mkdir -p "$work"

seq() {  # name, then vvs-synth arguments
  local name=$1; shift
  [[ -f $work/$name/sequence.yaml ]] || "$bin/vvs-synth" --out "$work/$name" "$@" >/dev/null 2>&1
}
seq cd-table2 --scene cd --motion table2 --fps 25 --noise 2
seq cd-table2-fast --scene cd --motion table2-fast --fps 25 --noise 2
seq pj-static-n0 --scene plug-jack --motion static --frames 40 --noise 0
seq pj-static-n2 --scene plug-jack --motion static --frames 40 --noise 2
seq pj-static-n5 --scene plug-jack --motion static --frames 40 --noise 5
seq cd-illumination --scene cd --motion table2-fast --fps 25 --noise 2 --illumination-change
seq cd-occlusion --scene cd --motion table2-fast --fps 25 --noise 2 --occlusion

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
# shellcheck source=tests/bench/track_rows.sh
source "$here/track_rows.sh"
table_header
# Static parts from a start 2 mm / 1° off (the peer has no such option: it
# starts from the truth).
for m in ours paper-wls paper-hybrid paper-hybrid-lsq; do
  row "pj-static-n2, start 2 mm / 1° off" "$m" all "$bin/vvs-track" --sequence "$work/pj-static-n2" \
    --method "$m" --perturb 2 1 --quiet
done
for s in cd-table2 cd-table2-fast pj-static-n0 pj-static-n2 pj-static-n5 cd-illumination cd-occlusion; do
  for m in ours paper-wls paper-hybrid paper-hybrid-lsq; do
    row "$s" "$m" "$paper_frames" "$bin/vvs-track" --sequence "$work/$s" --method "$m" \
      --frames "$paper_frames" --quiet
  done
  if [[ -x $bin/visp_track ]]; then
    row "$s" visp "$paper_frames" "$bin/visp_track" --sequence "$work/$s" --frames "$paper_frames"
  fi
  row "$s" ours all "$bin/vvs-track" --sequence "$work/$s" --method ours --quiet
  if [[ -x $bin/visp_track ]]; then
    row "$s" visp all "$bin/visp_track" --sequence "$work/$s"
  fi
done
