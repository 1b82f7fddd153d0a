# The large benchmark scene of issue 12 (≥ 1.5 M triangles: a field of Loop-subdivided,
# displaced bunnies on a ground plane; trace/examples/large_scene.rs) and its stage table.
#
#   make large-scene   generate LARGE_DIR/large_scene.gltf + .bin (deterministic; not committed)
#   make bench-large   bench/large/run.sh: load/build, transports streamed through wavelet-encode,
#                      DTIT, relight, mc-render and img-compare on it (knobs LARGE_*, see the script)
#
# Variables: LARGE_DIR, LARGE_SCENE_ARGS (generator flags, e.g. --grid 3 --tall 1 --levels 1).

LARGE_DIR ?= bench/results/tmp/large
LARGE_SCENE_ARGS ?=
LARGE_SCENE := $(LARGE_DIR)/large_scene.gltf
LARGE_GENERATOR := target/release/examples/large_scene

.PHONY: large-scene bench-large
large-scene: $(LARGE_SCENE)

# The scene depends on the generator's source and the bunny, not on the generator's binary
# (cargo relinks it whenever anything in trace changes, which would regenerate the scene).
$(LARGE_SCENE): trace/examples/large_scene.rs assets/bunny/bunny_on_plane.gltf assets/bunny/bunny_on_plane.bin
	@cargo build --quiet --release -p relume-trace --example large_scene
	$(LARGE_GENERATOR) --out $(LARGE_DIR) $(LARGE_SCENE_ARGS)

bench-large: tools $(LARGE_SCENE)
	LARGE_DIR=$(LARGE_DIR) LARGE_SCENE_ARGS="$(LARGE_SCENE_ARGS)" bench/large/run.sh
