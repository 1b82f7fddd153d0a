//! Linear-light RGB images: EXR read/write (RGB or RGBA float32, via the `exr` crate), Radiance
//! `.hdr` read, and PNG output (sRGB transfer curve, exposure in stops) via `image`.
//! Readers reject NaN/Inf with the file and pixel named.
//!
//! EXR input: the first layer (part) whose channels are readable, at its largest resolution
//! level; channels `R`, `G`, `B` in whatever order the file lists them (or one `Y` luminance
//! channel, repeated to grey), f16/f32/u32 samples converted to f32; `A` is read only by
//! [`read_alpha`]. Pixel (x, y) is sample `y·width + x` of the data window, row 0 at the top.
//! Every writer encodes into memory and then writes the bytes atomically.

use crate::atomic::write_atomic;
use crate::FormatError;
use std::path::Path;

/// Row-major linear RGB, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<[f32; 3]>,
}

impl RgbImage {
    pub fn new(width: usize, height: usize) -> Self {
        RgbImage { width, height, pixels: vec![[0.0; 3]; width * height] }
    }
    pub fn get(&self, x: usize, y: usize) -> [f32; 3] {
        self.pixels[y * self.width + x]
    }
    pub fn set(&mut self, x: usize, y: usize, v: [f32; 3]) {
        self.pixels[y * self.width + x] = v;
    }
}

const CHANNEL_NAMES: [&str; 3] = ["R", "G", "B"];

/// The first non-finite sample, as an error naming the pixel and channel.
fn check_finite(path: &Path, image: &RgbImage) -> crate::Result<()> {
    for (i, p) in image.pixels.iter().enumerate() {
        if let Some(c) = p.iter().position(|v| !v.is_finite()) {
            let (x, y) = (i % image.width.max(1), i / image.width.max(1));
            return Err(FormatError::non_finite(
                path,
                format!("pixel (x {x}, y {y}) channel {} is {}", CHANNEL_NAMES[c], p[c]),
            ));
        }
    }
    Ok(())
}

fn exr_error(path: &Path, e: exr::error::Error) -> FormatError {
    match e {
        exr::error::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            FormatError::truncated(path, "the OpenEXR file ends before its last pixel block")
        }
        exr::error::Error::Io(io) => FormatError::io(path, io),
        // The exr crate's word for a block or table that points past the end of the file.
        exr::error::Error::Invalid(why) if why.contains("missing bytes") => {
            FormatError::truncated(path, format!("the OpenEXR file ends before the data its header promises ({why})"))
        }
        other => FormatError::invalid(path, format!("damaged OpenEXR file ({other})")),
    }
}

/// The first bytes of every OpenEXR file (OpenEXR file layout, "Magic Number").
const EXR_MAGIC: [u8; 4] = [0x76, 0x2f, 0x31, 0x01];
/// Radiance files start with `#?` and a program name (`#?RADIANCE`, `#?RGBE`).
const RADIANCE_MAGIC: &[u8] = b"#?";

/// Checks, before a decoder is given the file, that it is not empty and starts with
/// `magic`, so that an empty file or another format gets a plain message rather than the
/// decoder's first failure.
fn check_signature(path: &Path, magic: &[u8], format: &str) -> crate::Result<()> {
    use std::io::Read;
    let file = std::fs::File::open(path).map_err(|e| FormatError::io(path, e))?;
    let mut start = Vec::with_capacity(8);
    file.take(8).read_to_end(&mut start).map_err(|e| FormatError::io(path, e))?;
    if start.is_empty() {
        return Err(FormatError::invalid(path, format!("empty file (expected {format})")));
    }
    if !start.starts_with(magic) {
        let text = if start.iter().all(|b| b.is_ascii_graphic() || *b == b' ') {
            format!(" {:?}", String::from_utf8_lossy(&start))
        } else {
            String::new()
        };
        return Err(FormatError::invalid(
            path,
            format!("not {format} (it starts with {start:02x?}{text}, not the signature {magic:02x?})"),
        ));
    }
    Ok(())
}

/// The most an EXR's pixel data can expand: deflate's 1032:1 (RFC 1951) for ZIP, less for
/// RLE, PIZ and B44; PXR24 deflates 3 bytes per 4, so twice deflate's ratio bounds them all.
const EXR_MAX_EXPANSION: u128 = 2048;

