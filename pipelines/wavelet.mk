# All-frequency relighting with Haar wavelets (Ng, Ramamoorthi, Hanrahan 2003): the first-light
# cube:32 pixel transport of $(SCENE) compressed by wavelet-encode (per-face Haar, significant
# coefficients per row, quantised), and relit under $(ENV) with K lighting terms, compared with
# the uncompressed cube relight (first light's cube32_pixels.exr) and with mc-render.
#
# Variables (from the Makefile): RAYTRACE WAVELET RELIGHT IMGCMP OUT SCENE ENV DEMO_RES THREADS
# TIMED, and first-light.mk's outputs (T_cube32_pixels.npy, cube32_pixels.exr, mc_reference.exr,
# MC_SPP, MITSUBA_MASK). Knobs: WL_KEEP (wavelet-encode keep rule), WL_TERMS (K values),
# WL_SELECT (term selection rules), WL_STREAM_R (cube resolution of the streaming target).
#
# Targets: $(OUT)/wavelet_report.txt (added to DEMO_OUTPUTS; images $(OUT)/wavelet_*.png);
# wavelet-stream (raytrace-transport -o - | wavelet-encode -, peak memory of each side, at
# cube:$(WL_STREAM_R)); wavelet-lighting (each map's haar:32 coefficients); wavelet-crosscheck
# (Haar coefficients against PyWavelets). The full K × rule × map study is bench/wavelet/.

WL_KEEP ?= --keep-energy 0.9999 --quantize 12
WL_TERMS ?= 100 1000
WL_SELECT ?= transport
WL_STREAM_R ?= 64
WL_OUT := $(OUT)/wavelet
WL_COMMON := --threads $(THREADS)
WL_ENV_NAME := $(basename $(notdir $(ENV)))

$(WL_OUT)/.dir:
	@mkdir -p $(WL_OUT) && touch $@

# ---- transport: first light's dense cube:32 pixel rows, compressed ------------------------
$(OUT)/T_haar32_pixels.npz: $(OUT)/T_cube32_pixels.npy $(WAVELET)
	@$(TIMED) "wavelet-encode cube:32 pixels" $(WAVELET) $< $(WL_KEEP) $(WL_COMMON) --quiet -o $@

# ---- relight with K lighting terms: $(OUT)/wavelet_K<K>_<rule>.exr/.png ------------------
define WL_RELIGHT_RULE
$(OUT)/wavelet_K$(1)_$(2).exr: $(OUT)/T_haar32_pixels.npz $(ENV) $(RELIGHT)
	@$$(TIMED) "relight haar:32 K=$(1) $(2)" $$(RELIGHT) $$< --env $$(ENV) --terms $(1) --select $(2) \
	  --frames 16 $$(WL_COMMON) --quiet -o $$@ --png $$(basename $$@).png --timings $$(basename $$@).timings.json
endef
$(foreach k,$(WL_TERMS),$(foreach s,$(WL_SELECT),$(eval $(call WL_RELIGHT_RULE,$(k),$(s)))))
WL_IMAGES := $(foreach k,$(WL_TERMS),$(foreach s,$(WL_SELECT),wavelet_K$(k)_$(s)))

