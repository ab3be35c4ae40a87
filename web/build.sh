#!/usr/bin/env bash
# Builds the browser version of driftlab into web/dist/: index.html, driftlab.js, driftlab_bg.wasm,
# and calib/ (the bundled networks' weights).
#
# The same app as the desktop, compiled to WebAssembly without feature `rerun` (the Rerun SDK
# does not exist in a browser); the calibrator networks run in it as natively, in pure Rust
# (training, which needs libtorch, is the desktop's). Idempotent: installs the wasm32 target
# and wasm-bindgen-cli (at exactly the version of the wasm-bindgen crate in Cargo.lock, into
# .tools/wasm-bindgen) only when missing. Compiled output goes to CARGO_TARGET_DIR when set.
#
# Environment:
#   CARGO_TARGET_DIR   where cargo builds (default: the workspace's target/)
#   DRIFTLAB_WASM_OPT  set to 1 to shrink the wasm with binaryen's wasm-opt -Oz (about a quarter
#                      smaller raw, a tenth smaller gzipped; minutes with npm's JavaScript build)
#   WASM_OPT           path of wasm-opt (default: on PATH, else .tools/binaryen from npm `binaryen`)
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
target_dir="${CARGO_TARGET_DIR:-$root/target}"
dist="$root/web/dist"

# 1. The wasm32 target.
if command -v rustup >/dev/null; then
  rustup target list --installed | grep -qx wasm32-unknown-unknown || rustup target add wasm32-unknown-unknown
fi

# 2. wasm-bindgen-cli at the version of the wasm-bindgen crate in Cargo.lock (the two must match).
version="$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/version = |"/, ""); print; exit }' Cargo.lock)"
if [ -z "$version" ]; then
  echo "web/build.sh: no wasm-bindgen in Cargo.lock" >&2
  exit 1
fi
bindgen="$root/.tools/wasm-bindgen/bin/wasm-bindgen"
if [ "$("$bindgen" --version 2>/dev/null || true)" != "wasm-bindgen $version" ]; then
  echo "installing wasm-bindgen-cli $version into .tools/wasm-bindgen"
  # Not --locked: the CLI's own lock file does not build with this toolchain.
  cargo install --quiet --force --root "$root/.tools/wasm-bindgen" wasm-bindgen-cli --version "$version"
fi

# 3. The app for the browser, by the `web` profile: the release build without line tables.
cargo build --profile web --target wasm32-unknown-unknown -p driftlab --bin driftlab --no-default-features
wasm="$target_dir/wasm32-unknown-unknown/web/driftlab.wasm"

# 4. JavaScript bindings, and the page.
rm -rf "$dist"
mkdir -p "$dist"
# Without the name section (0.4 MB of the gzipped download: symbols, for debuggers).
"$bindgen" --target web --no-typescript --remove-name-section --remove-producers-section --out-dir "$dist" "$wasm"
cp "$root/web/index.html" "$dist/index.html"
# The bundled networks' weights, which the page fetches beside the app rather than inside it
# (1.2 MB of f32 that gzip cannot shrink); their model.json files are built in.
for set in "" synthetic/; do
  for sensor in gyro acc; do
    mkdir -p "$dist/calib/$set$sensor"
    cp "$root/assets/calib/$set$sensor/weights.safetensors" "$dist/calib/$set$sensor/"
  done
done

# 5. Optionally, binaryen's size optimiser.
if [ "${DRIFTLAB_WASM_OPT:-0}" = 1 ]; then
  wasm_opt="${WASM_OPT:-$(command -v wasm-opt || true)}"
  if [ -z "$wasm_opt" ]; then
    wasm_opt="$root/.tools/binaryen/node_modules/.bin/wasm-opt"
    [ -x "$wasm_opt" ] || npm install --silent --no-audit --no-fund --prefix "$root/.tools/binaryen" binaryen
  fi
  before=$(stat -c %s "$dist/driftlab_bg.wasm")
  "$wasm_opt" -Oz --enable-bulk-memory --enable-nontrapping-float-to-int --enable-sign-ext --enable-mutable-globals \
    --enable-reference-types --enable-multivalue "$dist/driftlab_bg.wasm" -o "$dist/driftlab_bg.opt.wasm"
  mv "$dist/driftlab_bg.opt.wasm" "$dist/driftlab_bg.wasm"
  echo "wasm-opt -Oz: $before -> $(stat -c %s "$dist/driftlab_bg.wasm") bytes"
fi

size=$(stat -c %s "$dist/driftlab_bg.wasm")
gz=$(gzip -9 -c "$dist/driftlab_bg.wasm" | wc -c)
echo "web/dist: driftlab_bg.wasm $((size / 1024)) KiB ($((gz / 1024)) KiB gzipped); serve with: make serve-web"