/// `exr` allocates every channel of the largest level at the size the header says before it
/// reads a block: refuse a header that claims more pixel data than the file's bytes can
/// decompress to (a 2 KB file claiming 4 GB of pixels), before that allocation.
fn check_exr_size(path: &Path) -> crate::Result<()> {
    let file_len = std::fs::metadata(path).map_err(|e| FormatError::io(path, e))?.len();
    let meta = exr::meta::MetaData::read_from_file(path, false).map_err(|e| exr_error(path, e))?;
    for header in meta.headers.iter() {
        let exr::math::Vec2(width, height) = header.layer_size;
        let sample_bytes: u128 = header.channels.list.iter().map(|c| c.sample_type.bytes_per_sample() as u128).sum();
        let bytes = width as u128 * height as u128 * sample_bytes;
        let limit = file_len as u128 * EXR_MAX_EXPANSION + (1 << 20);
        if bytes > limit {
            return Err(FormatError::invalid(
                path,
                format!(
                    "damaged OpenEXR file: its header claims {width}×{height} pixels of {} channels ({bytes} bytes), \
                     more than its {file_len} bytes can hold",
                    header.channels.list.len()
                ),
            ));
        }
    }
    Ok(())
}

type ExrLayer = exr::image::Layer<exr::image::AnyChannels<exr::image::FlatSamples>>;

/// The first valid layer of an EXR with all its channels, as flat samples.
fn read_exr_layer(path: &Path) -> crate::Result<ExrLayer> {
    use exr::prelude::{ReadChannels, ReadLayers};
    check_signature(path, &EXR_MAGIC, "an OpenEXR file")?;
    check_exr_size(path)?;
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| exr_error(path, e))?;
    Ok(image.layer_data)
}

/// Channel `name` of a layer as f32 samples, `None` if there is no such channel.
fn exr_channel(path: &Path, layer: &ExrLayer, name: &str) -> crate::Result<Option<Vec<f32>>> {
    let Some(channel) = layer.channel_data.list.iter().find(|c| c.name.eq(name)) else { return Ok(None) };
    if channel.sampling != exr::math::Vec2(1, 1) {
        return Err(FormatError::invalid(
            path,
            format!("EXR channel {name} is subsampled {:?}; only full-resolution channels are read", channel.sampling),
        ));
    }
    let samples: Vec<f32> = channel.sample_data.values_as_f32().collect();
    if samples.len() != layer.size.area() {
        return Err(FormatError::invalid(
            path,
            format!("EXR channel {name} has {} samples for {}×{} pixels", samples.len(), layer.size.0, layer.size.1),
        ));
    }
    Ok(Some(samples))
}

fn read_exr_rgb(path: &Path) -> crate::Result<RgbImage> {
    let layer = read_exr_layer(path)?;
    let (width, height) = (layer.size.0, layer.size.1);
    let [r, g, b] = CHANNEL_NAMES.map(|name| exr_channel(path, &layer, name));
    let (r, g, b) = match (r?, g?, b?) {
        (Some(r), Some(g), Some(b)) => (r, g, b),
        _ => match exr_channel(path, &layer, "Y")? {
            Some(y) => (y.clone(), y.clone(), y),
            None => {
                let found: Vec<String> = layer.channel_data.list.iter().map(|c| c.name.to_string()).collect();
                return Err(FormatError::invalid(
                    path,
                    format!("EXR has no R, G, B (or Y) channels; found [{}]", found.join(", ")),
                ));
            }
        },
    };
    let pixels = r.iter().zip(&g).zip(&b).map(|((&r, &g), &b)| [r, g, b]).collect();
    let image = RgbImage { width, height, pixels };
    check_finite(path, &image)?;
    Ok(image)
}

fn read_hdr(path: &Path) -> crate::Result<RgbImage> {
    check_signature(path, RADIANCE_MAGIC, "a Radiance HDR file")?;
    let decoded = ::image::ImageReader::open(path)
        .map_err(|e| FormatError::io(path, e))?
        .with_guessed_format()
        .map_err(|e| FormatError::io(path, e))?
        .decode()
        .map_err(|e| match e {
            ::image::ImageError::IoError(io) => FormatError::io(path, io),
            other => FormatError::invalid(path, format!("damaged Radiance HDR file ({other})")),
        })?
        .into_rgb32f();
    let (width, height) = (decoded.width() as usize, decoded.height() as usize);
    let pixels = decoded.pixels().map(|p| p.0).collect();
    let image = RgbImage { width, height, pixels };
    check_finite(path, &image)?;
    Ok(image)
}

/// The lower-case extension.
fn extension(path: &Path) -> String {
    path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default()
}

/// Reads an EXR (first layer; R, G, B channels, alpha ignored) or a Radiance `.hdr`, chosen by
/// extension. Non-finite values are an error naming the pixel.
pub fn read_rgb(path: &Path) -> crate::Result<RgbImage> {
    match extension(path).as_str() {
        "exr" => read_exr_rgb(path),
        "hdr" | "pic" | "rgbe" => read_hdr(path),
        other => Err(FormatError::invalid(
            path,
            format!("unsupported image type '.{other}': expected .exr or .hdr (Radiance)"),
        )),
    }
}