# One line per image: relative RMSE in the mask against the uncompressed cube:32 relight and
# against mc-render, relight ms/frame; and the model's size.
$(OUT)/wavelet_report.txt: $(addprefix $(OUT)/,$(addsuffix .exr,$(WL_IMAGES))) $(OUT)/cube32_pixels.exr \
    $(OUT)/mc_reference.exr $(IMGCMP)
	@{ j=$(OUT)/T_haar32_pixels.npz.json; \
	  printf 'wavelet model %s: %s coefficients/row, transport error %s, %s -> %s bytes (%sx; packed %sx)\n' "$(WL_KEEP)" \
	    $$(for k in nnz_per_row relative_frobenius_error dense_f32_bytes npz_bytes compression_ratio packed_compression_ratio; do \
	      $(call json_number,$$k,$$j); done); \
	  printf '%-26s %-24s %-24s %s\n' image "vs cube32 (uncompressed)" "vs mc-render $(MC_SPP) spp" "relight ms/frame (median of 16)"; \
	  for i in $(WL_IMAGES); do \
	    cube=$$($(IMGCMP) $(OUT)/$$i.exr $(OUT)/cube32_pixels.exr --mask $(MITSUBA_MASK) | cut -d' ' -f1-2); \
	    mc=$$($(IMGCMP) $(OUT)/$$i.exr $(OUT)/mc_reference.exr --mask $(MITSUBA_MASK) | cut -d' ' -f1-2); \
	    ms=$$(printf 'projection %.1f, synthesis %.1f, total %.1f' $$(for k in projection synthesis total; do \
	      $(call json_number,$$k,$(OUT)/$$i.timings.json); done)); \
	    printf '%-26s %-24s %-24s %s\n' "$$i" "$$cube" "$$mc" "$$ms"; \
	  done; } > $@.tmp && mv $@.tmp $@

DEMO_OUTPUTS += $(OUT)/wavelet_report.txt

# ---- streaming: raytrace-transport -o - | wavelet-encode -, peak memory of each side --------
# The sidecar travels through a file written before the first byte of data. /usr/bin/time -v
# records each process's peak RSS (WL_OUT/T_haar*_stream.mem.txt); the dense matrix never
# touches the disk.
WL_STREAM := $(WL_OUT)/T_haar$(WL_STREAM_R)_stream
$(WL_STREAM).npz: $(SCENE) $(RAYTRACE) $(WAVELET) | $(WL_OUT)/.dir
	@$(TIMED) "raytrace-transport cube:$(WL_STREAM_R) | wavelet-encode" bash -c '\
	  /usr/bin/time -v -o $(WL_STREAM).raytrace.mem.txt \
	    $(RAYTRACE) $(SCENE) --rows pixels --basis cube:$(WL_STREAM_R) --width $(DEMO_RES) --height $(DEMO_RES) \
	      --pixel-samples 4 --texel-samples 1 $(WL_COMMON) --quiet --sidecar $(WL_STREAM).stream.json -o - \
	  | /usr/bin/time -v -o $(WL_STREAM).encode.mem.txt \
	    $(WAVELET) - --sidecar $(WL_STREAM).stream.json $(WL_KEEP) $(WL_COMMON) --quiet -o $@'
	@{ grep -h "Maximum resident" $(WL_STREAM).raytrace.mem.txt $(WL_STREAM).encode.mem.txt \
	  | paste - - | sed 's/^/peak RSS (raytrace, wavelet-encode): /'; \
	  python3 -c 'import json,sys; print("dense f32 matrix: %d bytes" % json.load(open(sys.argv[1]))["statistics"]["dense_f32_bytes"])' \
	    $@.json; } > $(WL_STREAM).mem.txt && cat $(WL_STREAM).mem.txt

# ---- lighting: each environment's haar:32 coefficients (for inspection) ---------------------
$(WL_OUT)/L_%_haar32.npy: assets/envmaps/%.exr $(WAVELET) | $(WL_OUT)/.dir
	@$(WAVELET) --env $< --basis cube:32 -o $@

.PHONY: wavelet-demo wavelet-stream wavelet-lighting wavelet-crosscheck
wavelet-demo: $(OUT)/wavelet_report.txt
	@cat $<
wavelet-stream: $(WL_STREAM).npz
wavelet-lighting: $(foreach e,courtyard sunrise,$(WL_OUT)/L_$(e)_haar32.npy)

# Haar coefficients against PyWavelets (pip install numpy scipy PyWavelets) and rows/s.
wavelet-crosscheck: $(WAVELET)
	python3 bench/wavelet/pywt_crosscheck.py --bin $(WAVELET) --resolution 32
