# Clustered PCA (Sloan, Hall, Hart & Snyder 2003): vertex transport of $(SCENE) in SH order 10
# and cube:16, clustered by k-means++ (`cluster`), compressed per cluster (`pca-fit`: static and
# iterative CPCA), and relit from the model (`relight MODEL.npz`, which projects the lighting
# once per frame onto every cluster mean and basis vector, then R multiply-adds per row).
#
# Variables (from the Makefile): RAYTRACE CLUSTER PCAFIT RELIGHT OUT, and SCENE ENV DEMO_RES
# THREADS TIMED. Knobs: CPCA_K (clusters), CPCA_R (components), CPCA_ITER (iterative passes),
# CPCA_BASES (transport bases, as file tags sh10 / cube16).
#
# `relight MODEL.npz --env ENV` on a pca-model is the interface the issue specifies (relight reads
# the model with pca_fit::PcaModel::read); the last rule assumes it.

CPCA_K ?= 64
CPCA_R ?= 8
CPCA_ITER ?= 10
CPCA_BASES ?= sh10 cube16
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

CPCA_MODELS := $(foreach b,$(CPCA_BASES),$(foreach m,static iterative,$(m)_$(b)_k$(CPCA_K)_r$(CPCA_R)))

# One line per model: relative squared error of the transport and storage (from pca-fit's
# report), relight ms/frame (from relight's timings).
$(CPCA_OUT)/report.txt: $(addprefix $(CPCA_OUT)/,$(addsuffix .exr,$(CPCA_MODELS)))
	@{ printf '%-28s %14s %12s %s\n' model rel_sq_error bytes "relight timings"; \
	  for m in $(CPCA_MODELS); do \
	    err=$$(grep -m1 '^  "relative_squared_error"' $(CPCA_OUT)/$$m.report.json | tr -dc '0-9.e+-'); \
	    bytes=$$(grep -m1 '^  "storage_bytes"' $(CPCA_OUT)/$$m.report.json | tr -dc '0-9'); \
	    printf '%-28s %14s %12s ' $$m "$$err" "$$bytes"; \
	    tr -d '\n ' < $(CPCA_OUT)/$$m.timings.json | head -c 200; echo; \
	  done; } > $@.tmp && mv $@.tmp $@

DEMO_OUTPUTS += $(CPCA_OUT)/report.txt
