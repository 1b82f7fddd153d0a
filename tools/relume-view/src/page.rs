//! The page, shipped in the binary: one HTML file and its script (plain JS and WebGL2, no
//! CDN, no build step).

pub const INDEX_HTML: &str = include_str!("page/index.html");
pub const VIEWER_JS: &str = include_str!("page/viewer.js");
