# Shared by the tracking benchmarks (sourced): one Markdown row per part from
# the summary lines vvs-track and visp_track print.
#   table_header
#   row SEQUENCE LABEL FRAMES COMMAND...   (the tracker's command line)
table_header() {
  echo "| sequence | method | frames run | part | tracked | wrong | mean x y z (mm) | mean rx ry rz (deg) | max x y z (mm) | max rx ry rz (deg) | median ms / stereo frame |"
  echo "|---|---|---|---|---|---|---|---|---|---|---|"
}
row() {  # sequence, method label, frames label, then the tracker command
  local s=$1 label=$2 frames=$3; shift 3
  local out
  if ! out=$("$@" 2>&1); then
    echo "| $s | $label | $frames | - | failed: $(echo "$out" | tail -1) | | | | | | |"
    return
  fi
  local ms
  ms=$(echo "$out" | sed -n 's/.*median \([0-9.]*\) ms.*/\1/p' | tail -1)
  echo "$out" | grep ': mean ' | while read -r line; do
    local part mean_t mean_r max_t max_r tracked wrong
    part=$(echo "$line" | sed 's/^[^ ]* \([^:]*\):.*/\1/')
    mean_t=$(echo "$line" | sed 's/.*mean \([-0-9. ]*\) mm | \([-0-9. ]*\) deg; max.*/\1/')
    mean_r=$(echo "$line" | sed 's/.*mean \([-0-9. ]*\) mm | \([-0-9. ]*\) deg; max.*/\2/')
    max_t=$(echo "$line" | sed 's/.*max \([-0-9. ]*\) mm | \([-0-9. ]*\) deg;.*/\1/')
    max_r=$(echo "$line" | sed 's/.*max \([-0-9. ]*\) mm | \([-0-9. ]*\) deg;.*/\2/')
    tracked=$(echo "$line" | sed 's/.*tracked \([0-9]*\/[0-9]*\).*/\1/')
    wrong=$(echo "$line" | sed -n 's/.*wrong \([0-9]*\).*/\1/p')
    echo "| $s | $label | $frames | $part | $tracked | ${wrong:--} | $mean_t | $mean_r | $max_t | $max_r | $ms |"
  done
}
