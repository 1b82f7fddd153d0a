//! k-means against independent truth: known blob partitions, brute-force nearest centroids,
//! the D² sampling law of k-means++, and exact fixed points on duplicate rows.

use cluster::seeding::{kmeans_plus_plus, random_distinct_rows, row_norms};
use cluster::{kmeans, ClusterError, Init, KMeansConfig, KMeansResult, Points, Progress, StopRule};
use rng::Rng;

/// `blobs` Gaussian blobs of `per_blob` rows in `dim` dimensions, centres 100σ apart.
fn blobs(blobs: usize, per_blob: usize, dim: usize, seed: u64) -> (Vec<f32>, Vec<usize>) {
    let mut rng = Rng::for_stream(seed, 0);
    let mut gauss = move || {
        let (u1, u2) = (1.0 - rng.next_f64(), rng.next_f64());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    };
    let centres: Vec<f64> = (0..blobs * dim).map(|_| 100.0 * gauss()).collect();
    let mut data = Vec::new();
    let mut truth = Vec::new();
    for i in 0..blobs * per_blob {
        let b = i % blobs; // interleaved, so blob membership is not the row order
        for t in 0..dim {
            data.push((centres[b * dim + t] + gauss()) as f32);
        }
        truth.push(b);
    }
    (data, truth)
}

/// Same partition up to a relabelling.
fn same_partition(labels: &[u32], truth: &[usize]) -> bool {
    let mut map = std::collections::HashMap::new();
    let mut inverse = std::collections::HashMap::new();
    labels.iter().zip(truth).all(|(&l, &t)| *map.entry(l).or_insert(t) == t && *inverse.entry(t).or_insert(l) == l)
}

fn brute_force_inertia(data: &[f32], dim: usize, labels: &[u32], centroids: &[f32]) -> f64 {
    labels
        .iter()
        .enumerate()
        .map(|(i, &l)| {
            (0..dim).map(|t| (data[i * dim + t] as f64 - centroids[l as usize * dim + t] as f64).powi(2)).sum::<f64>()
        })
        .sum()
}

fn run(data: &[f32], dim: usize, cfg: &KMeansConfig) -> Result<KMeansResult, ClusterError> {
    let points = Points::new(data.len() / dim, dim, data)?;
    kmeans(&points, cfg, &mut |_| {})
}

#[test]
fn kmeans_plus_plus_finds_well_separated_blobs() {
    let (data, truth) = blobs(6, 50, 12, 7);
    for seed in 0..5 {
        let cfg = KMeansConfig { seed, ..KMeansConfig::new(6) };
        let r = run(&data, 12, &cfg).unwrap();
        assert!(same_partition(&r.labels, &truth), "seed {seed}: blobs not recovered");
        assert!(r.converged);
        // The centroids are the blob means, so the inertia is the within-blob scatter.
        let mut means = vec![0.0f64; 6 * 12];
        for (i, &b) in truth.iter().enumerate() {
            for t in 0..12 {
                means[b * 12 + t] += data[i * 12 + t] as f64 / 50.0;
            }
        }
        let within: f64 = truth
            .iter()
            .enumerate()
            .map(|(i, &b)| (0..12).map(|t| (data[i * 12 + t] as f64 - means[b * 12 + t]).powi(2)).sum::<f64>())
            .sum();
        assert!((r.inertia - within).abs() <= 1e-5 * within, "inertia {} vs {within}", r.inertia);
    }
}

