# Clustered PCA (Sloan, Hall, Hart & Snyder 2003): vertex transport of $(SCENE) in SH order 10
# and cube:16, clustered by k-means++ (`cluster`), compressed per cluster (`pca-fit`: static and
# iterative CPCA), and relit from the model (`relight MODEL.npz`, which projects the lighting
# once per frame onto every cluster mean and basis vector, then R multiply-adds per row).
#
# Variables (from the Makefile and pipelines/first-light.mk, included before this file):
# RAYTRACE CLUSTER PCAFIT RELIGHT IMGCMP OUT SCENE ENV DEMO_RES THREADS TIMED MITSUBA_MASK and the
# rule for $(OUT)/mc_reference.exr. Knobs: CPCA_K (clusters), CPCA_R (components), CPCA_ITER
# (iterative passes), CPCA_BASES (transport bases, as file tags sh10 / cube16). The default is
# SH order 10 only, which runs in well under a minute on 2 cores; cube16 adds ~1.5 min (its
# iterative fit reassigns 6064 rows of 1536 columns against 64 × 9 vectors per pass).
#
# `make cpca` builds $(OUT)/cpca/report.txt: per model the transport's relative squared error,
# the storage, the relit image's relative RMSE (in the Mitsuba mask) against the uncompressed
# transport relit and against mc-render, and relight's median ms/frame.

CPCA_K ?= 64
CPCA_R ?= 8
CPCA_ITER ?= 10
CPCA_BASES ?= sh10
CPCA_OUT := $(OUT)/cpca
CPCA_COMMON := --threads $(THREADS)
CPCA_RES := --width $(DEMO_RES) --height $(DEMO_RES)
cpca_basis = $(if $(filter sh10,$(1)),sh:10,$(if $(filter cube16,$(1)),cube:16,$(error cpca: unknown basis tag $(1))))

$(CPCA_OUT)/.dir:
	@mkdir -p $(CPCA_OUT) && touch $@

# ---- transport (vertex rows; relight multiplies by albedo) -------------------------------
$(CPCA_OUT)/T_%_vertices.npy: $(SCENE) $(RAYTRACE) | $(CPCA_OUT)/.dir
	@$(TIMED) "raytrace-transport $(call cpca_basis,$*) vertices" $(RAYTRACE) $(SCENE) --rows vertices \
	  --basis $(call cpca_basis,$*) --texel-samples 4 $(CPCA_COMMON) --quiet -o $@

# ---- k-means++ clustering (labels + centroids + report) ----------------------------------
$(CPCA_OUT)/labels_%_k$(CPCA_K).npy: $(CPCA_OUT)/T_%_vertices.npy $(CLUSTER)
	@$(TIMED) "cluster $* K=$(CPCA_K)" $(CLUSTER) $< --k $(CPCA_K) --init kmeans++ --seed 0 \
	  $(CPCA_COMMON) --quiet -o $@

# ---- CPCA models: static (cluster once, PCA each) and iterative --------------------------
$(CPCA_OUT)/static_%_k$(CPCA_K)_r$(CPCA_R).npz: $(CPCA_OUT)/T_%_vertices.npy $(CPCA_OUT)/labels_%_k$(CPCA_K).npy $(PCAFIT)
	@$(TIMED) "pca-fit static $* K=$(CPCA_K) R=$(CPCA_R)" $(PCAFIT) $< --mode cpca \
	  --labels $(word 2,$^) --rank $(CPCA_R) $(CPCA_COMMON) --quiet -o $@

$(CPCA_OUT)/iterative_%_k$(CPCA_K)_r$(CPCA_R).npz: $(CPCA_OUT)/T_%_vertices.npy $(CPCA_OUT)/labels_%_k$(CPCA_K).npy $(PCAFIT)
	@$(TIMED) "pca-fit iterative $* K=$(CPCA_K) R=$(CPCA_R)" $(PCAFIT) $< --mode cpca \
	  --labels $(word 2,$^) --rank $(CPCA_R) --iterate $(CPCA_ITER) $(CPCA_COMMON) --quiet -o $@

