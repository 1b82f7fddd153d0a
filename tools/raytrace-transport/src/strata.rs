//! Jittered stratification of the unit square for any sample count.
//!
//! `trace::sampling::jittered` covers square counts n²; texel and pixel sample counts are
//! arbitrary, so a count S is split into the most nearly square nx × ny grid with nx·ny = S
//! (nx the largest divisor of S not above √S: 4 → 2×2, 6 → 2×3, 7 → 1×7), one jittered sample
//! per cell (Cook 1986, "Stochastic sampling in computer graphics", §4).

use trace::sampling::Rng;

/// An nx × ny grid of strata over [0,1)².
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Strata {
    pub nx: usize,
    pub ny: usize,
    inv_nx: f32,
    inv_ny: f32,
}

impl Strata {
    /// The most nearly square grid with exactly `count` (≥ 1) cells.
    pub fn for_count(count: usize) -> Strata {
        assert!(count > 0, "a stratification needs at least one sample");
        let mut nx = (count as f64).sqrt() as usize;
        while nx > 1 && count % nx != 0 {
            nx -= 1;
        }
        let nx = nx.max(1);
        let ny = count / nx;
        Strata { nx, ny, inv_nx: 1.0 / nx as f32, inv_ny: 1.0 / ny as f32 }
    }

    pub fn count(&self) -> usize {
        self.nx * self.ny
    }

    /// Sample k (k = j·nx + i) jittered inside cell (i, j): ((i + ξ₁)/nx, (j + ξ₂)/ny), in [0,1)².
    #[inline]
    pub fn sample(&self, k: usize, rng: &mut Rng) -> (f32, f32) {
        let (i, j) = (k % self.nx, k / self.nx);
        let x = (i as f32 + rng.next_f32()) * self.inv_nx;
        let y = (j as f32 + rng.next_f32()) * self.inv_ny;
        // Rounding can reach 1.0 for ξ just below 1; keep the sample inside its square.
        (x.min(ONE_MINUS_EPS), y.min(ONE_MINUS_EPS))
    }
}

const ONE_MINUS_EPS: f32 = 1.0 - f32::EPSILON / 2.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_are_exact_and_nearly_square() {
        for (count, nx, ny) in [(1, 1, 1), (2, 1, 2), (4, 2, 2), (6, 2, 3), (7, 1, 7), (12, 3, 4), (16, 4, 4)] {
            let s = Strata::for_count(count);
            assert_eq!((s.nx, s.ny), (nx, ny), "count {count}");
            assert_eq!(s.count(), count);
        }
    }

    #[test]
    fn each_sample_stays_in_its_cell() {
        let s = Strata::for_count(6);
        let mut rng = Rng::for_stream(3, 9);
        for round in 0..200 {
            for k in 0..6 {
                let (x, y) = s.sample(k, &mut rng);
                let (i, j) = (k % s.nx, k / s.nx);
                assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y), "round {round}");
                // Inside the cell up to rounding of (i + ξ)/n at the cell's upper edge.
                let tol = 1e-6;
                assert!(x >= i as f32 / s.nx as f32 - tol && x <= (i + 1) as f32 / s.nx as f32 + tol);
                assert!(y >= j as f32 / s.ny as f32 - tol && y <= (j + 1) as f32 / s.ny as f32 + tol);
            }
        }
    }
}