#[test]
fn result_is_a_lloyd_fixed_point_with_non_increasing_inertia() {
    // Overlapping blobs: many iterations, many relabellings.
    let (mut data, _) = blobs(5, 80, 6, 3);
    for v in data.iter_mut() {
        *v *= 0.02;
    }
    for init in [Init::KMeansPlusPlus, Init::Random] {
        let cfg = KMeansConfig { init, tol: 0.0, ..KMeansConfig::new(9) };
        let r = run(&data, 6, &cfg).unwrap();
        for w in r.inertia_history.windows(2) {
            assert!(w[1] <= w[0] * (1.0 + 1e-12), "inertia went up: {:?}", r.inertia_history);
        }
        assert!(r.converged);
        // Every row sits at its nearest centroid (brute force) ...
        for i in 0..data.len() / 6 {
            let d = |j: usize| {
                (0..6).map(|t| (data[i * 6 + t] as f64 - r.centroids[j * 6 + t] as f64).powi(2)).sum::<f64>()
            };
            let own = d(r.labels[i] as usize);
            assert!((0..9).all(|j| own <= d(j) * (1.0 + 1e-5) + 1e-12), "row {i} not at its nearest centroid");
        }
        // ... every centroid is the mean of its rows, and the reported inertia is the real one.
        for j in 0..9 {
            let members: Vec<usize> = (0..r.labels.len()).filter(|&i| r.labels[i] == j as u32).collect();
            assert_eq!(members.len(), r.sizes[j]);
            assert!(!members.is_empty(), "cluster {j} empty");
            for t in 0..6 {
                let mean = members.iter().map(|&i| data[i * 6 + t] as f64).sum::<f64>() / members.len() as f64;
                assert!((mean - r.centroids[j * 6 + t] as f64).abs() <= 1e-5 * (1.0 + mean.abs()));
            }
        }
        let brute = brute_force_inertia(&data, 6, &r.labels, &r.centroids);
        assert!((brute - r.inertia).abs() <= 1e-6 * brute);
    }
}

/// The centroid shifts of every update step, from the progress callback.
fn shifts(data: &[f32], dim: usize, cfg: &KMeansConfig) -> (KMeansResult, Vec<(f64, f64)>) {
    let points = Points::new(data.len() / dim, dim, data).unwrap();
    let mut seen = Vec::new();
    let r = kmeans(&points, cfg, &mut |p| {
        if let Progress::Iteration { total_squared_shift, max_shift, .. } = p {
            seen.push((total_squared_shift, max_shift));
        }
    })
    .unwrap();
    (r, seen)
}

#[test]
fn stop_rules_compare_the_shift_with_scikit_learns_and_the_strict_threshold() {
    let (mut data, _) = blobs(6, 60, 5, 9);
    for v in data.iter_mut() {
        *v *= 0.03; // overlapping blobs: a long run of shrinking shifts
    }
    let (n, d) = (data.len() / 5, 5);
    // Population variance per column, averaged (numpy's np.var(X, axis=0).mean()), and the
    // RMS distance to the mean row, computed here independently of the library.
    let col_mean = |j: usize| (0..n).map(|i| data[i * d + j] as f64).sum::<f64>() / n as f64;
    let col_var: Vec<f64> = (0..d)
        .map(|j| (0..n).map(|i| (data[i * d + j] as f64 - col_mean(j)).powi(2)).sum::<f64>() / n as f64)
        .collect();
    let mean_variance = col_var.iter().sum::<f64>() / d as f64;
    let rms = (col_var.iter().sum::<f64>()).sqrt();
    let tol = 1e-3;
    for (stop, threshold) in [(StopRule::TotalShift, tol * mean_variance), (StopRule::MaxShift, tol * rms)] {
        let cfg = KMeansConfig { k: 10, tol, stop, ..KMeansConfig::new(10) };
        let (r, seen) = shifts(&data, d, &cfg);
        assert!(r.converged);
        let pick = |s: &(f64, f64)| if stop == StopRule::TotalShift { s.0 } else { s.1 };
        // Every step but the last moved more than the threshold, the last at most that (this
        // data stops by the tolerance well before its labels reach a fixed point).
        let (last, before) = seen.split_last().unwrap();
        assert!(before.iter().all(|s| pick(s) > threshold), "{stop:?} stopped late: {seen:?}");
        assert!(pick(last) <= threshold, "{stop:?} did not stop by the tolerance: {seen:?}");
        assert_eq!(r.iterations, seen.len());
    }
    // The strict rule never stops earlier than scikit-learn's at this tolerance.
    let total = run(&data, d, &KMeansConfig { k: 10, tol, ..KMeansConfig::new(10) }).unwrap();
    let strict =
        run(&data, d, &KMeansConfig { k: 10, tol, stop: StopRule::MaxShift, ..KMeansConfig::new(10) }).unwrap();
    assert!(strict.iterations >= total.iterations);
}

