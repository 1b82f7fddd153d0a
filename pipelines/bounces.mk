# Interreflected transfer (Sloan, Kautz & Snyder 2002, §5): the default scene's vertex transport
# in SH order 10 with 0, 1 and $(BN_BOUNCES) diffuse bounces (`raytrace-transport --bounces N`),
# relit under $(ENV) and checked against mc-render at the same path depth (Mitsuba's max_depth =
# bounces + 2; depths 2 and BN_BOUNCES + 2 with the same seed and sample count, so that their
# difference is the bounce light without the camera-ray noise of the background) and, for 1
# bounce, against the Mitsuba 3 render bunny_courtyard_onebounce.exr (max_depth 3, same glTF and
# map: assets/refs/refs.json) when SCENE and ENV are the defaults it was made from.
#
# Why vertex rows, with their own 0-bounce transport: every bounce transport re-integrates the
# direct light, and first light's 0-bounce sh:10 transport has DEMO_RES² pixel rows with 4
# camera samples each: 112 M direct rays (~27 s on 2 cores) per bounce count. The 6064 vertex
# rows with one ray per texel of the 32² integration cube need 7.2 M (~9 CPU-s per transport
# with 1024 bounce paths per vertex), and the 0-bounce rows use the same estimator (texel
# samples, seed), so the direct parts match and the 3 − 0 bounce difference is the bounce light
# alone. In all, this file adds ~50 CPU-s to `make demo` (two mc-render images included).
#
# Variables (from the Makefile and first-light.mk, included before this file): RAYTRACE RELIGHT
# MCRENDER IMGCMP OUT SCENE ENV DEMO_RES THREADS TIMED MITSUBA_REF MITSUBA_MASK. Knobs:
# BN_BOUNCES (the many-bounce case, 2..10, default 3), BN_BOUNCE_SAMPLES (interreflection paths
# per vertex), BN_TEXEL_SAMPLES (direct rays per integration-cube texel), BN_MC_SPP (mc-render
# paths per pixel; keep it a perfect square: mc-render stratifies the pixel and the first
# bounces only then, and at depth 5, 128², its noise in the mask is 2.9 % at 256 spp but 4.6 %
# at 512).
#
# `make bounces` builds $(OUT)/bounces/report.txt (rel RMSE in the Mitsuba mask, and the energy
# the bounces add, mean(N bounces)/mean(0 bounces) − 1 in the mask, for relume and the reference)
# and the images $(OUT)/bounces/*.png, with side_by_side.png (N bounces | mc-render) and
# added_x4.png (the light the bounces add, ×4: relume | mc-render), made by img-compare.

BN_BOUNCES ?= 3
BN_BOUNCE_SAMPLES ?= 1024
BN_TEXEL_SAMPLES ?= 1
BN_MC_SPP ?= 576
BN_OUT := $(OUT)/bounces
BN_COMMON := --threads $(THREADS)
BN_RES := --width $(DEMO_RES) --height $(DEMO_RES)
# 0 and 1 bounce are always built (the 1-bounce image is the one Mitsuba checks).
$(if $(filter-out 2 3 4 5 6 7 8 9 10,$(BN_BOUNCES)),\
  $(error bounces.mk: BN_BOUNCES must be 2..10 (0 and 1 are always built), not $(BN_BOUNCES)))
BN_DEPTH := $(shell echo $$(( $(BN_BOUNCES) + 2 )))
BN_COUNTS := 0 1 $(BN_BOUNCES)
MITSUBA_ONEBOUNCE ?= assets/refs/bunny_courtyard_onebounce.exr

$(BN_OUT)/.dir:
	@mkdir -p $(BN_OUT) && touch $@

# ---- transport: vertex rows, N bounces (albedo of the vertex itself applied by relight) -----
$(BN_OUT)/T_sh10_vertices_b%.npy: $(SCENE) $(RAYTRACE) | $(BN_OUT)/.dir
	@$(TIMED) "raytrace-transport sh:10 vertices $* bounce(s)" $(RAYTRACE) $(SCENE) --rows vertices \
	  --basis sh:10 --texel-samples $(BN_TEXEL_SAMPLES) --bounces $* --bounce-samples $(BN_BOUNCE_SAMPLES) \
	  $(BN_COMMON) --quiet -o $@

# ---- relight (vertex rows rasterised through the scene camera) ----------------------------
$(BN_OUT)/relume_b%.exr: $(BN_OUT)/T_sh10_vertices_b%.npy $(ENV) $(RELIGHT)
	@$(TIMED) "relight sh:10 vertices $* bounce(s)" $(RELIGHT) $< --env $(ENV) $(BN_RES) $(BN_COMMON) \
	  --quiet -o $@ --png $(BN_OUT)/relume_b$*.png

# ---- the independent reference with bounces -----------------------------------------------
$(BN_OUT)/mc_depth%.exr: $(SCENE) $(ENV) $(MCRENDER) | $(BN_OUT)/.dir
	@$(TIMED) "mc-render $(BN_MC_SPP) spp depth $*" $(MCRENDER) $(SCENE) --env $(ENV) $(BN_RES) \
	  --spp $(BN_MC_SPP) --max-depth $* $(BN_COMMON) --quiet -o $@ --png $(BN_OUT)/mc_depth$*.png

