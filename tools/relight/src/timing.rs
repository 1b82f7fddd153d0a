//! Per-frame timings summarised as medians (robust to the first frame's cold caches and to
//! other processes on the machine), in the `--timings` JSON layout.

use crate::relighter::FrameTiming;
use serde::Serialize;
use std::time::Duration;

/// Median milliseconds per frame of each stage.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StageMilliseconds {
    /// Rotating the map and projecting it into the basis.
    pub projection: f64,
    /// The model's synthesis (mat-vec) and albedo.
    pub synthesis: f64,
    /// Building the image (G-buffer resolve or reshape).
    pub image: f64,
    /// The whole frame (median of the per-frame totals).
    pub total: f64,
}

/// What `--timings` writes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TimingReport {
    pub frames: usize,
    pub threads: usize,
    /// Matrix rows and columns.
    pub rows: usize,
    pub cols: usize,
    pub outputs: usize,
    pub basis: String,
    /// What ran (model kind, kernel).
    pub model: String,
    pub median_ms: StageMilliseconds,
}

impl TimingReport {
    /// Summarises the frames' timings (at least one).
    pub fn new(
        timings: &[FrameTiming],
        threads: usize,
        shape: (usize, usize),
        outputs: usize,
        basis: String,
        model: String,
    ) -> TimingReport {
        assert!(!timings.is_empty(), "no frames timed");
        let median = |stage: fn(&FrameTiming) -> Duration| {
            median_ms(timings.iter().map(|t| stage(t).as_secs_f64() * 1e3).collect())
        };
        TimingReport {
            frames: timings.len(),
            threads,
            rows: shape.0,
            cols: shape.1,
            outputs,
            basis,
            model,
            median_ms: StageMilliseconds {
                projection: median(|t| t.projection),
                synthesis: median(|t| t.synthesis),
                image: median(|t| t.image),
                total: median(FrameTiming::total),
            },
        }
    }

    /// One line for stderr.
    pub fn summary(&self) -> String {
        let m = &self.median_ms;
        format!(
            "{} frame(s), {} thread(s), {} × {} ({}): median ms/frame: projection {:.3}, synthesis {:.3}, \
             image {:.3}, total {:.3}",
            self.frames, self.threads, self.rows, self.cols, self.basis, m.projection, m.synthesis, m.image, m.total
        )
    }
}

/// Median (mean of the middle two for an even count).
pub(crate) fn median_ms(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians_per_stage() {
        let ms = Duration::from_millis;
        let t = |p, s, i| FrameTiming { projection: ms(p), synthesis: ms(s), image: ms(i) };
        let report = TimingReport::new(
            &[t(9, 1, 1), t(1, 5, 1), t(2, 2, 1), t(3, 3, 1)],
            2,
            (6, 4),
            6,
            "sh:2".into(),
            "dense".into(),
        );
        assert_eq!(report.median_ms.projection, 2.5);
        assert_eq!(report.median_ms.synthesis, 2.5);
        assert_eq!(report.median_ms.image, 1.0);
        // Totals 11, 7, 5, 7 → 7.
        assert_eq!(report.median_ms.total, 7.0);
        assert_eq!(report.frames, 4);
    }
}
