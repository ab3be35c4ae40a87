#!/usr/bin/env bash
# Trains the bundled EuRoC calibrators of assets/calib/ from the recordings in $EUROC, choosing
# the accelerometer network's mean–variance segment `t` on validation data, never on the test
# sequence V1_01_easy:
#   1. the gyroscope network trains on V1_02_medium and keeps the checkpoint best on MH_01_easy;
#   2. for each candidate t, an accelerometer network trains on the first 90 s of MH_01_easy and
#      V1_02_medium (on the gyroscope network's output) and is scored by AVE of NN on MH_01's
#      held-out tail (90 s to the end), which no candidate trained on;
#   3. the t with the lowest validation AVE is kept; V1_01_easy is evaluated once, at the end.
# Deterministic for a seed and a thread count. Usage: assets/calib/train.sh [EUROC_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
EUROC="${1:-../shared/euroc}"
DRIFTLAB="${DRIFTLAB:-cargo run --release -q -p driftlab --}"
OUT=assets/calib
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

$DRIFTLAB train --dataset "$EUROC" --sensor gyro --train V1_02_medium --val MH_01_easy --epochs 600 --threads 1 --seed 0 --out "$work/gyro_set"

best="" best_ave=""
for t in 50 200 800; do
  mkdir -p "$work/t$t" && cp -r "$work/gyro_set/gyro" "$work/t$t/"
  $DRIFTLAB train --dataset "$EUROC" --sensor acc --train MH_01_easy,V1_02_medium --epochs 200 --threads 1 --seed 0 --segment "$t" --out "$work/t$t"
  $DRIFTLAB eval --dataset "$EUROC/MH_01_easy" --from-s 90 --calib "$work/t$t" --json "$work/val_$t.json" 2>/dev/null
  ave="$(python3 -c "import json,sys; e=json.load(open(sys.argv[1]))['sequences'][0]; print(e['velocity']['ave']['nn'])" "$work/val_$t.json")"
  python3 -c "import json,sys; v=json.load(open(sys.argv[1]))['sequences'][0]['velocity']; print('t = %s: on MH_01_easy validation tail, AVE NN %.3f (RAW %.3f) m/s, RVE 10 s NN %.3f (RAW %.3f) m/s' % (sys.argv[2], v['ave']['nn'], v['ave']['raw'], v['rve']['nn']['10'], v['rve']['raw']['10']))" "$work/val_$t.json" "$t"
  if [ -z "$best" ] || python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) < float(sys.argv[2]) else 1)" "$ave" "$best_ave"; then
    best="$t" best_ave="$ave"
  fi
done
echo "chosen on validation: t = $best (AVE $best_ave m/s)"

rm -rf "$OUT/gyro" "$OUT/acc"
cp -r "$work/gyro_set/gyro" "$OUT/gyro"
cp -r "$work/t$best/acc" "$OUT/acc"
echo "the test sequence, once:"
$DRIFTLAB eval --dataset "$EUROC/V1_01_easy" --calib "$OUT" --markdown -
