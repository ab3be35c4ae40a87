# driftlab: every target does its own set-up from a fresh Debian/Ubuntu machine, idempotently.
# Compiled output goes to CARGO_TARGET_DIR when set (CI keeps one outside the clone).

SHELL := /bin/bash
.DEFAULT_GOAL := run
PYTHON ?= python3
TORCH_VERSION := 2.13.0
RERUN_VERSION := 0.36.3
LIBTORCH := .libtorch/torch/lib/libtorch_cpu.so
RERUN := .tools/rerun/bin/rerun
ALLANTOOLS_VERSION := 2024.6
ALLANTOOLS := .tools/allantools/bin/python
ROSBAGS_VERSION := 0.11.9
ROSBAGS := .tools/rosbags/bin/python
NUMPY_VERSION := 2.4.6
NUMPY := .tools/numpy/bin/python
EVO_VERSION := 1.38.1
EVO := .tools/evo/bin/evo_ape
APT_PACKAGES := build-essential pkg-config python3-venv mesa-vulkan-drivers libvulkan1 libxkbcommon-x11-0 libgl1 xvfb xauth xdotool imagemagick chromium poppler-utils parallel texlive-latex-base texlive-latex-recommended

.PHONY: run test setup apt bench lint web serve-web clean-tools
WEB_PORT ?= 8080

## The app on the built-in default (synthetic flights), with its libtorch helper for training.
run: setup
	cargo build --release -p driftlab-torch
	cargo run --release -p driftlab --

## The whole test suite.
test: setup
	cargo test --workspace --no-fail-fast

## Benchmarks: `driftlab bench` on V1_01_easy (when ../shared/euroc is there) and synthetic flights;
## then whole processes, `eval` against the numpy reference.
bench: setup
	cargo build --release -p driftlab-torch
	cargo run --release -p driftlab -- bench $(if $(wildcard ../shared/euroc/V1_01_easy),--dataset ../shared/euroc/V1_01_easy)
	$(if $(and $(wildcard ../shared/euroc/V1_01_easy),$(wildcard $(NUMPY))),cargo run --release -p driftlab -- bench --process --dataset ../shared/euroc/V1_01_easy --reference engine/tests/eval_numpy.py --python $(NUMPY))

lint: setup
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets -- -D warnings

## The browser build: web/dist/ (index.html, driftlab.js, driftlab_bg.wasm); no libtorch, no Rerun.
web: apt
	bash web/build.sh

## Serves the browser build on http://127.0.0.1:$(WEB_PORT)/.
serve-web: web
	@echo "driftlab in the browser: http://127.0.0.1:$(WEB_PORT)/"
	$(PYTHON) -m http.server $(WEB_PORT) --bind 127.0.0.1 --directory web/dist

setup: apt $(LIBTORCH) $(RERUN) $(ALLANTOOLS) $(NUMPY) $(ROSBAGS) $(EVO)

## System packages (software Vulkan for headless rendering, Xvfb for the window test, Chromium for the web test).
apt:
	@missing=$$(for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing: $$missing"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing; \
	fi
	@command -v cargo >/dev/null || { echo "cargo not found: install Rust with rustup (https://rustup.rs)"; exit 1; }

## CPU libtorch from PyPI's wheel, unpacked into the project (about 1.2 GB, no CUDA needed).
$(LIBTORCH):
	$(PYTHON) -m pip install -q --no-deps --target .libtorch torch==$(TORCH_VERSION) nvidia-cuda-runtime==13.0.96 nvidia-cuda-cupti==13.0.85

## The Rerun viewer matching the SDK, in a project-local virtual environment.
## Offline, this says what is missing and goes on: "Open in Rerun" then saves .rrd files.
$(RERUN):
	@{ $(PYTHON) -m venv .tools/rerun && .tools/rerun/bin/pip install -q --retries 1 --timeout 20 rerun-sdk==$(RERUN_VERSION); } || \
	  { echo "could not install the Rerun viewer (offline?): recordings are saved, open them later with 'rerun FILE.rrd'"; rm -rf .tools/rerun; }

## allantools, the reference the Allan deviation is tested against (engine/tests/it/allan.rs), in
## its own virtual environment; offline, the comparison is skipped with the reason.
$(ALLANTOOLS):
	@{ $(PYTHON) -m venv .tools/allantools && .tools/allantools/bin/pip install -q --retries 1 --timeout 20 allantools==$(ALLANTOOLS_VERSION); } || \
	  { echo "could not install allantools (offline?): the Allan deviation's comparison with it is skipped"; rm -rf .tools/allantools; }

## rosbags, the independent writer of the ROS 1 bags and ROS 2 MCAP files the readers are tested
## on; offline, those tests are skipped with the reason.
$(ROSBAGS):
	@{ $(PYTHON) -m venv .tools/rosbags && .tools/rosbags/bin/pip install -q --retries 1 --timeout 20 rosbags==$(ROSBAGS_VERSION); } || \
	  { echo "could not install rosbags (offline?): the ROS bag and MCAP tests are skipped"; rm -rf .tools/rosbags; }

## evo, the trajectory tool the TUM export is checked against (its reader and evo_ape).
## numpy alone, for the independent reference of the evaluation (engine/tests/eval_numpy.py):
## checked against `eval` (app/cli/tests/it/numpy_reference.rs) and timed by `bench --process`.
$(NUMPY):
	@{ $(PYTHON) -m venv .tools/numpy && .tools/numpy/bin/pip install -q --retries 1 --timeout 20 numpy==$(NUMPY_VERSION); } || \
	  { echo "could not install numpy (offline?): the evaluation's comparison with its numpy reference is skipped"; rm -rf .tools/numpy; }

$(EVO):
	@{ $(PYTHON) -m venv .tools/evo && .tools/evo/bin/pip install -q --retries 1 --timeout 20 evo==$(EVO_VERSION); } || \
	  { echo "could not install evo (offline?): the TUM export is checked by a strict parser only"; rm -rf .tools/evo; }

clean-tools:
	rm -rf .libtorch .tools
