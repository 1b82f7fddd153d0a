# Direct-to-indirect transfer (Hašan, Pellacini & Bala 2006) on the Cornell box: precompute the
# Haar-compressed final-gather (and gather-to-gather) matrices once with `dtit-build`, then
# relight a short moving-light sequence with `relight DTIT.npz --lights LIGHTS.json`.
#
# Variables (from the Makefile): RELIGHT OUT THREADS TIMED, and DTITBUILD (= $(BIN)/dtit-build,
# to be added to TOOLS). Knobs: DTIT_SCENE, DTIT_GATHERS (a power of 4), DTIT_RES, DTIT_SPP
# (view samples per pixel), DTIT_BOUNCES, DTIT_KEEP (coefficients per row).
#
# The relight rule uses the interface of the DTIT issue (`relight DTIT.npz [--lights L.json]
# [--frames N] -o OUT.exr`), which relight gets from dtit_build::DtitModel; until it is wired,
# `make dtit-bench` (bench/dtit/run.sh) relights through the dtit-build library directly.

DTITBUILD ?= $(BIN)/dtit-build
DTIT_SCENE ?= assets/cornell/cornell_box.gltf
DTIT_GATHERS ?= 4096
DTIT_RES ?= $(DEMO_RES)
DTIT_SPP ?= 4
DTIT_BOUNCES ?= 8
DTIT_KEEP ?= 256
DTIT_OUT := $(OUT)/dtit
DTIT_MODEL := $(DTIT_OUT)/cornell_g$(DTIT_GATHERS)_k$(DTIT_KEEP).npz

$(DTIT_OUT)/.dir:
	@mkdir -p $(DTIT_OUT) && touch $@

# ---- precompute ---------------------------------------------------------------------------
$(DTIT_MODEL): $(DTIT_SCENE) $(DTITBUILD) | $(DTIT_OUT)/.dir
	@$(TIMED) "dtit-build N=$(DTIT_GATHERS) K=$(DTIT_KEEP)" $(DTITBUILD) $(DTIT_SCENE) \
	  --gathers $(DTIT_GATHERS) --width $(DTIT_RES) --height $(DTIT_RES) --pixel-samples $(DTIT_SPP) \
	  --bounces $(DTIT_BOUNCES) --keep-top $(DTIT_KEEP) --threads $(THREADS) --quiet -o $@

# ---- a moving-light sequence: the scene's point light on a circle under the ceiling, plus a
# spot sweeping the floor (8 frames) --------------------------------------------------------
$(DTIT_OUT)/lights.json: bench/dtit/lights_circle.py | $(DTIT_OUT)/.dir
	@python3 $< --frames 8 > $@.tmp && mv $@.tmp $@

$(DTIT_OUT)/sequence.exr: $(DTIT_MODEL) $(DTIT_OUT)/lights.json $(RELIGHT)
	@$(TIMED) "relight dtit sequence" $(RELIGHT) $< --lights $(DTIT_OUT)/lights.json --frames 8 \
	  --threads $(THREADS) --quiet -o $@

.PHONY: dtit dtit-bench
dtit: $(DTIT_OUT)/sequence.exr

dtit-bench: $(DTITBUILD)
	bench/dtit/run.sh
