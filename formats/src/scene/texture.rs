//! glTF base-colour textures: 8/16-bit sRGB texels decoded to linear RGB (IEC 61966-2-1)
//! before filtering, then looked up bilinearly with the sampler's wrap modes (glTF 2.0 §3.8.4
//! "Samplers").

use gltf::texture::WrappingMode;

/// A texture decoded to linear RGB, row 0 at v = 0 (the top of the image).
pub(super) struct LinearImage {
    width: usize,
    height: usize,
    texels: Vec<[f32; 3]>,
}

impl LinearImage {
    /// Bilinear lookup at `uv` with the sampler's wrap modes along s and t. Texel (i, j) has
    /// its centre at ((i+½)/W, (j+½)/H).
    pub(super) fn bilinear(&self, uv: [f32; 2], wrap_s: WrappingMode, wrap_t: WrappingMode) -> [f32; 3] {
        let (x0, x1, fx) = filter_taps(f64::from(uv[0]), self.width, wrap_s);
        let (y0, y1, fy) = filter_taps(f64::from(uv[1]), self.height, wrap_t);
        let at = |x: usize, y: usize| self.texels[y * self.width + x];
        let (a, b, c, d) = (at(x0, y0), at(x1, y0), at(x0, y1), at(x1, y1));
        let (fx, fy) = (fx as f32, fy as f32);
        [0, 1, 2].map(|k| (a[k] * (1.0 - fx) + b[k] * fx) * (1.0 - fy) + (c[k] * (1.0 - fx) + d[k] * fx) * fy)
    }
}

/// The two texel indices and the weight of the second for a bilinear lookup at coordinate
/// `u` along an axis of `size` texels.
fn filter_taps(u: f64, size: usize, wrap: WrappingMode) -> (usize, usize, f64) {
    use WrappingMode::*;
    let x = u * size as f64 - 0.5;
    let x0 = x.floor();
    let frac = x - x0;
    let n = size as i64;
    let fold = |i: i64| -> usize {
        let i = match wrap {
            Repeat => i.rem_euclid(n),
            ClampToEdge => i.clamp(0, n - 1),
            MirroredRepeat => {
                let m = i.rem_euclid(2 * n);
                if m < n {
                    m
                } else {
                    2 * n - 1 - m
                }
            }
        };
        i as usize
    };
    // Reduced in f64 first, so that a huge or infinite coordinate cannot overflow `i0 + 1`:
    // clamping to [−1, n] or taking the index modulo 2n (a period of both repeat modes)
    // leaves every tap where `fold` puts it.
    let i0 = if !x0.is_finite() {
        0
    } else if wrap == ClampToEdge {
        x0.clamp(-1.0, size as f64) as i64
    } else {
        x0.rem_euclid(2.0 * size as f64) as i64
    };
    (fold(i0), fold(i0 + 1), if frac.is_finite() { frac } else { 0.0 })
}

/// sRGB electro-optical transfer function (IEC 61966-2-1).
fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Decodes 8/16-bit sRGB texels to linear RGB (grey formats replicated); float images are
/// taken as already linear.
pub(super) fn decode_srgb(data: &gltf::image::Data) -> Option<LinearImage> {
    use gltf::image::Format::*;
    let (channels, bytes_per_channel) = match data.format {
        R8 => (1, 1),
        R8G8 => (2, 1),
        R8G8B8 => (3, 1),
        R8G8B8A8 => (4, 1),
        R16 => (1, 2),
        R16G16 => (2, 2),
        R16G16B16 => (3, 2),
        R16G16B16A16 => (4, 2),
        R32G32B32FLOAT => (3, 4),
        R32G32B32A32FLOAT => (4, 4),
    };
    let (width, height) = (data.width as usize, data.height as usize);
    let stride = channels * bytes_per_channel;
    if width == 0 || height == 0 || data.pixels.len() != width * height * stride {
        return None;
    }
    let channel = |texel: &[u8], k: usize| -> f32 {
        let b = &texel[k * bytes_per_channel..(k + 1) * bytes_per_channel];
        match bytes_per_channel {
            1 => srgb_to_linear(f32::from(b[0]) / 255.0),
            2 => srgb_to_linear(f32::from(u16::from_ne_bytes([b[0], b[1]])) / 65535.0),
            _ => f32::from_ne_bytes([b[0], b[1], b[2], b[3]]),
        }
    };
    let texels = data
        .pixels
        .chunks_exact(stride)
        .map(|t| if channels < 3 { [channel(t, 0); 3] } else { [channel(t, 0), channel(t, 1), channel(t, 2)] })
        .collect();
    Some(LinearImage { width, height, texels })
}
