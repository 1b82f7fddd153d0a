# First light: shadowed diffuse PRT of $(SCENE) under $(ENV), in the cube and SH bases, with
# pixel rows (the camera's image, anti-aliased) and vertex rows (rasterised by relight), checked
# against mc-render (independent path tracer reading the lat-long map directly) and against the
# Mitsuba 3 reference when the scene and map are the ones it was rendered from.
#
# Variables: SCENE ENV OUT DEMO_RES THREADS, and the tool paths from the Makefile.

FL_RES := --width $(DEMO_RES) --height $(DEMO_RES)
FL_COMMON := --threads $(THREADS)
MC_SPP ?= 1024
MITSUBA_REF ?= assets/refs/bunny_courtyard_direct.exr
MITSUBA_MASK ?= assets/refs/bunny_mask.exr

$(OUT)/.dir:
	@mkdir -p $(OUT) && touch $@

# ---- transport ---------------------------------------------------------------------------
$(OUT)/T_cube32_pixels.npy: $(SCENE) $(RAYTRACE) | $(OUT)/.dir
	@$(TIMED) "raytrace-transport cube:32 pixels" $(RAYTRACE) $(SCENE) --rows pixels --basis cube:32 \
	  $(FL_RES) --pixel-samples 4 --texel-samples 1 $(FL_COMMON) --quiet -o $@

$(OUT)/T_cube32_vertices.npy: $(SCENE) $(RAYTRACE) | $(OUT)/.dir
	@$(TIMED) "raytrace-transport cube:32 vertices" $(RAYTRACE) $(SCENE) --rows vertices --basis cube:32 \
	  --texel-samples 4 $(FL_COMMON) --quiet -o $@

$(OUT)/T_sh10_pixels.npy: $(SCENE) $(RAYTRACE) | $(OUT)/.dir
	@$(TIMED) "raytrace-transport sh:10 pixels" $(RAYTRACE) $(SCENE) --rows pixels --basis sh:10 \
	  $(FL_RES) --pixel-samples 4 --texel-samples 1 $(FL_COMMON) --quiet -o $@

# ---- relight (lighting projection + mat-vec), 16 frames for the timing ------------------
$(OUT)/%.exr: $(OUT)/T_%.npy $(ENV) $(RELIGHT)
	@$(TIMED) "relight $*" $(RELIGHT) $< --env $(ENV) $(FL_RES) --frames 16 $(FL_COMMON) --quiet \
	  -o $@ --png $(OUT)/$*.png --timings $(OUT)/$*.timings.json

# ---- the independent reference ----------------------------------------------------------
$(OUT)/mc_reference.exr: $(SCENE) $(ENV) $(MCRENDER) | $(OUT)/.dir
	@$(TIMED) "mc-render $(MC_SPP) spp (reference)" $(MCRENDER) $(SCENE) --env $(ENV) $(FL_RES) \
	  --spp $(MC_SPP) --max-depth 2 $(FL_COMMON) --quiet -o $@ --png $(OUT)/mc_reference.png

FL_IMAGES := cube32_pixels cube32_vertices sh10_pixels

# One line per image: relative RMSE inside the Mitsuba mask against mc-render, and against the
# Mitsuba reference when SCENE/ENV are the defaults it was rendered from.
$(OUT)/report.txt: $(addprefix $(OUT)/,$(addsuffix .exr,$(FL_IMAGES))) $(OUT)/mc_reference.exr $(IMGCMP)
	@{ printf '%-18s %-44s %s\n' image "vs mc-render $(MC_SPP) spp (in mask)" "vs Mitsuba 3 reference (in mask)"; \
	  for i in $(FL_IMAGES); do \
	    mc=$$($(IMGCMP) $(OUT)/$$i.exr $(OUT)/mc_reference.exr --mask $(MITSUBA_MASK) | cut -d' ' -f1-2,7-8); \
	    if [ "$(SCENE)" = assets/bunny/bunny_on_plane.gltf ] && [ "$(ENV)" = assets/envmaps/courtyard.exr ]; then \
	      mi=$$($(IMGCMP) $(OUT)/$$i.exr $(MITSUBA_REF) --mask $(MITSUBA_MASK) | cut -d' ' -f1-2,7-8); \
	    else mi="(no Mitsuba reference for this scene/map)"; fi; \
	    printf '%-18s %-44s %s\n' "$$i" "$$mc" "$$mi"; \
	  done; \
	  printf '%-18s %-44s %s\n' mc_reference "-" "$$($(IMGCMP) $(OUT)/mc_reference.exr $(MITSUBA_REF) --mask $(MITSUBA_MASK) | cut -d' ' -f1-2,7-8)"; \
	  echo; printf 'relight ms/frame, median of 16 frames (lighting rotated 22.5° each):\n'; \
	  for i in $(FL_IMAGES); do \
	    printf '  %-18s projection %8s  synthesis %8s  total %8s\n' $$i \
	      $$(for k in projection synthesis total; do sed -n "s/.*\"$$k\": *\([0-9.]*\).*/\1/p" $(OUT)/$$i.timings.json | head -1 | xargs printf '%.2f\n'; done); \
	  done; \
	} > $@.tmp && mv $@.tmp $@

DEMO_OUTPUTS += $(OUT)/report.txt
