#!/usr/bin/env bash
# Does the network beat a static calibration? Trains every calibrator of the README's comparison
# on the same real data, chooses what there is to choose on validation data only, and evaluates
# the held-out V1_01_easy once, at the end:
#   1. static fits, pure Rust: `bias` and `affine` of both sensors, on V1_02_medium's 40 s (the
#      room and power-on of V1_01) and on MH_01_easy's first 90 s with V1_02_medium;
#   2. networks as the bundled ones (gyroscope on V1_02_medium, checkpoint chosen on MH_01_easy;
#      accelerometer on MH_01_easy's first 90 s and V1_02_medium, checkpoint chosen on MH_01's
#      tail, reading the gyroscope network of its seed), seeds 0-4, started from the papers'
#      initialisation and from the static fit (the residual network: the affine fit for the
#      gyroscope, the bias fit for the accelerometer, whose affine fit these data refuse);
#   3. which start to keep is chosen by validation alone: the ensembles' median over seeds of AOE
#      on MH_01_easy (gyroscope) and of AVE on MH_01's tail from 90 s (accelerometer);
#   4. V1_01_easy, once, with every calibrator side by side.
# Deterministic for the seeds and one libtorch thread per training; the two starts train side by
# side. Usage: assets/calib/compare.sh [EUROC_DIR] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
EUROC="${1:-../shared/euroc}"
OUT="${2:-compare}"
DRIFTLAB="${DRIFTLAB:-cargo run --release -q -p driftlab --}"
SEEDS="${SEEDS:-0-4}"
mkdir -p "$OUT"

for sensor in gyro acc; do
  for model in bias affine; do
    $DRIFTLAB train --dataset "$EUROC" --sensor "$sensor" --model "$model" --train V1_02_medium --out "$OUT/${model}_v1_02" \
      || echo "$model $sensor on V1_02_medium refused (above)"
    $DRIFTLAB train --dataset "$EUROC" --sensor "$sensor" --model "$model" --train MH_01_easy,V1_02_medium --out "$OUT/${model}_mh_01_v1_02" \
      || echo "$model $sensor on MH_01_easy and V1_02_medium refused (above)"
  done
done

nets() { # $1: folder, $2: gyroscope start, $3: accelerometer start
  $DRIFTLAB train --dataset "$EUROC" --sensor gyro --train V1_02_medium --val MH_01_easy --epochs 600 --threads 1 --seeds "$SEEDS" --init "$2" --out "$OUT/$1"
  $DRIFTLAB train --dataset "$EUROC" --sensor acc --train MH_01_easy,V1_02_medium --epochs 200 --threads 1 --seeds "$SEEDS" --init "$3" --out "$OUT/$1"
}
# The accelerometer's affine fit is refused on these data (its vibration exceeds its motion on
# every axis, step 1 says so): its residual network starts from the bias fit.
nets net_identity identity identity > "$OUT/net_identity.log" 2>&1 &
nets net_static affine bias > "$OUT/net_static.log" 2>&1
wait

# Validation only: MH_01_easy whole for the gyroscope (its checkpoints' validation sequence), its
# tail for the accelerometer (which trained on its first 90 s).
$DRIFTLAB eval --dataset "$EUROC/MH_01_easy" --calib "$OUT/net_identity" --calib "$OUT/net_static" --json "$OUT/val_gyro.json"
$DRIFTLAB eval --dataset "$EUROC/MH_01_easy" --from-s 90 --calib "$OUT/net_identity" --calib "$OUT/net_static" --json "$OUT/val_acc.json"
python3 - "$OUT" <<'EOF'
import json, sys
out = sys.argv[1]
def central(m):
    return m if isinstance(m, (int, float)) else m["median"]
g = json.load(open(f"{out}/val_gyro.json"))["sequences"][0]["calibrated"]
a = json.load(open(f"{out}/val_acc.json"))["sequences"][0]["calibrated"]
for what, table, key in [("gyro AOE on MH_01_easy [deg]", g, "aoe_deg"), ("acc AVE on MH_01_easy from 90 s [m/s]", a, "ave")]:
    scores = {name: central(c[key]) for name, c in table.items()}
    best = min(scores, key=scores.get)
    print(f"validation, {what}: " + ", ".join(f"{n} {v:.3f}" for n, v in scores.items()) + f"; kept: {best}")
EOF

echo "held out, once: V1_01_easy"
$DRIFTLAB eval --dataset "$EUROC/V1_01_easy" \
  --calib "bias V1_02=$OUT/bias_v1_02" --calib "affine V1_02=$OUT/affine_v1_02" \
  --calib "bias MH_01+V1_02=$OUT/bias_mh_01_v1_02" --calib "affine MH_01+V1_02=$OUT/affine_mh_01_v1_02" \
  --calib "net=$OUT/net_identity" --calib "net from static=$OUT/net_static" --calib "bundled=assets/calib" \
  --json "$OUT/v1_01.json" --markdown "$OUT/v1_01.md"
