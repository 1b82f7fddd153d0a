//! Adaptive texel visibility: one ray per texel first, more only where visibility is mixed.
//!
//! One jittered ray per texel decides a texel's visibility all or nothing, so a texel that an
//! occluder's outline crosses gets 0 or its whole solid angle, and a small bright source behind
//! such a texel aliases. Visibility is piecewise constant with outlines, so a texel can only be
//! partly visible where its first-pass ray disagrees with a neighbour's (the 8 around it on the
//! cube, across face edges too, [`TexelTable::neighbours`]): the classic first-pass-then-refine
//! scheme of adaptive supersampling (Whitted 1980; Mitchell 1987). Such texels are sampled
//! again with a stratified grid of fresh rays, which replaces the first ray's estimate (it is
//! not averaged in: the decision to refine depends on it). Texels where every first-pass ray
//! agrees keep the first pass as it is, so a point without a mixed texel gives exactly the row
//! of `--texel-samples 1` and casts no extra ray. A texel that no geometry can occlude
//! ([`crate::occluders`]) counts as what its ray would have seen (visible), and its refined
//! rays are skipped too, so the texels refined, and the rows, do not depend on the skip test
//! (or on the tree behind it): they are those of `--no-skip`. The refined rays draw their random numbers after the point's first pass, from
//! the point's own stream: rows stay a function of the output alone (any thread count, shards).
//! An occluder smaller than a texel that every first-pass ray of its neighbourhood misses is
//! missed, as in any such scheme.

use crate::texels::TexelTable;
use trace::sampling::Strata;

/// How the texels of a point are sampled.
#[derive(Clone, Copy, Debug)]
pub enum TexelSampling {
    /// The same stratified, jittered grid in every texel above the horizon.
    Fixed(Strata),
    /// One jittered ray per texel, then the `refine` grid (fresh rays) in texels whose
    /// visibility is mixed (module docs).
    Adaptive { refine: Strata },
}

impl TexelSampling {
    /// The grid of every texel's first (for `Fixed`: only) pass.
    pub fn first_pass(&self) -> Strata {
        match *self {
            TexelSampling::Fixed(strata) => strata,
            TexelSampling::Adaptive { .. } => Strata::for_count(1),
        }
    }
}

/// What a point's first pass learnt about one texel's visibility (one byte per texel).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Seen {
    /// Not examined: wholly below the horizon (or the point's first pass has not reached it).
    Below,
    /// Its sample fell below the horizon inside a straddling texel: no visibility known.
    Unknown,
    /// Its ray escaped.
    Visible,
    /// Its ray hit something.
    Occluded,
}

impl Seen {
    /// The visibility it saw, if any.
    #[inline]
    fn visibility(self) -> Option<bool> {
        match self {
            Seen::Visible => Some(true),
            Seen::Occluded => Some(false),
            Seen::Below | Seen::Unknown => None,
        }
    }
}

/// Whether texel `texel` needs more rays: it was sampled (not wholly below the horizon) and
/// the visibilities seen in it and its 8 neighbours are not all the same (where its own ray
/// saw nothing, any disagreement among the neighbours counts).
pub fn is_mixed(table: &TexelTable, seen: &[Seen], texel: usize) -> bool {
    let own = match seen[texel] {
        Seen::Below => return false,
        s => s.visibility(),
    };
    let mut first = own;
    for n in table.neighbours(texel) {
        match (first, seen[n].visibility()) {
            (_, None) => {}
            (None, v) => first = v,
            (Some(a), Some(b)) if a != b => return true,
            _ => {}
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A shadowed disc of texels on one face: only texels along its outline (both sides) are
    /// mixed; those below the horizon never are.
    #[test]
    fn only_texels_next_to_a_disagreeing_neighbour_are_mixed() {
        let r = 8;
        let table = TexelTable::new(r);
        let mut seen = vec![Seen::Visible; table.texel_count()];
        // Face 0, rows 2..5 × cols 2..5 occluded.
        for row in 2..5 {
            for col in 2..5 {
                seen[row * r + col] = Seen::Occluded;
            }
        }
        let mixed: Vec<usize> = (0..r * r).filter(|&t| is_mixed(&table, &seen, t)).collect();
        // The 5×5 block around it minus its centre texel (3, 3), whose neighbours all agree.
        let want: Vec<usize> =
            (1..6).flat_map(|row| (1..6).map(move |col| row * r + col)).filter(|&t| t != 3 * r + 3).collect();
        assert_eq!(mixed, want);
        // Other faces are uniform.
        assert!((r * r..table.texel_count()).all(|t| !is_mixed(&table, &seen, t)));
        seen[r + 1] = Seen::Below;
        assert!(!is_mixed(&table, &seen, r + 1));
        // A texel whose own sample saw nothing is mixed only where its neighbours disagree.
        seen[3 * r + 3] = Seen::Unknown;
        assert!(!is_mixed(&table, &seen, 3 * r + 3));
        seen[3 * r + 5] = Seen::Unknown;
        assert!(is_mixed(&table, &seen, 3 * r + 5));
    }

    /// Across a face edge: an occluded texel on face 0's border makes the texels beside it on
    /// the next face mixed.
    #[test]
    fn mixed_texels_reach_across_face_edges() {
        let r = 4;
        let table = TexelTable::new(r);
        let mut seen = vec![Seen::Visible; table.texel_count()];
        let border = r + (r - 1); // face 0, row 1, last column
        seen[border] = Seen::Occluded;
        let across: Vec<usize> = table.neighbours(border).into_iter().filter(|&n| n / (r * r) != 0).collect();
        assert!(!across.is_empty());
        for n in across {
            assert!(is_mixed(&table, &seen, n), "texel {n} of face {}", n / (r * r));
        }
    }
}
