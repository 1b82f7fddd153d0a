# relume — entry points:
#   make demo    the default scene relit by precomputed transfer (cube and SH), checked
#                against a Monte Carlo reference; images in out/demo/*.png
#   make test    the whole test suite (unit, per-stage and end-to-end with idiff)
#   make bench   figures for the issues' benchmarks, CSV under bench/results/
#   make fuzz    every file reader fed mutated inputs (FUZZ_ITERATIONS, FUZZ_SECONDS per reader)
#
# Stages are ordinary files: make reruns only what changed (the tools themselves are
# rebuilt by cargo, which knows when nothing did).

SHELL := bash
.SHELLFLAGS := -eu -o pipefail -c
.DELETE_ON_ERROR:
.SUFFIXES:
MAKEFLAGS += --no-builtin-rules

PROFILE ?= release
BIN := target/$(PROFILE)
TOOLS := raytrace-transport relight mc-render img-compare wavelet-encode cluster pca-fit dtit-build shard-merge relume-view
RAYTRACE := $(BIN)/raytrace-transport
RELIGHT := $(BIN)/relight
MCRENDER := $(BIN)/mc-render
IMGCMP := $(BIN)/img-compare
WAVELET := $(BIN)/wavelet-encode
CLUSTER := $(BIN)/cluster
PCAFIT := $(BIN)/pca-fit
TIMED := pipelines/timed.sh
# cargo owns the binaries: a failed build must not delete the previous ones.
.PRECIOUS: $(addprefix $(BIN)/,$(TOOLS))

SCENE ?= assets/bunny/bunny_on_plane.gltf
ENV ?= assets/envmaps/courtyard.exr
OUT ?= out/demo
# Demo knobs (`make demo VAR=value`): SCENE, ENV, OUT, DEMO_RES, THREADS, PROFILE (the cargo
# profile whose tools run), and each pipeline's own: MC_SPP (first-light.mk), WL_* (wavelet.mk),
# CPCA_* (cpca.mk), BN_* (bounces.mk), DTIT_* (dtit.mk). The demo renders at half the
# references' 256×256 (they are box-reduced exactly for the comparison); with the defaults its
# stages take ~150 s on 2 cores (bounces.mk ~25 s, dtit.mk ~12 s). tests/make_rebuild.rs runs
# this same graph with every knob small (a generated 24-vertex scene, DEMO_RES=16) and checks
# that a second run rebuilds nothing and that a new ENV reruns only the lighting stages.
DEMO_RES ?= 128
THREADS ?= $(shell nproc)

.PHONY: all demo test bench tools check-tools clean FORCE

# $(call json_number,KEY,FILE): the first number stored under "KEY" in a JSON file (the demo
# needs neither jq nor Python).
json_number = sed -n "s/.*\"$(1)\": *\([-0-9.eE+]*\).*/\1/p" $(2) | head -1
all: tools

$(addprefix $(BIN)/,$(TOOLS)) &: FORCE
	@cargo build --quiet --profile $(PROFILE) $(addprefix --bin ,$(TOOLS))

tools: $(addprefix $(BIN)/,$(TOOLS))

include pipelines/first-light.mk
include pipelines/wavelet.mk
include pipelines/cpca.mk
include pipelines/bounces.mk
include pipelines/dtit.mk
include pipelines/large.mk
include pipelines/shards.mk
include pipelines/maps.mk
include pipelines/report.mk

demo: $(DEMO_OUTPUTS)
	@cat $(OUT)/report.txt
	@echo; cat $(OUT)/wavelet_report.txt
	@echo; cat $(OUT)/cpca/report.txt
	@echo; cat $(BN_OUT)/report.txt
	@echo; cat $(OUT)/dtit/report.txt
	@echo "images: $(OUT)/*.png"

# Tests: everything in the `ci` profile (optimised, debug assertions on, quick to build).
# The end-to-end tests run the binaries of that profile and OpenImageIO's idiff.
test: check-tools
	cargo build --profile ci --bins
	RELUME_BIN_DIR=$(CURDIR)/target/ci cargo test --profile ci --workspace --no-fail-fast

