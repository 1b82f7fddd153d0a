# All-frequency relighting with Haar wavelets (Ng, Ramamoorthi, Hanrahan 2003): cube:R pixel
# transport streamed straight into wavelet-encode (the dense matrix never touches the disk),
# the environments' haar:R lighting coefficients, and relight with K lighting terms.
#
# Variables (from the Makefile): RAYTRACE WAVELET RELIGHT OUT, and SCENE THREADS TIMED.
# Knobs: WL_R (cube resolution), WL_RES (image side), WL_KEEP (wavelet-encode keep rule),
# WL_ENVS (environment maps), WL_TERMS (K values), WL_SELECT (lighting selection rules).
#
# `relight MODEL.npz --terms K --select RULE` is the interface the issue specifies; the rules
# below assume it.

WL_R ?= 64
WL_RES ?= 128
WL_KEEP ?= --keep-energy 0.999
WL_ENVS ?= assets/envmaps/courtyard.exr assets/envmaps/sunrise.exr
WL_TERMS ?= 10 20 50 100 200 500 1000
WL_SELECT ?= magnitude area transport
WL_OUT := $(OUT)/wavelet
WL_COMMON := --threads $(THREADS)

$(WL_OUT)/.dir:
	@mkdir -p $(WL_OUT) && touch $@

# ---- transport: raytrace-transport -o - | wavelet-encode -, peak memory of each side -------
# The sidecar travels through a file written before the first byte of data. /usr/bin/time -v
# records each process's peak RSS next to the model (WL_OUT/T_haar*.mem.txt).
$(WL_OUT)/T_haar$(WL_R).npz: $(SCENE) $(RAYTRACE) $(WAVELET) | $(WL_OUT)/.dir
	@$(TIMED) "raytrace-transport cube:$(WL_R) | wavelet-encode" bash -c '\
	  /usr/bin/time -v -o $(basename $@).raytrace.mem.txt \
	    $(RAYTRACE) $(SCENE) --rows pixels --basis cube:$(WL_R) --width $(WL_RES) --height $(WL_RES) \
	      --pixel-samples 4 --texel-samples 1 $(WL_COMMON) --quiet --sidecar $(basename $@).stream.json -o - \
	  | /usr/bin/time -v -o $(basename $@).encode.mem.txt \
	    $(WAVELET) - --sidecar $(basename $@).stream.json $(WL_KEEP) $(WL_COMMON) --quiet -o $@'
	@grep -h "Maximum resident" $(basename $@).raytrace.mem.txt $(basename $@).encode.mem.txt \
	  | paste - - | sed 's/^/peak RSS (raytrace, wavelet-encode): /' > $(basename $@).mem.txt

# ---- lighting: each environment's haar:R coefficients (for inspection and the bench) -------
$(WL_OUT)/L_%_haar$(WL_R).npy: assets/envmaps/%.exr $(WAVELET) | $(WL_OUT)/.dir
	@$(WAVELET) --env $< --basis cube:$(WL_R) -o $@

# ---- relight: K lighting terms, one selection rule -----------------------------------------
# $(WL_OUT)/<env>_K<K>_<rule>.exr
WL_ENV_NAMES := $(basename $(notdir $(WL_ENVS)))
define WL_RELIGHT_RULE
$(WL_OUT)/$(1)_K$(2)_$(3).exr: $(WL_OUT)/T_haar$(WL_R).npz assets/envmaps/$(1).exr $(RELIGHT)
	@$$(TIMED) "relight haar K=$(2) $(3) $(1)" $$(RELIGHT) $$< --env assets/envmaps/$(1).exr \
	  --terms $(2) --select $(3) --frames 16 $$(WL_COMMON) --quiet \
	  -o $$@ --png $$(basename $$@).png --timings $$(basename $$@).timings.json
endef
$(foreach e,$(WL_ENV_NAMES),$(foreach k,$(WL_TERMS),$(foreach s,$(WL_SELECT),\
  $(eval $(call WL_RELIGHT_RULE,$(e),$(k),$(s))))))

WL_LIGHTING := $(foreach e,$(WL_ENV_NAMES),$(WL_OUT)/L_$(e)_haar$(WL_R).npy)
WL_IMAGES := $(foreach e,$(WL_ENV_NAMES),$(foreach k,$(WL_TERMS),$(foreach s,$(WL_SELECT),$(WL_OUT)/$(e)_K$(k)_$(s).exr)))

.PHONY: wavelet-model wavelet-images wavelet-crosscheck
wavelet-model: $(WL_OUT)/T_haar$(WL_R).npz $(WL_LIGHTING)
wavelet-images: $(WL_IMAGES)

# Haar coefficients against PyWavelets (pip install numpy scipy PyWavelets) and rows/s.
wavelet-crosscheck: $(WAVELET)
	python3 bench/wavelet/pywt_crosscheck.py --bin $(WAVELET) --resolution $(WL_R)
