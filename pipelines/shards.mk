# Sharded precompute (issue 13): one raytrace-transport job split into SHARDS contiguous row
# ranges (`--shard I/K`), each a make target of its own so that `make -j` runs them side by side,
# joined by shard-merge into the bytes the unsharded run writes. pipelines/shard-job.sh holds
# the commands; pipelines/slurm/ runs the same job file as a Slurm job array.
#
#   make shards SCENE=… SHARDS=8 -j2      shards in parallel, then the merge
#   make shards-check …                   also the unsharded run, compared byte for byte
#   make slurm-precompute SCENE=… SHARDS=…   submit the same job to Slurm (pipelines/slurm/)
#   make slurm-progress …                 how far it is
#
# Knobs: SCENE SHARDS, and SH_ROWS (pixels | vertices), SH_BASIS (cube:R | sh:L), SH_WIDTH,
# SH_HEIGHT, SH_PIXEL_SAMPLES, SH_TEXEL_SAMPLES, SH_BOUNCES, SH_SEED, SH_THREADS (per shard),
# SH_FLAGS (more raytrace-transport flags), SH_DIR (where everything goes), SH_PARALLEL (Slurm:
# at most this many array tasks at once), SH_RETRIES (Slurm: requeues per task).

SHARDS ?= 8
SH_ROWS ?= pixels
SH_BASIS ?= cube:16
SH_WIDTH ?= 128
SH_HEIGHT ?=
SH_PIXEL_SAMPLES ?= 4
SH_TEXEL_SAMPLES ?= 1
SH_BOUNCES ?= 0
SH_SEED ?= 0
SH_THREADS ?= 1
SH_FLAGS ?=
SH_DIR ?= out/shards/$(basename $(notdir $(SCENE)))-$(SH_ROWS)-$(subst :,,$(SH_BASIS))-k$(SHARDS)
SH_PARALLEL ?= $(SHARDS)
SH_RETRIES ?= 2
SHARD_JOB := pipelines/shard-job.sh
SHARDMERGE := $(BIN)/shard-merge

# The job file: rewritten only when its contents change, so that a new knob reruns every shard
# and an unchanged one reruns none (make compares the file's time after the recipe).
SH_JOB := $(SH_DIR)/job.env
SH_ENV = SH_BIN=$(CURDIR)/$(BIN) SH_SCENE=$(abspath $(SCENE)) SH_ROWS=$(SH_ROWS) SH_BASIS=$(SH_BASIS) \
  SH_WIDTH=$(SH_WIDTH) SH_HEIGHT=$(SH_HEIGHT) SH_PIXEL_SAMPLES=$(SH_PIXEL_SAMPLES) \
  SH_TEXEL_SAMPLES=$(SH_TEXEL_SAMPLES) SH_BOUNCES=$(SH_BOUNCES) SH_SEED=$(SH_SEED) \
  SH_THREADS=$(SH_THREADS) SH_FLAGS='$(SH_FLAGS)' SH_SHARDS=$(SHARDS) SH_NAME=$(SH_NAME) \
  SH_DIR=$(abspath $(SH_DIR))
$(SH_JOB): FORCE
	@mkdir -p $(@D)
	@$(SH_ENV) $(SHARD_JOB) describe > $@.tmp
	@if cmp -s $@.tmp $@; then rm $@.tmp; else mv $@.tmp $@; fi

SH_NAME := T_$(subst :,,$(SH_BASIS))_$(SH_ROWS)
SH_INDICES := $(shell seq 0 $$(($(SHARDS) - 1)))
SH_SHARD_FILES := $(foreach i,$(SH_INDICES),$(SH_DIR)/shards/$(SH_NAME).shard-$(i)-of-$(SHARDS).npy)
SH_MERGED := $(SH_DIR)/$(SH_NAME).npy
SH_WHOLE := $(SH_DIR)/whole/$(SH_NAME).npy

$(SH_DIR)/shards/$(SH_NAME).shard-%-of-$(SHARDS).npy: $(SH_JOB) $(SCENE) $(RAYTRACE)
	@$(TIMED) "raytrace-transport shard $*/$(SHARDS)" $(SHARD_JOB) $(SH_JOB) shard $*

$(SH_MERGED): $(SH_SHARD_FILES) $(SHARDMERGE)
	@$(TIMED) "shard-merge $(SHARDS) shards" $(SHARD_JOB) $(SH_JOB) merge

$(SH_WHOLE): $(SH_JOB) $(SCENE) $(RAYTRACE)
	@$(TIMED) "raytrace-transport unsharded" $(SHARD_JOB) $(SH_JOB) whole

# shard-merge is built with the other tools when the Makefile lists it; until then, here.
ifeq ($(filter shard-merge,$(TOOLS)),)
.PRECIOUS: $(SHARDMERGE)
$(SHARDMERGE): FORCE
	@cargo build --quiet --profile $(PROFILE) --bin shard-merge
endif

.PHONY: shards shards-check shards-clean slurm-precompute slurm-progress
shards: $(SH_MERGED)
	@echo "merged: $(SH_MERGED)"

shards-check: $(SH_MERGED) $(SH_WHOLE)
	@cmp $(SH_MERGED) $(SH_WHOLE) && echo "$(SHARDS) shards merged: identical bytes to the unsharded run ($(SH_WHOLE))"

shards-clean:
	rm -rf $(SH_DIR)

# The Slurm side: the job file and the tools are made here (on the submitting machine, whose
# file system the cluster's nodes share); the array and the merge then run them.
slurm-precompute: $(SH_JOB) $(RAYTRACE) $(SHARDMERGE)
	@SH_PARALLEL=$(SH_PARALLEL) SH_RETRIES=$(SH_RETRIES) pipelines/slurm/submit.sh $(SH_JOB)

# progress.sh exits 1 while the job is still going: not an error here; 3 (stuck) is.
slurm-progress:
	@pipelines/slurm/progress.sh $(SH_JOB) || [ $$? = 1 ]