check-tools:
	@command -v idiff >/dev/null || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "installing openimageio-tools (idiff) ..."; \
	    (apt-get update -qq && apt-get install -y -qq openimageio-tools) >/dev/null; \
	  else \
	    echo "make test needs idiff: run  sudo apt-get install -y openimageio-tools" >&2; exit 2; \
	  fi; }

# Each benchmark runs its peer side by side in the same run and writes raw CSV under
# bench/results/ (Python scripts there may pip-install numpy/scipy/scikit-learn/PyWavelets/
# embreex; nothing else in relume needs Python).
BENCHES := bench-first-light bench-embree bench-rays bench-packets bench-wavelet bench-cpca bench-bounces bench-dtit bench-large bench-shards bench-report
.PHONY: bench $(BENCHES)
bench: $(BENCHES)
bench-first-light: tools
	bench/first-light.sh
bench-embree:
	bench/embree/run.sh
# relume's traversals and Embree on the same ray sets, 1 and 2 threads (bench/rays/run.sh).
bench-rays: tools $(LARGE_SCENE)
	bench/rays/run.sh
# Where packets start to pay: per-ray and packet traversals over fields of bunnies from 33 k to
# 430 k triangles (bench/rays/threshold.sh; trace::accel::PACKET_MIN_TRIANGLES).
bench-packets:
	bench/rays/threshold.sh
bench-wavelet: tools
	bench/wavelet/k_sweep.sh
bench-cpca: tools
	bench/cpca/run.sh
bench-bounces: tools
	bench/bounces/run.sh && bench/bounces/glossy.sh
bench-dtit: tools
	bench/dtit/run.sh
# K = 8 shards through make -j2 and the local Slurm against one unsharded run (needs root and
# slurm-wlm for the Slurm part, as tests/slurm.rs; SLURM=0 leaves it out).
bench-shards: tools
	bench/shards/overhead.sh
# The table a user reads first: every method's precompute, bytes, relight ms/frame and error
# against assets/refs, beside mc-render's time to the same error (pipelines/report.mk).
bench-report: tools maps
	$(REPORT_RUN)

# Besides the outputs, the hidden temporaries `.NAME.tmp.<pid>.<n>` that a run killed by
# `kill -9` leaves wherever the tools write (formats::atomic; a tool's next run in that directory
# removes those of dead processes too): exactly that pattern, regular files only, under
# bench/results and $(OUT) (out/ goes whole).
TEMP_PATTERN := .*/\.[^/]+\.tmp\.[0-9]+\.[0-9]+

# Fuzzing (relume-fuzz, stable Rust): every reader fed mutated files for FUZZ_ITERATIONS
# iterations each (or FUZZ_SECONDS of wall time each), printing executions, accepted inputs
# and crashes per reader; crashing inputs are saved under fuzz/corpus/<reader>/, which
# `cargo test -p relume-fuzz` replays. `make test` runs a short deterministic pass.
FUZZ_ITERATIONS ?= 200000
FUZZ_SECONDS ?=
FUZZ_SEED ?= 0
FUZZ_READERS ?=
.PHONY: fuzz
fuzz:
	cargo build --quiet --profile ci -p relume-fuzz
	RELUME_FUZZ_ITERATIONS=$(FUZZ_ITERATIONS) RELUME_FUZZ_SECONDS=$(FUZZ_SECONDS) \
	  RELUME_FUZZ_SEED=$(FUZZ_SEED) RELUME_FUZZ_READERS=$(FUZZ_READERS) \
	  target/ci/relume-fuzz --corpus fuzz/corpus

clean:
	rm -rf out bench/results/tmp
	for d in bench/results $(OUT); do \
	  if [ -d "$$d" ]; then find "$$d" -regextype posix-extended -type f -regex '$(TEMP_PATTERN)' -delete; fi; \
	done
