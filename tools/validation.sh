#!/usr/bin/env bash
# Regenerates the figures and numbers of docs/validation.md: both CMU kick trials of
# ../shared/data/mocap_kick retargeted onto human53, `somato distribute` with the physiological
# preset and predicted ground contact, and the plots (docs/validation/*.svg).
#
#   bash tools/validation.sh [OUT]     # OUT: scratch folder for the runs (default out/validation)
#
# Needs a built somato (bash tools/setup.sh demo) and ../shared/data next to the repository.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${SOMATO_BUILD_DIR:-$ROOT/build}"
somato="$BUILD_DIR/bin/somato"
DATA="$ROOT/../shared/data/mocap_kick/cmu_bvh"
OUT="${1:-$ROOT/out/validation}"
FIG="$ROOT/docs/validation"
[[ -x "$somato" ]] || { echo "validation: $somato not built (bash tools/setup.sh demo)" >&2; exit 1; }
[[ -d "$DATA" ]] || { echo "validation: $DATA not found" >&2; exit 1; }
mkdir -p "$OUT" "$FIG"
cd "$ROOT"
weight=715.885  # human53's body weight (N): 73.0 kg x 9.80665 m/s^2
for trial in 10_01 10_03; do
  d="$OUT/$trial"
  mkdir -p "$d"
  "$somato" motion retarget --bvh "$DATA/cmu_$trial.bvh" --map models/retarget/cmu.map.tsv \
    --model models/human53.xml --out "$d/q.sto" > "$d/retarget.log"
  "$somato" distribute --model models/human53.xml --motion "$d/q.sto" --grf predict \
    --out "$d" > "$d/distribute.log" 2>&1
  echo "== $trial"; sed -n '2,20p' "$d/summary.txt"
  "$somato" plot --sto "$d/grf.sto" --columns foot_r_fy,foot_l_fy --scale "$(awk "BEGIN { print 1 / $weight }")" \
    --labels "right foot,left foot" --ylabel "vertical force (body weights)" \
    --title "CMU $trial: predicted vertical ground reaction" --out "$FIG/grf_$trial.svg" > /dev/null
  for side in r l; do
    "$somato" plot --sto "$d/tensions.sto" --title "CMU $trial: lower-limb muscles, side $side (N)" \
      --columns "m_gluteus_maximus_2_$side,m_iliacus_1_$side,m_rectus_femoris_$side,m_vastus_lateralis_1_$side,m_biceps_femoris_caput_longum_$side,m_gastrocnemius_caput_mediale_$side,m_soleus_1_$side,m_tibialis_anterior_$side" \
      --labels "glut. max. 2,iliacus 1,rect. fem.,vast. lat. 1,bic. fem. long,gastroc. med.,soleus 1,tib. ant." \
      --ylabel "tension (N)" --out "$FIG/muscles_${trial}_$side.svg" > /dev/null
  done
  "$somato" plot --sto "$d/reserves.sto,$d/tau_grf.sto" \
    --columns "1#hip_r.wz,1#knee_r.wz,1#ankle_r.wz,1#L5_S1.wz,2#L5_S1.wz" \
    --labels "reserve hip_r,reserve knee_r,reserve ankle_r,reserve L5_S1,joint torque L5_S1" \
    --ylabel "N m" --title "CMU $trial: reserves (flexion) and the L5-S1 torque" \
    --out "$FIG/reserves_$trial.svg" > /dev/null
done
echo "validation: figures in $FIG, runs in $OUT"