# The transports are reached through pattern rules only: keep them (make would delete them as
# intermediates and retrace them on the next run).
.SECONDARY: $(foreach n,$(BN_COUNTS),$(BN_OUT)/T_sh10_vertices_b$(n).npy)

BN_IMAGES := $(foreach n,$(BN_COUNTS),$(BN_OUT)/relume_b$(n).exr)
BN_MC0 := $(BN_OUT)/mc_depth2.exr
BN_MC := $(BN_OUT)/mc_depth$(BN_DEPTH).exr
BN_DEFAULT_SCENE := $(and $(filter assets/bunny/bunny_on_plane.gltf,$(SCENE)),$(filter assets/envmaps/courtyard.exr,$(ENV)))
# $(call bn_compare,TEST,REF): "rel_rmse X mean_ratio Y" inside the Mitsuba mask.
bn_compare = $(IMGCMP) $(1) $(2) --mask $(MITSUBA_MASK) | cut -d' ' -f1-2,7-8
# $(call bn_added,TEST,REF): mean(TEST)/mean(REF) − 1 inside the mask, as a signed percentage.
bn_added = $(IMGCMP) $(1) $(2) --mask $(MITSUBA_MASK) | awk '{ printf "%+.2f %%", ($$8 - 1) * 100 }'

# ---- figures: N bounces | mc-render, and the light added ×4 (relume | mc-render) ------------
$(BN_OUT)/figures.txt: $(BN_OUT)/relume_b0.exr $(BN_OUT)/relume_b$(BN_BOUNCES).exr $(BN_MC) $(BN_MC0) $(IMGCMP)
	@{ $(IMGCMP) $(BN_OUT)/relume_b$(BN_BOUNCES).exr $(BN_MC) --side-by-side $(BN_OUT)/side_by_side.png >/dev/null; \
	  $(IMGCMP) $(BN_OUT)/relume_b$(BN_BOUNCES).exr $(BN_MC) --test-minus $(BN_OUT)/relume_b0.exr --minus $(BN_MC0) \
	    --side-by-side $(BN_OUT)/added_x4.png --exposure 2 >/dev/null; \
	  echo "side by side ($(BN_BOUNCES) bounces | mc-render depth $(BN_DEPTH)): $(BN_OUT)/side_by_side.png"; \
	  echo "light added by $(BN_BOUNCES) bounces, x4 (relume | mc-render depth $(BN_DEPTH) - depth 2): $(BN_OUT)/added_x4.png"; \
	  echo "relit: $(patsubst %,$(BN_OUT)/relume_b%.png,$(BN_COUNTS)); reference $(BN_OUT)/mc_depth$(BN_DEPTH).png"; \
	} > $@.tmp && mv $@.tmp $@

# One line per bounce count: rel RMSE in the mask against mc-render at the same depth (0 and
# BN_BOUNCES bounces) and against Mitsuba 3 (0 and 1 bounce; default scene and map only), and the
# energy the bounces add over the 0-bounce image, for relume and for the reference of that line.
$(BN_OUT)/report.txt: $(BN_IMAGES) $(BN_MC) $(BN_MC0) $(BN_OUT)/figures.txt $(IMGCMP)
	@{ b0=$(BN_OUT)/relume_b0.exr; b1=$(BN_OUT)/relume_b1.exr; bn=$(BN_OUT)/relume_b$(BN_BOUNCES).exr; \
	  mc0="depth 2: $$($(call bn_compare,$$b0,$(BN_MC0)))"; \
	  mcn="depth $(BN_DEPTH): $$($(call bn_compare,$$bn,$(BN_MC)))"; \
	  added1="relume $$($(call bn_added,$$b1,$$b0))"; \
	  addedn="relume $$($(call bn_added,$$bn,$$b0)); mc-render $$($(call bn_added,$(BN_MC),$(BN_MC0)))"; \
	  mi0="(no Mitsuba reference for this scene/map)"; mi1=$$mi0; \
	  if [ -n "$(BN_DEFAULT_SCENE)" ]; then \
	    mi0="direct: $$($(call bn_compare,$$b0,$(MITSUBA_REF)))"; \
	    mi1="one bounce: $$($(call bn_compare,$$b1,$(MITSUBA_ONEBOUNCE)))"; \
	    added1="$$added1; Mitsuba $$($(call bn_added,$(MITSUBA_ONEBOUNCE),$(MITSUBA_REF)))"; \
	  fi; \
	  printf 'interreflections: sh:10 vertex rows, %s bounce paths/vertex; mc-render %s spp\n' \
	    $(BN_BOUNCE_SAMPLES) $(BN_MC_SPP); \
	  printf '%-8s %-48s %-50s %s\n' bounces "vs mc-render (in mask)" "vs Mitsuba 3 (in mask)" \
	    "energy added: mean/mean(0 bounces) - 1 in mask"; \
	  printf '%-8s %-48s %-50s %s\n' 0 "$$mc0" "$$mi0" "-"; \
	  printf '%-8s %-48s %-50s %s\n' 1 "-" "$$mi1" "$$added1"; \
	  printf '%-8s %-48s %-50s %s\n' $(BN_BOUNCES) "$$mcn" "-" "$$addedn"; \
	  echo; cat $(BN_OUT)/figures.txt; \
	} > $@.tmp && mv $@.tmp $@

.PHONY: bounces
bounces: $(BN_OUT)/report.txt
	@cat $<

DEMO_OUTPUTS += $(BN_OUT)/report.txt
