#!/usr/bin/env bash
# Regenerates the figures and numbers of docs/validation.md: both CMU kick trials of
# ../shared/data/mocap_kick retargeted onto human53, `somato distribute` with the physiological
# preset and predicted ground contact, OpenSim's walking trial (subject01 of
# ../shared/data/opensim/gait2392_pipeline: scaled human53, IK, inverse dynamics with its force
# plates, predicted ground contact), and the plots (docs/validation/*.svg).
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

# OpenSim's walking trial (treadmill, belt at 1.13 m/s backwards: the median X velocity of the
# toe-tip markers in stance, as tests/integration/test_opensim_walk.cpp measures it).
W="$ROOT/../shared/data/opensim/gait2392_pipeline"
map=models/markers/opensim_gait.map.tsv
d="$OUT/opensim_walk"
mkdir -p "$d"
"$somato" model scale --model models/human53.xml --mass 72.6 --height 1.80 \
  --static "$W/subject01_walk1.trc" --frames 0:10 --map "$map" \
  --setup models/scale/opensim_gait.scale.tsv --out "$d/subject01.xml" > "$d/scale.log" 2>&1
"$somato" ik --model "$d/subject01.xml" --markers "$W/subject01_walk1.trc" --marker-map "$map" \
  --out "$d/ik" > "$d/ik.log" 2>&1
"$somato" inverse-dynamics --model "$d/subject01.xml" --motion "$d/ik/coordinates.sto" \
  --external-loads "$W/subject01_walk1_grf.xml" --grf "$W/subject01_walk1_grf.mot" \
  --body-map calcn_r=foot_r,calcn_l=foot_l --out "$d/id" > "$d/id.log" 2>&1
"$somato" distribute --model "$d/subject01.xml" --motion "$d/ik/coordinates.sto" --grf predict \
  --floor-velocity -1.13,0,0 --out "$d/grf" > "$d/distribute.log" 2>&1
echo "== OpenSim walk"; sed -n '2,20p' "$d/grf/summary.txt"
# The somatosensory outputs with the force plates, and standing still in the default pose
# (predicted contact): joint contact forces against instrumented implants and discs.
"$somato" distribute --model "$d/subject01.xml" --motion "$d/ik/coordinates.sto" \
  --external-loads "$W/subject01_walk1_grf.xml" --grf "$W/subject01_walk1_grf.mot" \
  --body-map calcn_r=foot_r,calcn_l=foot_l --out "$d/plates" > "$d/plates.log" 2>&1
awk -F'\t' 'BEGIN { OFS = "\t" } /^time/ { print "standing: the default pose (rad, m)";
  print "version=1"; print "nRows=51"; print "nColumns=" NF; print "inDegrees=no";
  print "endheader"; print; for (f = 0; f < 51; ++f) { row = f * 0.02;
  for (c = 2; c <= NF; ++c) row = row OFS 0; print row }; exit }' \
  "$d/ik/coordinates.sto" > "$d/standing.sto"
"$somato" distribute --model "$d/subject01.xml" --motion "$d/standing.sto" --grf predict \
  --out "$d/standing" > "$d/standing.log" 2>&1
echo "== OpenSim walk, plates"; grep "joint contact" "$d/plates/summary.txt"
echo "== standing"; grep "joint contact" "$d/standing/summary.txt"
for j in hip:hip_flexion knee:knee_angle ankle:ankle_angle; do
  ours=${j%%:*} theirs=${j##*:}
  "$somato" plot --sto "$d/id/tau.sto,$W/InverseDynamicsOutput.sto" \
    --columns "1#${ours}_r.wz,2#${theirs}_r_moment,1#${ours}_l.wz,2#${theirs}_l_moment" \
    --labels "human53 right,OpenSim gait2392 right,human53 left,OpenSim gait2392 left" \
    --time 0.4:1.6 --ylabel "N m" --title "OpenSim walk: $ours flexion moment (+ = $theirs +)" \
    --out "$FIG/walk_${ours}_moment.svg" > /dev/null
done
walk_weight=$(sed -n 's/.*body weights (\([0-9.]*\) N).*/\1/p' "$d/grf/summary.txt" | head -1)
"$somato" plot --sto "$d/grf/grf.sto,$W/subject01_walk1_grf.mot" \
  --columns "1#foot_r_fy,2#ground_force_vy,1#foot_l_fy,2#1_ground_force_vy" \
  --scale "$(awk "BEGIN { print 1 / $walk_weight }")" \
  --labels "predicted right,plate right,predicted left,plate left" \
  --time 0.4:1.6 --ylabel "vertical force (body weights)" \
  --title "OpenSim walk: predicted and measured vertical ground reaction" \
  --out "$FIG/walk_grf.svg" > /dev/null
"$somato" plot --sto "$d/plates/joint_contact.sto" \
  --columns hip_r_contact_N,hip_l_contact_N,knee_r_contact_N,knee_l_contact_N \
  --scale "$(awk "BEGIN { print 1 / $walk_weight }")" \
  --labels "hip right,hip left,knee right,knee left" --time 0.4:1.6 \
  --ylabel "force across the joint (body weights)" \
  --title "OpenSim walk: hip and knee contact force (reaction + cartilages)" \
  --out "$FIG/walk_joint_contact.svg" > /dev/null
"$somato" model picture --model "$d/subject01.xml" --pose "$d/ik/coordinates.sto" --frame 50 \
  --markers "$W/subject01_walk1.trc" --marker-map "$map" \
  --title "subject01 (scaled human53) and the trial's markers, frame 50" \
  --out "$FIG/walk_markers.svg" > /dev/null
echo "validation: figures in $FIG, runs in $OUT"
