//! The order of the triangles along the gathers' area line ([`crate::gathers`]): a stratum is
//! a stretch of that line, so it is one compact patch only where consecutive triangles touch.
//!
//! In scene order a tessellated quad is usually laid out row by row, and the line jumps from
//! the end of one row to the start of the next, on the quad's far side: the stratum over that
//! jump is two cells half a quad apart. On the Cornell box 261 of 4096 strata are split so,
//! at every row end — the floor's back edge and front edge, each wall's foot and top, where a
//! spot light's pool meets the walls. A gather then stands for both cells, the near-field
//! kernel integrates both with one radiosity, and a footprint average moves light between
//! them. [`StrataOrder::Connected`] chains the scene's runs instead: the triangles are cut
//! into maximal runs of consecutive, touching triangles (sharing a vertex position), and each
//! run is followed by an unused run that touches its last triangle (the lowest-numbered one,
//! reversed when it is its last triangle that touches), else by the next unused run in scene
//! order. A row-by-row grid becomes a boustrophedon and its strata stay whole (8 of 4096 split
//! on the Cornell box, at the jumps between separate objects).

use formats::scene::Scene;
use std::collections::HashMap;

/// How the triangles are laid along the area line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StrataOrder {
    /// Scene (file) order: the model of every earlier build.
    SceneOrder,
    /// Runs of touching triangles chained end to end (see the module docs).
    #[default]
    Connected,
}

impl StrataOrder {
    /// The name the CLI and the sidecar use.
    pub fn name(self) -> &'static str {
        match self {
            StrataOrder::SceneOrder => "scene-order",
            StrataOrder::Connected => "connected",
        }
    }
}

/// Whether triangles `a` and `b` touch: they share a vertex position, exactly (meshes often
/// repeat a position per face, so shared indices are not enough).
pub fn touch(scene: &Scene, a: usize, b: usize) -> bool {
    let corners = |t: usize| scene.triangles[t].map(|v| scene.positions[v as usize]);
    let (a, b) = (corners(a), corners(b));
    a.iter().any(|p| b.contains(p))
}

/// The triangle at each position of the area line (a permutation of the scene's triangles).
pub fn area_line(scene: &Scene, order: StrataOrder) -> Vec<u32> {
    let count = scene.triangles.len();
    if order == StrataOrder::SceneOrder || count == 0 {
        return (0..count as u32).collect();
    }
    // A vertex position as exact bits (+0.0 for −0.0, as `==` has it), to find runs by their
    // end triangles' corners.
    let key = |v: u32| scene.positions[v as usize].to_array().map(|c| (c + 0.0).to_bits());
    let corners: Vec<[[u32; 3]; 3]> = scene.triangles.iter().map(|t| t.map(key)).collect();
    let touch = |a: usize, b: usize| touch(scene, a, b);

    let mut runs: Vec<(usize, usize)> = Vec::new(); // [first, last] in scene order
    let mut first = 0;
    for t in 1..=count {
        if t == count || !touch(t - 1, t) {
            runs.push((first, t - 1));
            first = t;
        }
    }
    // Runs by the vertex positions of their two end triangles.
    let mut ends: HashMap<[u32; 3], Vec<usize>> = HashMap::new();
    for (r, &(a, b)) in runs.iter().enumerate() {
        for p in corners[a].iter().chain(&corners[b]) {
            let list = ends.entry(*p).or_default();
            if list.last() != Some(&r) {
                list.push(r);
            }
        }
    }
    let mut used = vec![false; runs.len()];
    let mut line = Vec::with_capacity(count);
    let mut next_unused = 0;
    let mut current = 0;
    loop {
        used[current] = true;
        let (a, b) = runs[current];
        let reversed = line.last().is_some_and(|&last: &u32| !touch(last as usize, a) && touch(last as usize, b));
        if reversed {
            line.extend((a..=b).rev().map(|t| t as u32));
        } else {
            line.extend((a..=b).map(|t| t as u32));
        }
        let last = *line.last().unwrap_or(&0) as usize;
        let touching = corners[last]
            .iter()
            .filter_map(|p| ends.get(p))
            .flatten()
            .copied()
            .filter(|&r| !used[r] && (touch(last, runs[r].0) || touch(last, runs[r].1)))
            .min();
        current = match touching {
            Some(r) => r,
            None => {
                while next_unused < runs.len() && used[next_unused] {
                    next_unused += 1;
                }
                if next_unused == runs.len() {
                    break;
                }
                next_unused
            }
        };
    }
    debug_assert_eq!(line.len(), count);
    line
}
