# Synthetic environment maps for the accuracy benchmarks (issue 14): small bright sources —
# lamps and windows indoors, suns, softboxes — beside a smooth overcast control, generated
# deterministically by formats/examples/synthetic_envmaps.rs (not committed as binaries).
#
#   make maps   MAPS_DIR/{interior_lamps,interior_window,night_lamps,sun_sky,sunset,studio,
#               overcast,ring_lights}.exr, MAPS_HEIGHT rows (width 2·MAPS_HEIGHT)
#
# With the two shipped maps (courtyard, sunrise) these are the ten of ALL_MAPS.

MAPS_DIR ?= bench/results/tmp/maps
MAPS_HEIGHT ?= 256
MAPS_GENERATOR := target/release/examples/synthetic_envmaps
SYNTHETIC_MAP_NAMES := interior_lamps interior_window night_lamps sun_sky sunset studio overcast ring_lights
SYNTHETIC_MAPS := $(foreach m,$(SYNTHETIC_MAP_NAMES),$(MAPS_DIR)/$(m).exr)
ALL_MAPS := assets/envmaps/courtyard.exr assets/envmaps/sunrise.exr $(SYNTHETIC_MAPS)

.PHONY: maps
maps: $(SYNTHETIC_MAPS)

# One generator run writes every map; the first map stands for all of them.
$(wordlist 2,100,$(SYNTHETIC_MAPS)): $(firstword $(SYNTHETIC_MAPS))
$(firstword $(SYNTHETIC_MAPS)): formats/examples/synthetic_envmaps.rs
	@cargo build --quiet --release -p relume-formats --example synthetic_envmaps
	$(MAPS_GENERATOR) $(MAPS_DIR) $(MAPS_HEIGHT) >/dev/null
