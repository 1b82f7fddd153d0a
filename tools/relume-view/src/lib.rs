//! # relume-view: see a transport model relight, in the browser
//!
//! A small local web server over one model and the maps given on the command line, and one
//! self-contained page (plain HTML, JS and WebGL2, shipped in the binary; no CDN, no build
//! step). Pixel-row models (dense cube, Haar with K terms, (C)PCA, DTIT) are relit by the
//! server with relight's kernels ([`models`]) and streamed to the page as compact 8-bit frames;
//! vertex-row SH models are sent once as the glTF of [`formats::scene::gltf_export`] and relit
//! by the page's shader under the SH lighting it rotates itself (Sloan, Kautz and Snyder 2002,
//! §5: a dot product per vertex). `GET /frame.png` returns the frame relight writes for the same
//! arguments.
//!
//! - [`request`]: the HTTP request head and the routes (fixed names, nothing names a file);
//! - [`content`]: the model loaded once, and one frame for a query;
//! - [`server`]: the listener, a fixed pool of connection threads, the responses;
//! - [`page`]: the page's assets, embedded.

pub mod content;
pub mod page;
pub mod request;
pub mod server;
