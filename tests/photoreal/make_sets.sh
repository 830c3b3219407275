#!/usr/bin/env bash
# The named photoreal sets (docs/sequences.md, "Photoreal sequences (Blender
# Cycles)"): vvs-synth writes the poses, render_photoreal.py re-renders the
# images with Blender Cycles.
#   tests/photoreal/make_sets.sh [BIN_DIR] [OUT_DIR] [--ci] [--only NAME...]
# BIN_DIR: where vvs-synth is (build/bin); OUT_DIR: where the sets go
# (build/photoreal). --ci: only the two tiny sets the photoreal_truth test checks.
# A set whose folder is complete (sequence.yaml) and was made by the same recipe
# and script is skipped; one interrupted is resumed. Exit 77 when blender (or numpy for its Python) is missing.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/../.." && pwd)
ci=0 only=() pos=()
while [ $# -gt 0 ]; do
  case $1 in
    --ci) ci=1 ;;
    --only) shift; only+=("${1:?--only NAME}") ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) pos+=("$1") ;;
  esac
  shift
done
bin=$(cd "${pos[0]:-$src/build/bin}" && pwd)
out=${pos[1]:-$src/build/photoreal}
mkdir -p "$out"
out=$(cd "$out" && pwd)
synth=$bin/vvs-synth
[ -x "$synth" ] || { echo "make_sets: no $synth (build it first)" >&2; exit 1; }
blender=${BLENDER:-blender}
if ! command -v "$blender" >/dev/null; then
  echo "make_sets: SKIP: blender is not installed (apt-get install blender; bringup/packages-host.txt)" >&2
  exit 77
fi
if ! "$blender" -b --factory-startup --python-exit-code 1 --python-expr "import numpy" >/dev/null 2>&1; then
  echo "make_sets: SKIP: blender's Python has no numpy (apt-get install python3-numpy)" >&2
  exit 77
fi

# name | scene | motion | source frames (0: the whole motion) | render_photoreal.py options
if [ "$ci" = 1 ]; then
  sets=(
    # 8 samples: the test checks the masks, and this keeps it near 30 s on 2 cores.
    "ci-pj-static-untextured|plug-jack|static|3|--appearance untextured --samples 8 --masks"
    "ci-pj-gripper-untextured|plug-jack|approach|26|--appearance untextured --gripper --frames 2 --every 25 --samples 8 --masks"
  )
else
  sets=(
    "pj-static-untextured|plug-jack|static|30|--appearance untextured --masks"
    "pj-static-textured|plug-jack|static|30|--appearance textured --masks"
    "pj-table2-untextured|plug-jack|table2|0|--appearance untextured --every 2 --masks"
    "pj-gripper-untextured|plug-jack|approach|0|--appearance untextured --gripper --masks"
    "cd-table2|cd|table2|0|--appearance textured --every 2 --masks"
  )
fi
fps=25
script_id=$(cksum < "$here/render_photoreal.py" | cut -d' ' -f1)

total_start=$(date +%s)
summary=()
for entry in "${sets[@]}"; do
  IFS='|' read -r name scene motion frames opts <<<"$entry"
  if [ ${#only[@]} -gt 0 ] && ! printf '%s\n' "${only[@]}" | grep -qx "$name"; then continue; fi
  dir=$out/$name
  recipe="$scene $motion fps=$fps frames=$frames $opts script=$script_id"
  if [ -f "$dir/sequence.yaml" ] && [ "$(cat "$dir/.recipe" 2>/dev/null)" = "$recipe" ]; then
    echo "make_sets: $name: complete, skipped"
    summary+=("$name: complete (skipped)")
    continue
  fi
  start=$(date +%s)
  # The poses: vvs-synth's own sequence (its images are not used; no noise).
  source=$out/.sources/$scene-$motion-$fps-$frames
  mkdir -p "$out/.sources"
  if [ ! -f "$source/sequence.yaml" ]; then
    nice -n 10 "$synth" --scene "$scene" --motion "$motion" --fps "$fps" --frames "$frames" \
      --noise 0 --out "$source" >"$out/.sources/$scene-$motion-$fps-$frames.log" 2>&1 ||
      { echo "make_sets: vvs-synth failed:" >&2; cat "$out/.sources/$scene-$motion-$fps-$frames.log" >&2; exit 1; }
  fi
  rm -f "$dir/.recipe"
  # An interrupted run of the same recipe goes on where it stopped.
  resume=
  if [ "$(cat "$dir/.recipe-started" 2>/dev/null)" = "$recipe" ]; then resume=--resume; else : >"$out/$name.log"; fi
  mkdir -p "$dir"
  echo "$recipe" >"$dir/.recipe-started"
  # shellcheck disable=SC2086  # $opts is a list of options
  if ! nice -n 10 "$blender" -b --factory-startup --python-exit-code 1 \
        --python "$here/render_photoreal.py" -- --from "$source" --out "$dir" --name "$name" \
        $opts $resume >>"$out/$name.log" 2>&1; then
    echo "make_sets: $name: render_photoreal.py failed; the end of $out/$name.log:" >&2
    tail -n 20 "$out/$name.log" >&2
    exit 1
  fi
  echo "$recipe" >"$dir/.recipe"
  rm -f "$dir/.recipe-started"
  took=$(($(date +%s) - start))
  n=$(grep -m1 '^frames:' "$dir/sequence.yaml" | awk '{print $2}')
  per=$(grep -m1 '^render_seconds_per_frame:' "$dir/look.yaml" | awk '{print $2}')
  line="$name: $n frames in ${took} s (${per} s per stereo frame)"
  echo "make_sets: $line"
  summary+=("$line")
done
echo "make_sets: done in $(($(date +%s) - total_start)) s, sets in $out:"
printf '  %s\n' "${summary[@]}"
