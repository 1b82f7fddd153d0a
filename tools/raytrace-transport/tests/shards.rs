//! Shards (`Plan::compute_outputs`): the rows of any range of outputs are the whole run's rows
//! for those outputs, bit for bit, at any thread count, with `--bounces auto` (whose pilot pass
//! runs over the whole job's outputs in every shard) and coloured interreflections (three rows
//! per vertex).

mod common;

use common::{compute_in_ranges, pool, spec, SceneBuilder};
use glam::Vec3;
use raytrace_transport::{compute_matrix, Bounces, Plan, RowSpec};
use trace::SceneAccel;

#[test]
fn ranges_of_outputs_concatenate_into_the_whole_matrix() {
    // A red floor and a white wall meeting at a corner: vertices see each other, colours mix.
    let scene = SceneBuilder::default()
        .grid_quad(Vec3::ZERO, Vec3::X * 2.0, Vec3::new(0.0, 0.0, -2.0), 6, [0.8, 0.2, 0.2])
        .grid_quad(Vec3::new(0.0, 0.0, -2.0), Vec3::X * 2.0, Vec3::Y * 2.0, 6, [0.7, 0.7, 0.7])
        .build();
    let mut spec = spec(RowSpec::Vertices, "cube:4", 1);
    spec.bounces = Bounces::Auto { tolerance: 0.05 };
    spec.bounce_samples = 8;
    let accel = SceneAccel::build(&scene);
    let (whole, whole_stats) = compute_matrix(&scene, &accel, spec, &pool(2)).unwrap();
    let plan = Plan::new(&scene, &accel, spec).unwrap();
    assert_eq!(plan.channels(), 3, "coloured bounce light: three rows per vertex");
    assert!(whole_stats.bounces > 0, "the pilot chose some bounces");
    let n = plan.outputs();
    for (threads, cuts) in [(1, vec![0, 1, 17, n]), (3, vec![0, 40, 41, 90, n])] {
        let (data, shards) = compute_in_ranges(&plan, threads, &cuts);
        let mut outputs = 0;
        for stats in shards {
            assert_eq!(stats.bounces, whole_stats.bounces, "every shard chooses the whole job's bounce count");
            assert_eq!(stats.pilot_rays, whole_stats.pilot_rays, "every shard runs the whole job's pilot");
            outputs += stats.outputs;
        }
        assert_eq!(outputs, n);
        assert!(data == whole.data, "outputs cut at {cuts:?} on {threads} threads differ from the whole run");
    }
}