/// Greedy k-means++ straight from its definition (Arthur & Vassilvitskii 2007 §2.2 and §6):
/// every distance computed in f64, no pruning; the same random draws as the library
/// (`Rng::for_stream(seed, step)`, first row of cumulative weight above u·potential).
fn naive_greedy_kmeans_plus_plus(data: &[f32], dim: usize, k: usize, candidates: usize, seed: u64) -> Vec<usize> {
    let n = data.len() / dim;
    let d2 = |a: usize, b: usize| {
        (0..dim).map(|t| (data[a * dim + t] as f64 - data[b * dim + t] as f64).powi(2)).sum::<f64>()
    };
    let first = ((Rng::for_stream(seed, 0).next_f64() * n as f64) as usize).min(n - 1);
    let mut chosen = vec![first];
    let mut nearest: Vec<f64> = (0..n).map(|r| d2(r, first)).collect();
    for step in 1..k {
        let mut rng = Rng::for_stream(seed, step as u64);
        let prefix: Vec<f64> = nearest
            .iter()
            .scan(0.0, |a, d| {
                *a += d;
                Some(*a)
            })
            .collect();
        let potential = prefix[n - 1];
        let picks: Vec<usize> = (0..candidates)
            .map(|_| {
                let target = rng.next_f64() * potential;
                prefix.partition_point(|&c| c <= target).min(n - 1)
            })
            .collect();
        let total = |c: usize| (0..n).map(|r| nearest[r].min(d2(r, c))).sum::<f64>();
        let best = picks.iter().copied().fold(picks[0], |b, c| if total(c) < total(b) { c } else { b });
        for r in 0..n {
            nearest[r] = nearest[r].min(d2(r, best));
        }
        chosen.push(best);
    }
    chosen
}

#[test]
fn pruned_kmeans_plus_plus_draws_the_seeds_of_the_unpruned_definition() {
    // Overlapping blobs, centred as `kmeans` centres them: the triangle-inequality pruning
    // must not change a single draw.
    let (mut data, _) = blobs(12, 30, 8, 21);
    for v in data.iter_mut() {
        *v *= 0.05;
    }
    let points = Points::new(data.len() / 8, 8, &data).unwrap();
    let norms = row_norms(&points);
    for (k, candidates, seed) in [(25, 1, 0), (25, 5, 1), (40, 3, 2), (60, 2, 3)] {
        let (rows, potential) = kmeans_plus_plus(&points, &norms, k, candidates, seed);
        let want = naive_greedy_kmeans_plus_plus(&data, 8, k, candidates, seed);
        assert_eq!(rows, want, "K = {k}, {candidates} candidates, seed {seed}");
        let brute: f64 = (0..points.rows())
            .map(|r| {
                want.iter()
                    .map(|&c| (0..8).map(|t| (data[r * 8 + t] as f64 - data[c * 8 + t] as f64).powi(2)).sum::<f64>())
                    .fold(f64::INFINITY, f64::min)
            })
            .sum();
        assert!((potential - brute).abs() <= 1e-5 * brute, "potential {potential} vs {brute}");
    }
}

#[test]
fn classic_kmeans_plus_plus_draws_proportional_to_squared_distance() {
    // Points 0, 1, 3 on a line. Given the first seed at 0, the second is 1 with probability
    // 1/(1 + 9) and 3 with probability 9/10 (Arthur & Vassilvitskii 2007, D² weighting).
    let data = [0.0f32, 1.0, 3.0];
    let points = Points::new(3, 1, &data).unwrap();
    let norms = row_norms(&points);
    let (mut first_zero, mut then_one) = (0usize, 0usize);
    for seed in 0..6000 {
        let (rows, _) = kmeans_plus_plus(&points, &norms, 2, 1, seed);
        if rows[0] == 0 {
            first_zero += 1;
            then_one += (rows[1] == 1) as usize;
        }
    }
    let p = then_one as f64 / first_zero as f64;
    let sigma = (0.1 * 0.9 / first_zero as f64).sqrt();
    assert!((first_zero as f64 - 2000.0).abs() < 5.0 * (6000.0f64 * (1.0 / 3.0) * (2.0 / 3.0)).sqrt());
    assert!((p - 0.1).abs() < 5.0 * sigma, "P(second = 1 | first = 0) = {p}, expected 0.1");
}