/// Reads the alpha channel of an EXR if it has one (e.g. a mask's coverage), else `None`.
pub fn read_alpha(path: &Path) -> crate::Result<Option<Vec<f32>>> {
    if extension(path) != "exr" {
        return Ok(None);
    }
    let layer = read_exr_layer(path)?;
    let alpha = exr_channel(path, &layer, "A")?;
    if let Some(a) = &alpha {
        if let Some(i) = a.iter().position(|v| !v.is_finite()) {
            let w = layer.size.0.max(1);
            return Err(FormatError::non_finite(
                path,
                format!("pixel (x {}, y {}) channel A is {}", i % w, i / w, a[i]),
            ));
        }
    }
    Ok(alpha)
}

/// Writes an RGB float32 EXR atomically (refuses non-finite pixels).
pub fn write_exr(path: &Path, image: &RgbImage) -> crate::Result<()> {
    use exr::prelude::{Encoding, Image, SpecificChannels, Vec2, WritableImage};
    check_finite(path, image)?;
    let width = image.width;
    let channels = SpecificChannels::rgb(|pos: Vec2<usize>| {
        let [r, g, b] = image.pixels[pos.y() * width + pos.x()];
        (r, g, b)
    });
    let exr_image = Image::from_encoded_channels((image.width, image.height), Encoding::SMALL_LOSSLESS, channels);
    let mut bytes = Vec::new();
    exr_image.write().to_buffered(std::io::Cursor::new(&mut bytes)).map_err(|e| exr_error(path, e))?;
    write_atomic(path, &bytes)
}

/// Writes an 8-bit sRGB PNG atomically: each channel × 2^exposure_ev, clamped, sRGB-encoded.
pub fn write_png(path: &Path, image: &RgbImage, exposure_ev: f32) -> crate::Result<()> {
    let bytes = encode_png(path, image, exposure_ev)?;
    write_atomic(path, &bytes)
}

/// The 8-bit sRGB pixels (RGB, row-major) of `image` scaled by 2^`exposure_ev`: what
/// [`write_png`] stores, and what a viewer shows.
pub fn srgb8(image: &RgbImage, exposure_ev: f32) -> Vec<u8> {
    let scale = exposure_ev.exp2();
    image.pixels.iter().flatten().map(|&v| (srgb_encode((v * scale).clamp(0.0, 1.0)) * 255.0).round() as u8).collect()
}

/// The bytes [`write_png`] writes, in memory (`path` names the image in errors): a server
/// sends them, a file writer stores them.
pub fn encode_png(path: &Path, image: &RgbImage, exposure_ev: f32) -> crate::Result<Vec<u8>> {
    use ::image::ImageEncoder;
    check_finite(path, image)?;
    let rgb8 = srgb8(image, exposure_ev);
    let (Ok(width), Ok(height)) = (u32::try_from(image.width), u32::try_from(image.height)) else {
        return Err(FormatError::Parameter(format!("{}: image too large for PNG", path.display())));
    };
    let mut bytes = Vec::new();
    ::image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(&rgb8, width, height, ::image::ExtendedColorType::Rgb8)
        .map_err(|e| FormatError::invalid(path, format!("PNG: {e}")))?;
    Ok(bytes)
}

