//! Piecewise-constant distributions sampled by inverting their CDF (pbrt-v4 §A.4.2
//! `PiecewiseConstant1D`, `PiecewiseConstant2D`), in f64: a 1024 × 512 lat-long map has half a
//! million cells, and an f32 CDF would lose the small ones.
//!
//! The inversion starts from a guide table (the cut-point method of Chen & Asau 1974; Devroye
//! 1986, §III.2.4): entry k holds the cell containing u = k/G, so a lookup jumps to the right
//! neighbourhood and walks a few cells instead of binary-searching the whole CDF (ten or more
//! dependent, cache-missing loads for a 1024-cell row). The result is exactly the cell a binary
//! search finds, so stratified inputs stay stratified (an alias table would scramble them).
//!
//! Both work on cell indices plus the fractional position inside the chosen cell, so a caller
//! can map the remaining uniform variable onto the cell's own parametrisation (the environment
//! sampler maps it to equal solid angle inside a lat-long texel).

/// A distribution over `n` cells with probabilities proportional to non-negative weights.
#[derive(Clone, Debug)]
pub struct Distribution1D {
    /// cdf[0] = 0, cdf[n] = 1, non-decreasing.
    cdf: Vec<f64>,
    total: f64,
    /// `guide[k]`: the cell containing u = k / guide.len() (one entry per cell).
    guide: Vec<u32>,
}

impl Distribution1D {
    /// `weights` must be finite and non-negative with a positive sum.
    pub fn new(weights: &[f64]) -> Distribution1D {
        debug_assert!(weights.iter().all(|w| w.is_finite() && *w >= 0.0));
        let mut cdf = Vec::with_capacity(weights.len() + 1);
        let mut running = 0.0;
        cdf.push(0.0);
        for &w in weights {
            running += w;
            cdf.push(running);
        }
        let total = running;
        assert!(total > 0.0, "a distribution needs a positive total weight");
        for c in &mut cdf {
            *c /= total;
        }
        // Guard against the last partial sum rounding below 1.
        *cdf.last_mut().expect("n+1 entries") = 1.0;
        let guide = guide_table(&cdf);
        Distribution1D { cdf, total, guide }
    }

    pub fn len(&self) -> usize {
        self.cdf.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sum of the weights it was built from.
    pub fn total(&self) -> f64 {
        self.total
    }

    /// Probability of cell `i`.
    pub fn probability(&self, i: usize) -> f64 {
        self.cdf[i + 1] - self.cdf[i]
    }

    /// The cell containing `u ∈ [0, 1)` and the position of `u` inside that cell's CDF
    /// interval, in [0, 1). Cells of probability zero are never returned.
    pub fn sample(&self, u: f64) -> (usize, f64) {
        // The cell i with cdf[i] <= u < cdf[i+1]; among equal cdf values (zero-probability
        // cells) the last one, which is the start of a live cell.
        let n = self.len();
        let k = ((u * self.guide.len() as f64) as usize).min(self.guide.len() - 1);
        let mut i = self.guide[k] as usize;
        // u·G can round up to the next bucket: step back where the guide overshot.
        while i > 0 && self.cdf[i] > u {
            i -= 1;
        }
        while i + 1 < n && self.cdf[i + 1] <= u {
            i += 1;
        }
        let p = self.probability(i);
        let frac = if p > 0.0 { ((u - self.cdf[i]) / p).clamp(0.0, 1.0 - f64::EPSILON) } else { 0.0 };
        (i, frac)
    }
}

/// One guide entry per cell: entry k is the last cell i with cdf[i] <= k/G (G = cell count).
fn guide_table(cdf: &[f64]) -> Vec<u32> {
    let n = cdf.len() - 1;
    let mut guide = Vec::with_capacity(n);
    let mut i = 0;
    for k in 0..n {
        let u = k as f64 / n as f64;
        while i + 1 < n && cdf[i + 1] <= u {
            i += 1;
        }
        guide.push(i as u32);
    }
    guide
}

/// A distribution over the cells of a `width × height` grid (row-major weights): a marginal
/// over rows and one conditional per row.
#[derive(Clone, Debug)]
pub struct Distribution2D {
    width: usize,
    rows: Distribution1D,
    /// One conditional per row; `None` for rows of zero weight (never sampled).
    columns: Vec<Option<Distribution1D>>,
}

impl Distribution2D {
    /// `weights[y·width + x]`, finite, non-negative, positive sum.
    pub fn new(weights: &[f64], width: usize, height: usize) -> Distribution2D {
        assert_eq!(weights.len(), width * height);
        let row_weights: Vec<f64> = weights.chunks_exact(width).map(|row| row.iter().sum::<f64>()).collect();
        let columns = weights
            .chunks_exact(width)
            .zip(&row_weights)
            .map(|(row, &total)| (total > 0.0).then(|| Distribution1D::new(row)))
            .collect();
        Distribution2D { width, rows: Distribution1D::new(&row_weights), columns }
    }

