#!/usr/bin/env bash
# vvs-kin as an operator uses it: FK and IK agree with each other, the YAML and
# URDF descriptions give the same answers, and bad input is refused clearly.
set -uo pipefail
bin=${1:?usage: kin_cli_test.sh BIN_DIR}
src=$(cd "$(dirname "$0")/../.." && pwd)
yaml="$src/hw/models/robots/iiwa14.yaml" urdf="$src/hw/models/robots/iiwa14.urdf"
fail=0
ok() { echo "ok: $*"; }
bad() { echo "FAIL: $*"; fail=1; }

fk_yaml=$("$bin/vvs-kin" --robot "$yaml" --csv fk 10 30 -20 -60 15 45 5) || bad "fk exited $?"
fk_urdf=$("$bin/vvs-kin" --robot "$urdf" --csv fk 10 30 -20 -60 15 45 5) || bad "fk (urdf) exited $?"
[ "$fk_yaml" = "$fk_urdf" ] && ok "fk: YAML and URDF agree" || bad "fk differs: $fk_yaml vs $fk_urdf"
head -n1 <<< "$fk_yaml" | grep -q '^x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg,psi_deg,branch' &&
  ok "fk csv header" || bad "fk csv header: $fk_yaml"

# Feed the FK pose and arm angle back into IK: the +-+ branch gives the joints again.
IFS=, read -r x y z r p w psi branch _ <<< "$(tail -n1 <<< "$fk_yaml")"
ik=$("$bin/vvs-kin" --robot "$yaml" --csv ik "$x" "$y" "$z" "$r" "$p" "$w" --psi "$psi") || bad "ik exited $?"
row=$(grep "^$branch," <<< "$ik")
IFS=, read -r _ status _ q1 q2 q3 q4 q5 q6 q7 _ <<< "$row"
[ "$status" = ok ] && ok "ik branch $branch solves" || bad "ik status '$status': $row"
awk -v a="$q1 $q2 $q3 $q4 $q5 $q6 $q7" 'BEGIN { split(a, q, " "); split("10 30 -20 -60 15 45 5", e, " ");
  for (i = 1; i <= 7; i++) if ((q[i] - e[i]) ^ 2 > 1e-4) exit 1 }' &&
  ok "ik recovers the joints" || bad "ik joints $q1 $q2 $q3 $q4 $q5 $q6 $q7"
[ "$(grep -c '^[+-][+-][+-],' <<< "$ik")" = 8 ] && ok "ik lists 8 branches" || bad "branches: $ik"
text=$("$bin/vvs-kin" --robot "$yaml" ik "$x" "$y" "$z" "$r" "$p" "$w" --psi "$psi")
grep -q "feasible psi_deg:" <<< "$text" && ok "ik text lists feasible arm angles" || bad "$text"

out=$("$bin/vvs-kin" --robot "$yaml" ik 3000 0 0 0 0 0 2>&1); rc=$?
[ $rc = 1 ] && grep -q unreachable <<< "$out" && ok "unreachable pose: status and exit 1" || bad "far pose rc $rc: $out"
out=$("$bin/vvs-kin" --robot /nonexistent.yaml fk 0 0 0 0 0 0 0 2>&1); rc=$?
[ $rc = 2 ] && grep -q "no such config file" <<< "$out" && ok "missing robot file" || bad "rc $rc: $out"
out=$("$bin/vvs-kin" --robot "$yaml" fk 0 0 0 2>&1); rc=$?
[ $rc != 0 ] && ok "too few joints refused" || bad "accepted 3 joints"
exit $fail
