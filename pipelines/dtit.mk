# Direct-to-indirect transfer (Hašan, Pellacini & Bala 2006) on the Cornell box: precompute the
# Haar-compressed final-gather and gather-to-gather matrices once with `dtit-build`, then relight
# with `relight DTIT.npz`: the scene's own point light (compared with the Mitsuba references)
# and a moving-light sequence (assets/cornell/moving_lights.json, 8 frames: a point light on a
# circle of radius 0.15 m at y = 0.45 under the ceiling, (0.278 + 0.15 cos t, 0.45,
# 0.279 + 0.15 sin t) for t = 2πk/8, plus a warm spot at (0.278, 0.5, 0.1) sweeping a circle of
# radius 0.2 m on the floor the other way).
#
# Variables (from the Makefile): BIN RELIGHT IMGCMP OUT DEMO_RES THREADS TIMED json_number.
# Knobs: DTIT_SCENE, DTIT_GATHERS (a power of 4), DTIT_RES, DTIT_SPP (view samples per pixel),
# DTIT_BOUNCES, DTIT_KEEP (coefficients per row), DTIT_FRAMES (frames timed; the 8-frame
# sequence is cycled). The demo default (1024 gathers at DEMO_RES 128) precomputes in ~20 s of
# CPU; `make bench-dtit` sweeps gathers and coefficients at 256×256.
#
# $(DTIT_OUT)/report.txt: relative RMSE inside the Mitsuba mask of the total, direct and indirect
# images for the scene's light against assets/refs/cornell_point_{full,direct}.exr (box-reduced
# to DTIT_RES by img-compare; the indirect one against full − direct, `img-compare --minus`),
# and relight's median
# ms/frame (shadow rays, Haar transform, mat-vec) and frames/s. Images: $(DTIT_OUT)/*.png.

DTITBUILD ?= $(BIN)/dtit-build
DTIT_SCENE ?= assets/cornell/cornell_box.gltf
DTIT_LIGHTS ?= assets/cornell/moving_lights.json
DTIT_GATHERS ?= 1024
DTIT_RES ?= $(DEMO_RES)
DTIT_SPP ?= 4
DTIT_BOUNCES ?= 8
DTIT_KEEP ?= 256
DTIT_FRAMES ?= 16
DTIT_OUT := $(OUT)/dtit
DTIT_MODEL := $(DTIT_OUT)/cornell_g$(DTIT_GATHERS)_k$(DTIT_KEEP).npz
DTIT_REF_FULL := assets/refs/cornell_point_full.exr
DTIT_REF_DIRECT := assets/refs/cornell_point_direct.exr
DTIT_MASK := assets/refs/cornell_mask.exr

$(DTIT_OUT)/.dir:
	@mkdir -p $(DTIT_OUT) && touch $@

# ---- precompute ---------------------------------------------------------------------------
$(DTIT_MODEL): $(DTIT_SCENE) $(DTITBUILD) | $(DTIT_OUT)/.dir
	@$(TIMED) "dtit-build N=$(DTIT_GATHERS) K=$(DTIT_KEEP)" $(DTITBUILD) $(DTIT_SCENE) \
	  --gathers $(DTIT_GATHERS) --width $(DTIT_RES) --height $(DTIT_RES) --pixel-samples $(DTIT_SPP) \
	  --bounces $(DTIT_BOUNCES) --keep-top $(DTIT_KEEP) --threads $(THREADS) --quiet -o $@

# ---- relight: the scene's own light (own.exr, own.direct.exr, own.indirect.exr + PNGs), and
# the moving sequence (sequence.000.exr ... sequence.007.exr, each with .direct/.indirect);
# the timings JSON is written last, so it stands for the whole set --------------------------
$(DTIT_OUT)/own.timings.json: $(DTIT_MODEL) $(RELIGHT)
	@$(TIMED) "relight dtit, scene light" $(RELIGHT) $< --frames $(DTIT_FRAMES) --threads $(THREADS) \
	  --quiet -o $(DTIT_OUT)/own.exr --timings $@

$(DTIT_OUT)/sequence.timings.json: $(DTIT_MODEL) $(DTIT_LIGHTS) $(RELIGHT)
	@$(TIMED) "relight dtit, moving lights" $(RELIGHT) $< --lights $(DTIT_LIGHTS) --frames $(DTIT_FRAMES) \
	  --threads $(THREADS) --quiet -o $(DTIT_OUT)/sequence.exr --timings $@

dtit_cmp = $(IMGCMP) $(1) $(2) $(3) --mask $(DTIT_MASK) | cut -d' ' -f1-2,7-8
dtit_ms = printf 'shadow rays %.2f, transform %.2f, mat-vec %.2f, total %.2f ms/frame (%.1f frames/s)' \
  $$(for k in shadow_rays transform matvec total frames_per_second; do $(call json_number,$$k,$(1)); done)

$(DTIT_OUT)/report.txt: $(DTIT_OUT)/own.timings.json $(DTIT_OUT)/sequence.timings.json $(IMGCMP)
	@{ j=$(DTIT_MODEL).json; \
	  printf 'DTIT model: %s gathers, %sx%s pixels x %s samples, %s bounces, keep-top %s: %s F + %s K coefficients, precompute %.1f s\n' \
	    $(DTIT_GATHERS) $(DTIT_RES) $(DTIT_RES) $(DTIT_SPP) $(DTIT_BOUNCES) $(DTIT_KEEP) \
	    $$($(call json_number,final_gather_nnz,$$j)) $$($(call json_number,bounce_nnz,$$j)) $$($(call json_number,seconds,$$j)); \
	  echo "scene light vs Mitsuba 3 (in the mask):"; \
	  printf '  %-9s %s\n' total "$$($(call dtit_cmp,$(DTIT_OUT)/own.exr,$(DTIT_REF_FULL)))"; \
	  printf '  %-9s %s\n' direct "$$($(call dtit_cmp,$(DTIT_OUT)/own.direct.exr,$(DTIT_REF_DIRECT)))"; \
	  printf '  %-9s %s\n' indirect "$$($(call dtit_cmp,$(DTIT_OUT)/own.indirect.exr,$(DTIT_REF_FULL),--minus $(DTIT_REF_DIRECT)))"; \
	  printf 'relight, scene light, median of %s frames:   ' $(DTIT_FRAMES); $(call dtit_ms,$(DTIT_OUT)/own.timings.json); echo; \
	  printf 'relight, moving lights (%s), median of %s frames: ' $(notdir $(DTIT_LIGHTS)) $(DTIT_FRAMES); \
	  $(call dtit_ms,$(DTIT_OUT)/sequence.timings.json); echo; \
	  echo "images: $(DTIT_OUT)/own{,.direct,.indirect}.png, $(DTIT_OUT)/sequence.00[0-7]{,.direct,.indirect}.png"; \
	} > $@.tmp && mv $@.tmp $@

# The model is reached only through the relight rules: keep it.
.SECONDARY: $(DTIT_MODEL)

.PHONY: dtit dtit-bench
dtit: $(DTIT_OUT)/report.txt
	@cat $<

dtit-bench: $(DTITBUILD)
	bench/dtit/run.sh

DEMO_OUTPUTS += $(DTIT_OUT)/report.txt
