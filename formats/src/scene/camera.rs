//! The glTF perspective camera a scene file carries (glTF 2.0 §3.10 "Cameras": looks down its
//! local −Z, +Y up, +X right, `yfov` vertical in radians).

use glam::{DMat4, DVec3};

/// A glTF perspective camera in world space (looks down its local −Z, +Y up, +X right).
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub name: String,
    /// Camera-to-world transform (rotation and translation; scale removed).
    pub to_world: DMat4,
    /// Vertical field of view, radians.
    pub yfov: f64,
    /// width / height, if the file gives it.
    pub aspect_ratio: Option<f64>,
}

impl Camera {
    pub fn position(&self) -> DVec3 {
        self.to_world.w_axis.truncate()
    }
    /// Unit world direction through continuous film position (px, py) of a W×H image
    /// (pixel (i, j) covers [i, i+1)×[j, j+1); row 0 at the top).
    pub fn ray_direction(&self, px: f64, py: f64, width: usize, height: usize) -> DVec3 {
        let aspect = width as f64 / height as f64;
        let tan_half = (0.5 * self.yfov).tan();
        let x = (2.0 * px / width as f64 - 1.0) * tan_half * aspect;
        let y = (1.0 - 2.0 * py / height as f64) * tan_half;
        self.to_world.transform_vector3(DVec3::new(x, y, -1.0)).normalize()
    }
}
