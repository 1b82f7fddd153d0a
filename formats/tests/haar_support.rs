//! Support solid angles of `haar:R` coefficients (used for area-weighted selection) against a
//! brute-force sum of texel solid angles and the closed form 4π/6 per face.

use formats::cubemap::{texel_solid_angle, CubeFace, CubeMapTexel};
use formats::haar::{support_solid_angles, FaceCoefficient, HaarCoefficient};
use std::f64::consts::PI;

#[test]
fn support_solid_angles_match_brute_force_sums() {
    for r in [4, 16] {
        let sa = support_solid_angles(r);
        assert_eq!(sa.len(), 6 * r * r);
        for (index, &got) in sa.iter().enumerate() {
            let c = HaarCoefficient::from_index(index, r);
            let rect = c.within.support(r);
            let mut expected = 0.0;
            for row in rect.row0..rect.row0 + rect.size {
                for col in rect.col0..rect.col0 + rect.size {
                    expected += texel_solid_angle(CubeMapTexel { face: c.face, row, col }, r);
                }
            }
            assert!((got - expected).abs() < 1e-12, "R={r} coefficient {index}: {got} vs {expected}");
        }
    }
}

#[test]
fn each_level_tiles_the_face() {
    let r = 32;
    let sa = support_solid_angles(r);
    for face in CubeFace::ALL {
        let base = face as usize * r * r;
        // The scaling function covers the face: 4π/6 by symmetry.
        assert!((sa[base] - 4.0 * PI / 6.0).abs() < 1e-12);
        // Every level's cells of one kind tile the face once.
        let mut s = 1;
        while s < r {
            let level_sum: f64 = (s * s..2 * s * s).map(|k| sa[base + k]).sum();
            assert!((level_sum - 4.0 * PI / 6.0).abs() < 1e-10, "level {s}");
            s *= 2;
        }
    }
    // The finest details near a face's centre cover less than those in its corners
    // (gnomonic projection), so area weighting does differ from unweighted ranking.
    let centre =
        FaceCoefficient::Detail { kind: formats::haar::DetailKind::Diagonal, size: r / 2, row: r / 4, col: r / 4 };
    let corner = FaceCoefficient::Detail { kind: formats::haar::DetailKind::Diagonal, size: r / 2, row: 0, col: 0 };
    assert!(sa[centre.index()] > 2.0 * sa[corner.index()]);
}