# ---- relight from the model, 16 frames for the ms/frame figure ---------------------------
$(CPCA_OUT)/%.exr: $(CPCA_OUT)/%.npz $(ENV) $(RELIGHT)
	@$(TIMED) "relight cpca $*" $(RELIGHT) $< --env $(ENV) $(CPCA_RES) --frames 16 $(CPCA_COMMON) --quiet \
	  -o $@ --png $(CPCA_OUT)/$*.png --timings $(CPCA_OUT)/$*.timings.json

# ---- the uncompressed transport relit, the reference for what compression costs ----------
$(CPCA_OUT)/dense_%.exr: $(CPCA_OUT)/T_%_vertices.npy $(ENV) $(RELIGHT)
	@$(TIMED) "relight dense $*" $(RELIGHT) $< --env $(ENV) $(CPCA_RES) $(CPCA_COMMON) --quiet -o $@

CPCA_MODELS := $(foreach b,$(CPCA_BASES),$(foreach m,static iterative,$(m)_$(b)_k$(CPCA_K)_r$(CPCA_R)))
# The models, labels and transport are reached through pattern rules only: keep them (make would
# delete them as intermediates, and rebuild them on the next run).
.SECONDARY: $(addprefix $(CPCA_OUT)/,$(addsuffix .npz,$(CPCA_MODELS))) \
    $(foreach b,$(CPCA_BASES),$(CPCA_OUT)/T_$(b)_vertices.npy $(CPCA_OUT)/labels_$(b)_k$(CPCA_K).npy)
# The value of a one-line `"key": value,` JSON member.
cpca_value := sed -E 's/^[^:]*: *//; s/,$$//'

# One line per model: relative squared error of the transport and storage (from pca-fit's
# report), relative RMSE of the image in the mask against the dense relight and mc-render,
# relight's median synthesis and total ms/frame.
$(CPCA_OUT)/report.txt: $(addprefix $(CPCA_OUT)/,$(addsuffix .exr,$(CPCA_MODELS))) \
    $(foreach b,$(CPCA_BASES),$(CPCA_OUT)/dense_$(b).exr) $(OUT)/mc_reference.exr $(IMGCMP)
	@{ printf '%-26s %12s %10s %12s %12s %10s %10s\n' model rel_sq_error bytes img_vs_dense img_vs_mc synth_ms total_ms; \
	  for m in $(CPCA_MODELS); do \
	    b=$$(echo $$m | cut -d_ -f2); \
	    err=$$(grep -m1 '^  "relative_squared_error"' $(CPCA_OUT)/$$m.report.json | $(cpca_value)); \
	    bytes=$$(grep -m1 '^  "storage_bytes"' $(CPCA_OUT)/$$m.report.json | $(cpca_value)); \
	    vd=$$($(IMGCMP) $(CPCA_OUT)/$$m.exr $(CPCA_OUT)/dense_$$b.exr --mask $(MITSUBA_MASK) | cut -d' ' -f2); \
	    vm=$$($(IMGCMP) $(CPCA_OUT)/$$m.exr $(OUT)/mc_reference.exr --mask $(MITSUBA_MASK) | cut -d' ' -f2); \
	    synth=$$(grep -m1 '"synthesis"' $(CPCA_OUT)/$$m.timings.json | $(cpca_value)); \
	    total=$$(grep -m1 '"total"' $(CPCA_OUT)/$$m.timings.json | $(cpca_value)); \
	    printf '%-26s %12.4e %10s %12s %12s %10.3f %10.3f\n' $$m "$$err" "$$bytes" "$$vd" "$$vm" "$$synth" "$$total"; \
	  done; \
	  for b in $(CPCA_BASES); do \
	    printf '%-26s %12s %10s %12s %12s\n' dense_$$b 0 $$(( $$(stat -c %s $(CPCA_OUT)/T_$${b}_vertices.npy) )) 0 \
	      "$$($(IMGCMP) $(CPCA_OUT)/dense_$$b.exr $(OUT)/mc_reference.exr --mask $(MITSUBA_MASK) | cut -d' ' -f2)"; \
	  done; } > $@.tmp && mv $@.tmp $@

.PHONY: cpca
cpca: $(CPCA_OUT)/report.txt
	@cat $<

DEMO_OUTPUTS += $(CPCA_OUT)/report.txt
