#!/usr/bin/env bash
# Wake-up latency of servo-controller's 1 ms loop (bench_controller --loop-seconds,
# the real ServoCore tick on loopback drives) side by side with cyclictest at the
# same SCHED_FIFO priority and period, idle and under stress-ng load, in one run.
# Prints p50 / p99 / max of each and the ratios p99(ours)/p99(cyclictest) and
# max(ours)/max(cyclictest). Needs root (SCHED_FIFO), rt-tests and stress-ng.
# Usage: tests/bench/rt_latency.sh [BIN_DIR] [SECONDS] [PRIORITY]
set -euo pipefail
bin=${1:-build/bin}
secs=${2:-20}
prio=${3:-80}
for tool in cyclictest stress-ng; do
  command -v "$tool" > /dev/null || { echo "rt_latency: $tool missing (apt-get install rt-tests stress-ng)"; exit 2; }
done

# cyclictest's histogram (-h, 1 us bins up to 30 ms, overflows counted too):
# quantiles from it, the max from its summary line.
cyclic() {
  cyclictest -m -q -p "$prio" -i 1000 -t 1 -D "${secs}s" -h 30000 2>/dev/null | awk '
    /^[0-9]+/ { us = $1 + 0; n = $2 + 0; count[us] = n; total += n }
    /# Histogram Overflows/ { total += $4 + 0; count[30001] += $4 + 0 }
    /# Max Latencies/ { max = $4 + 0 }
    END { seen = 0; p50 = -1; p99 = -1
      for (us = 0; us <= 30001; us++) { seen += count[us]
        if (p50 < 0 && seen >= total * 0.5) p50 = us + 1
        if (p99 < 0 && seen >= total * 0.99) p99 = us + 1 }
      printf "%d %d %d %d\n", total, p50, p99, max }'
}
ours() {
  "$bin/bench_controller" --loop-seconds "$secs" --priority "$prio" | awk '/^loop:/ {
    for (i = 1; i <= NF; i++) { if ($i == "ticks") t = $(i+1); if ($i == "median") m = $(i+1);
      if ($i == "p99") p = $(i+1); if ($i == "max") x = $(i+1); if ($i == "overruns") o = $(i+1) }
    printf "%d %s %s %s %d\n", t, m, p, x, o }'
}

printf '| load | loop | samples | p50 us | p99 us | max us |\n|---|---|---|---|---|---|\n'
for load in idle stress; do
  pid=
  if [ "$load" = stress ]; then
    stress-ng --cpu 2 --io 1 --vm 1 --vm-bytes 256M --timeout "$((2 * secs + 10))s" > /dev/null 2>&1 &
    pid=$!
    sleep 2
  fi
  read -r ot om op ox oo <<< "$(ours)"
  read -r ct cm cp cx <<< "$(cyclic)"
  [ -n "$pid" ] && { kill "$pid" 2> /dev/null || true; wait "$pid" 2> /dev/null || true; }
  printf '| %s | servo-controller tick (%s overruns) | %s | %s | %s | %s |\n' "$load" "$oo" "$ot" "$om" "$op" "$ox"
  printf '| %s | cyclictest | %s | %s | %s | %s |\n' "$load" "$ct" "$cm" "$cp" "$cx"
  awk -v a="$op" -v b="$cp" -v c="$ox" -v d="$cx" -v l="$load" \
    'BEGIN { printf "| %s | ratio ours / cyclictest | | | %.2f | %.2f |\n", l, a / b, c / d }'
done