    /// Probability of cell (x, y).
    pub fn probability(&self, x: usize, y: usize) -> f64 {
        match &self.columns[y] {
            Some(columns) => self.rows.probability(y) * columns.probability(x),
            None => 0.0,
        }
    }

    /// Cell (x, y) for (u1, u2) ∈ [0,1)² and the fractional position inside it (fx, fy), each
    /// uniform in [0,1) given the cell.
    pub fn sample(&self, u1: f64, u2: f64) -> ((usize, usize), (f64, f64)) {
        let (y, fy) = self.rows.sample(u2);
        let columns = self.columns[y].as_ref().expect("rows of zero weight are never sampled");
        let (x, fx) = columns.sample(u1);
        debug_assert!(x < self.width);
        ((x, y), (fx, fy))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_inverts_the_cdf_and_skips_empty_cells() {
        let d = Distribution1D::new(&[0.0, 1.0, 0.0, 3.0, 0.0]);
        assert_eq!(d.len(), 5);
        assert!((d.probability(1) - 0.25).abs() < 1e-15);
        assert!((d.probability(3) - 0.75).abs() < 1e-15);
        assert_eq!(d.sample(0.0), (1, 0.0));
        let (i, f) = d.sample(0.125);
        assert_eq!(i, 1);
        assert!((f - 0.5).abs() < 1e-12);
        assert_eq!(d.sample(0.25).0, 3);
        let (i, f) = d.sample(0.999_999);
        assert_eq!(i, 3);
        assert!(f < 1.0);
    }

    /// The guide table finds exactly the cell of a binary search over the CDF (the plain
    /// inversion, pbrt-v4 §A.4.2), zero-weight runs and bucket edges included.
    #[test]
    fn guided_inversion_equals_binary_search() {
        let mut rng = crate::sampling::Rng::for_stream(9, 0);
        let mut weights: Vec<f64> = (0..777).map(|_| rng.next_f64().powi(8)).collect();
        for w in &mut weights[100..300] {
            *w = 0.0;
        }
        weights[500] = 1e4;
        let d = Distribution1D::new(&weights);
        let binary = |u: f64| d.cdf.partition_point(|&c| c <= u).clamp(1, d.len()) - 1;
        let edges = (0..d.len()).map(|k| k as f64 / d.len() as f64);
        let cdf_values = d.cdf[..d.len()].to_vec();
        let randoms: Vec<f64> = (0..100_000).map(|_| rng.next_f64()).collect();
        for u in edges.chain(cdf_values).chain(randoms) {
            for u in [u, u.next_down().max(0.0), u.next_up().min(1.0 - f64::EPSILON / 2.0)] {
                assert_eq!(d.sample(u).0, binary(u), "u = {u}");
            }
        }
    }

    #[test]
    fn two_d_probabilities_are_the_normalised_weights() {
        let w = [1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.0, 4.0];
        let d = Distribution2D::new(&w, 3, 3);
        for y in 0..3 {
            for x in 0..3 {
                assert!((d.probability(x, y) - w[y * 3 + x] / 10.0).abs() < 1e-15);
            }
        }
        // Row 1 has no weight and is never chosen, whatever u2.
        for k in 0..1000 {
            let u = (k as f64 + 0.5) / 1000.0;
            let ((x, y), _) = d.sample(u, u);
            assert!(y != 1 && w[y * 3 + x] > 0.0);
        }
    }
}
