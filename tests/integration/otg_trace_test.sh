#!/usr/bin/env bash
# vvs-otg-trace as an operator uses it: the CSV has its header, one row per
# control period, and paper mode reaches the packet's displacement at T + Δt.
set -uo pipefail
bin=${1:?usage: otg_trace_test.sh BIN_DIR}
fail=0
# Limits this packet does not reach: the paper's equations exactly.
unlimited=(--max-velocity-mm-s 1e6 --max-acceleration-mm-s2 1e9 --max-angular-velocity-deg-s 1e6
           --max-angular-acceleration-deg-s2 1e9)
out=$("$bin/vvs-otg-trace" --mode paper --dt-ms 1 --cycle-ms 10 --dp-mm 10,-4,2 --do-deg 0,0,5 \
      --arrivals-ms 0 --duration-ms 20 "${unlimited[@]}") || { echo "FAIL: exit $?"; exit 1; }
head -n1 <<< "$out" | grep -q '^t_ms,x_mm,y_mm,z_mm,rx_deg,ry_deg,rz_deg,vx_mm_s,vy_mm_s,vz_mm_s,wx_deg_s,wy_deg_s,wz_deg_s$' \
  && echo "ok: header" || { echo "FAIL: header: $(head -n1 <<< "$out")"; fail=1; }
[ "$(($(wc -l <<< "$out") - 1))" = 21 ] && echo "ok: 21 rows for 0..20 ms" || { echo "FAIL: rows"; fail=1; }
row=$(grep '^11.000,' <<< "$out")
awk -F, '{ exit !(($2-10)^2 < 1e-10 && ($3+4)^2 < 1e-10 && ($4-2)^2 < 1e-10 && ($7-5)^2 < 1e-8) }' <<< "$row" \
  && echo "ok: displacement reached at T + dt: $row" || { echo "FAIL: at 11 ms: $row"; fail=1; }
# The controller's default limits: the same packet, slowed down to 250 mm/s,
# still reaches its displacement (later) and stays on its straight path.
out=$("$bin/vvs-otg-trace" --mode paper --cycle-ms 10 --dp-mm 10,-4,2 --arrivals-ms 0 --duration-ms 400)
awk -F, 'NR > 1 { v = sqrt($8^2 + $9^2 + $10^2); if (v > vmax) vmax = v
                  d = sqrt(($2 - 10)^2 + ($3 + 4)^2 + ($4 - 2)^2); if (d < dmin || NR == 2) dmin = d }
         END { exit !(vmax <= 250 * (1 + 1e-9) && dmin < 0.2) }' <<< "$out" \
  && echo "ok: slowed to the speed limit, displacement reached" || { echo "FAIL: limited paper segment"; fail=1; }
# Project mode, late packets and per-packet displacements; bad input is refused.
"$bin/vvs-otg-trace" --mode project --arrivals-ms 0,10,25,31 --packets-mm "1,0,0;1,0,0;1,0,0;0,0,0" \
  > /dev/null && echo "ok: project mode with per-packet displacements" || { echo "FAIL: project"; fail=1; }
msg=$("$bin/vvs-otg-trace" --arrivals-ms 0,10 --packets-mm "1,0,0" 2>&1) && { echo "FAIL: accepted"; fail=1; }
grep -q "one displacement per arrival" <<< "$msg" && echo "ok: mismatched packets refused" || { echo "FAIL: $msg"; fail=1; }
msg=$("$bin/vvs-otg-trace" --arrivals-ms 10,5 2>&1) && { echo "FAIL: accepted"; fail=1; }
grep -q "must not decrease" <<< "$msg" && echo "ok: decreasing arrivals refused" || { echo "FAIL: $msg"; fail=1; }
exit $fail