#[test]
fn duplicate_and_zero_rows_cluster_exactly() {
    // Three distinct rows (zero, a, b), each repeated; K = 3 puts each value in its own cluster.
    let a = [1.0f32, 2.0, 3.0];
    let b = [-4.0f32, 0.5, 8.0];
    let zero = [0.0f32, -0.0, 0.0];
    let pattern = [0, 1, 0, 0, 2, 1, 0, 2, 2, 0, 0, 1];
    let data: Vec<f32> = pattern.iter().flat_map(|&p| [zero, a, b][p]).collect();
    for init in [Init::KMeansPlusPlus, Init::Random] {
        for seed in 0..8 {
            let r = run(&data, 3, &KMeansConfig { init, seed, ..KMeansConfig::new(3) }).unwrap();
            assert!(same_partition(&r.labels, &pattern.map(|p| p)), "{init:?} seed {seed}");
            assert_eq!(r.inertia, 0.0);
            assert!(r.seed_rows.iter().map(|&s| pattern[s]).collect::<std::collections::HashSet<_>>().len() == 3);
        }
    }
    // All rows zero (a fully occluded scene) with K = 1.
    let r = run(&[0.0; 12], 3, &KMeansConfig::new(1)).unwrap();
    assert_eq!((r.labels, r.inertia, r.centroids), (vec![0; 4], 0.0, vec![0.0; 3]));
}

#[test]
fn random_init_picks_distinct_rows() {
    let data: Vec<f32> = (0..40).map(|i| (i % 5) as f32).collect(); // 5 distinct values
    let points = Points::new(40, 1, &data).unwrap();
    for seed in 0..20 {
        let rows = random_distinct_rows(&points, 5, seed);
        let mut values: Vec<f32> = rows.iter().map(|&r| data[r]).collect();
        values.sort_by(f32::total_cmp);
        assert_eq!(values, vec![0.0, 1.0, 2.0, 3.0, 4.0]);
    }
}

#[test]
fn deterministic_for_a_seed_whatever_the_thread_count() {
    let (data, _) = blobs(8, 40, 20, 11);
    let cfg = KMeansConfig { seed: 5, ..KMeansConfig::new(12) };
    let in_pool = |threads| {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| run(&data, 20, &cfg).unwrap())
    };
    let one = in_pool(1);
    assert_eq!(one, in_pool(1));
    assert_eq!(one, in_pool(3));
    let other = run(&data, 20, &KMeansConfig { seed: 6, ..cfg.clone() }).unwrap();
    assert_ne!(one.seed_rows, other.seed_rows);
}

#[test]
fn bad_inputs_are_clear_errors() {
    let data = [0.0f32, 1.0, 2.0, 3.0];
    assert_eq!(run(&data, 2, &KMeansConfig::new(0)), Err(ClusterError::ZeroClusters));
    assert_eq!(
        run(&[1.0, 1.0, 1.0, 1.0, 2.0, 2.0], 2, &KMeansConfig::new(3)),
        Err(ClusterError::TooFewDistinctRows { k: 3, distinct: 2, rows: 3 })
    );
    let nan = [0.0f32, 1.0, 2.0, f32::NAN];
    match run(&nan, 2, &KMeansConfig::new(1)) {
        Err(ClusterError::NonFinite { row: 1, col: 1, .. }) => {}
        other => panic!("{other:?}"),
    }
    assert_eq!(Points::new(0, 3, &[]).unwrap_err(), ClusterError::EmptyInput { rows: 0, cols: 3 });
    assert!(matches!(Points::new(2, 3, &data), Err(ClusterError::ShapeMismatch { .. })));
    let msg = ClusterError::TooFewDistinctRows { k: 3, distinct: 2, rows: 3 }.to_string();
    assert!(msg.contains("K = 3") && msg.contains("2 distinct"), "{msg}");
}
