//! `footprint_flux SCENE MODEL LIGHTS.json`: the gathers' total direct radiance under the first
//! frame of LIGHTS.json at the gather points and averaged over the model's footprints, overall
//! and split by whether a gather's footprint lies wholly in its tangent plane (bench analysis,
//! issue 14).

use formats::scene::Scene;
use models::dtit::DtitModel;
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene = Scene::load(Path::new(&args[0]))?;
    let accel = trace::SceneAccel::build(&scene);
    let model = DtitModel::load(Path::new(&args[1]))?;
    let lights = formats::lights::read_lights(Path::new(&args[2]))?.remove(0);
    let m = model.footprint_points();
    let planar: Vec<bool> = (0..model.gather_count())
        .map(|g| {
            let p = model.gathers[g].point(&scene, &accel);
            model.gather_footprint[g * m..(g + 1) * m]
                .iter()
                .all(|l| l.point(&scene, &accel).shading_normal.dot(p.shading_normal) > 0.99)
        })
        .collect();
    let point_model = model.clone().with_footprint(Vec::new());
    let averaged = model.bind(&scene, &accel)?.gather_direct(&lights);
    let point = point_model.bind(&scene, &accel)?.gather_direct(&lights);
    for (name, keep) in [("all", None), ("planar", Some(true)), ("crease", Some(false))] {
        let sum = |b: &[[f32; 3]]| -> f64 {
            b.iter()
                .zip(&planar)
                .filter(|(_, &p)| keep.is_none_or(|k| k == p))
                .map(|(v, _)| f64::from(v[0] + v[1] + v[2]))
                .sum()
        };
        let n = planar.iter().filter(|&&p| keep.is_none_or(|k| k == p)).count();
        println!("{name:>6} ({n} gathers): point {:.4}  footprint {:.4}", sum(&point), sum(&averaged));
    }
    Ok(())
}