/// The sRGB transfer function (IEC 61966-2-1) of a linear value in [0, 1] (clamped there).
pub fn srgb_encode(linear: f32) -> f32 {
    let x = linear.clamp(0.0, 1.0);
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use exr::prelude::*;

    /// Issue 11 class 8: an empty file, another format, a cut or damaged EXR each get a
    /// message naming the file and the problem, not the decoder's first failure.
    #[test]
    fn empty_garbage_and_damaged_images_say_so() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("env.exr");
        let message = |bytes: &[u8]| {
            std::fs::write(&path, bytes).unwrap();
            read_rgb(&path).unwrap_err().to_string()
        };
        let name = path.display().to_string();
        assert_eq!(message(b""), format!("{name}: empty file (expected an OpenEXR file)"));
        let e = message(b"<html>not found</html>");
        assert!(e.starts_with(&format!("{name}: not an OpenEXR file (it starts with [3c, 68")), "{e}");
        assert!(e.contains("\"<html>no\"") && e.contains("[76, 2f, 31, 01]"), "{e}");
        write_exr(&path, &gradient(8, 4)).unwrap();
        let good = std::fs::read(&path).unwrap();
        let e = message(&good[..good.len() - 20]);
        assert!(
            e.starts_with(&format!("{name}: ")) && (e.contains("ends before") || e.contains("damaged OpenEXR")),
            "{e}"
        );
        let mut damaged = good.clone();
        damaged[8..40].fill(0xff);
        let e = message(&damaged);
        assert!(e.starts_with(&format!("{name}: damaged OpenEXR file (")), "{e}");

        let hdr = dir.path().join("env.hdr");
        std::fs::write(&hdr, b"").unwrap();
        let e = read_rgb(&hdr).unwrap_err().to_string();
        assert_eq!(e, format!("{}: empty file (expected a Radiance HDR file)", hdr.display()));
        std::fs::write(&hdr, good).unwrap();
        let e = read_rgb(&hdr).unwrap_err().to_string();
        assert!(e.starts_with(&format!("{}: not a Radiance HDR file (it starts with [76, 2f", hdr.display())), "{e}");
    }

    /// A small image whose every pixel differs, with values needing full f32 precision.
    fn gradient(w: usize, h: usize) -> RgbImage {
        let mut img = RgbImage::new(w, h);
        for y in 0..h {
            for x in 0..w {
                img.set(x, y, [x as f32 * 0.1 + 1e-3, y as f32 * 1.7, 1234.567 / (1 + x + y) as f32]);
            }
        }
        img
    }

    #[test]
    fn exr_round_trip_keeps_orientation_and_precision() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("img.exr");
        let img = gradient(7, 5);
        write_exr(&path, &img).unwrap();
        assert_eq!(read_rgb(&path).unwrap(), img);
        assert_eq!(read_alpha(&path).unwrap(), None);
        // Only the file itself: the temporary was renamed.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn exr_with_f16_alpha_and_any_channel_order() {
        // A (f32), B (f16), G (u32), R (f16), listed out of alphabetical order.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("mixed.exr");
        let (w, h) = (3usize, 2usize);
        let n = w * h;
        let r: Vec<f16> = (0..n).map(|i| f16::from_f32(i as f32 * 0.5)).collect();
        let g: Vec<u32> = (0..n).map(|i| i as u32 * 10).collect();
        let b: Vec<f16> = (0..n).map(|i| f16::from_f32(-(i as f32))).collect();
        let a: Vec<f32> = (0..n).map(|i| i as f32 / n as f32).collect();
        let channels = AnyChannels::sort(SmallVec::from_vec(vec![
            AnyChannel::new("G", FlatSamples::U32(g)),
            AnyChannel::new("R", FlatSamples::F16(r)),
            AnyChannel::new("A", FlatSamples::F32(a.clone())),
            AnyChannel::new("B", FlatSamples::F16(b)),
        ]));
        Image::from_channels((w, h), channels).write().to_file(&path).unwrap();

        let img = read_rgb(&path).unwrap();
        assert_eq!((img.width, img.height), (w, h));
        for i in 0..n {
            assert_eq!(img.get(i % w, i / w), [i as f32 * 0.5, i as f32 * 10.0, -(i as f32)]);
        }
        assert_eq!(read_alpha(&path).unwrap(), Some(a));
    }

    #[test]
    fn grey_y_channel_is_repeated() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("grey.exr");
        let y: Vec<f32> = vec![0.25, 0.5, 1.0, 2.0];
        let channels = AnyChannels::sort(SmallVec::from_vec(vec![AnyChannel::new("Y", FlatSamples::F32(y))]));
        Image::from_channels((2, 2), channels).write().to_file(&path).unwrap();
        assert_eq!(read_rgb(&path).unwrap().get(1, 1), [2.0; 3]);
    }

    #[test]
    fn non_finite_pixels_are_refused_naming_the_pixel() {
        let dir = tempfile::tempdir().unwrap();
        let mut img = gradient(4, 3);
        img.set(2, 1, [0.0, f32::NAN, 0.0]);
        let path = dir.path().join("nan.exr");
        let err = write_exr(&path, &img).unwrap_err();
        assert!(matches!(err, FormatError::NonFinite { .. }), "{err}");
        assert!(err.to_string().contains("(x 2, y 1) channel G"), "{err}");
        assert!(!path.exists());
        assert!(matches!(write_png(&dir.path().join("nan.png"), &img, 0.0), Err(FormatError::NonFinite { .. })));

        // A file written by another tool with an infinity in it.
        write_rgb_file(&path, 4, 3, |x, y| if (x, y) == (3, 2) { (f32::INFINITY, 0.0, 0.0) } else { (0.0, 0.0, 0.0) })
            .unwrap();
        let err = read_rgb(&path).unwrap_err();
        assert!(
            matches!(err, FormatError::NonFinite { .. }) && err.to_string().contains("(x 3, y 2) channel R"),
            "{err}"
        );
        assert!(err.to_string().contains("nan.exr"));
    }

    #[test]
    fn broken_and_unknown_files_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.exr");
        std::fs::write(&path, b"v/1\x01 certainly not an exr").unwrap();
        assert!(matches!(read_rgb(&path), Err(FormatError::Invalid { .. })));
        assert!(matches!(read_rgb(&dir.path().join("missing.exr")), Err(FormatError::Io { .. })));
        assert!(matches!(read_rgb(&dir.path().join("x.tiff")), Err(FormatError::Invalid { .. })));
    }

    #[test]
    fn png_is_srgb_encoded_with_exposure() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.png");
        let mut img = RgbImage::new(4, 1);
        img.set(0, 0, [0.0, 0.25, 1.0]);
        img.set(1, 0, [0.5, 2.0, -1.0]);
        img.set(2, 0, [0.001, 0.0031308, 0.214]);
        write_png(&path, &img, 1.0).unwrap();
        let png = ::image::open(&path).unwrap().into_rgb8();
        assert_eq!(png.dimensions(), (4, 1));
        // Exposure +1 stop doubles: 0.25 → 0.5 → sRGB 0.7354 → 188; 0.5 → 1 → 255; clamped.
        assert_eq!(png.get_pixel(0, 0).0, [0, 188, 255]);
        assert_eq!(png.get_pixel(1, 0).0, [255, 255, 0]);
        // 0.002 → 12.92·0.002·255 = 6.59 → 7; 0.0062616 → 1.055·x^(1/2.4) − 0.055 = 0.0724 → 18;
        // 0.428 → 0.6858 → 175.
        assert_eq!(png.get_pixel(2, 0).0, [7, 18, 175]);
    }

    #[test]
    fn srgb_curve_matches_the_standard() {
        assert_eq!(srgb_encode(0.0), 0.0);
        assert!((srgb_encode(1.0) - 1.0).abs() < 1e-6);
        // Continuous at the break point 0.0031308 (both pieces give 0.04045).
        assert!((srgb_encode(0.003_130_8) - 0.040_45).abs() < 1e-5);
        assert!((srgb_encode(0.003_130_9) - 0.040_45).abs() < 1e-5);
        // 18% grey encodes to 0.4614 (a textbook value).
        assert!((srgb_encode(0.18) - 0.4614).abs() < 1e-3);
        assert_eq!(srgb_encode(2.0), srgb_encode(1.0));
        assert_eq!(srgb_encode(-1.0), 0.0);
    }

    /// The shipped assets, described in `assets/README.md`.
    #[test]
    fn reads_the_shipped_environment_map_and_mask() {
        let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets");
        let env = read_rgb(&assets.join("envmaps/courtyard.exr")).unwrap();
        assert_eq!((env.width, env.height), (1024, 512));
        let mean = env.pixels.iter().flatten().map(|&v| v as f64).sum::<f64>() / (3 * env.pixels.len()) as f64;
        let max = env.pixels.iter().flatten().fold(0.0f32, |m, &v| m.max(v));
        assert!((0.45..0.65).contains(&mean), "mean {mean}");
        assert!((40.0..70.0).contains(&max), "max {max}");

        let mask = assets.join("refs/bunny_mask.exr");
        let rgb = read_rgb(&mask).unwrap();
        let alpha = read_alpha(&mask).unwrap().expect("the mask has coverage in A");
        assert_eq!(alpha.len(), rgb.pixels.len());
        assert!(alpha.iter().all(|a| (0.0..=1.0).contains(a)));
    }

    #[test]
    fn radiance_hdr_is_read() {
        use ::image::codecs::hdr::HdrEncoder;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("env.hdr");
        // RGBE keeps 8 mantissa bits per channel: use values it stores exactly.
        let pixels: Vec<::image::Rgb<f32>> = (0..6).map(|i| ::image::Rgb([i as f32, 0.5, 64.0 + i as f32])).collect();
        let mut bytes = Vec::new();
        HdrEncoder::new(&mut bytes).encode(&pixels, 3, 2).unwrap();
        std::fs::write(&path, &bytes).unwrap();
        let img = read_rgb(&path).unwrap();
        assert_eq!((img.width, img.height), (3, 2));
        for i in 0..6 {
            assert_eq!(img.get(i % 3, i / 3), [i as f32, 0.5, 64.0 + i as f32]);
        }
        assert_eq!(read_alpha(&path).unwrap(), None);
    }
}
