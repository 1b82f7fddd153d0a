//! What loading a scene repaired or left out, said on stderr by every tool that loads one
//! (raytrace-transport, dtit-build, mc-render, relight), so that no repair is silent: one
//! `<tool>: warning: <scene>: <what>` line each (`formats::scene` module docs list the repairs;
//! their counts also go into the sidecar's `scene.repairs`).

use crate::Tool;
use formats::scene::Scene;

/// Prints `scene`'s repairs and skipped elements as warnings (none for a clean scene).
pub fn warn_scene(tool: &Tool, scene: &Scene) {
    for line in scene.warnings.messages() {
        tool.warn(format_args!("{}: {line}", scene.source.display()));
    }
}
