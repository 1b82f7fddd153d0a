//! The HTTP side: a `std::net::TcpListener` and a fixed pool of connection threads (std only:
//! the viewer needs GET of a handful of fixed routes on localhost, which a small HTTP/1.1
//! subset covers without a dependency). Connections are kept alive (the page's stream of
//! frames reuses one), each read with a timeout so that an idle browser tab does not hold a
//! thread for ever; frames are relit on the tool's rayon pool (`--threads`).

use crate::content::{Content, Viewer};
use crate::page;
use crate::request::{read_request, route, RequestError, Route};
use std::io::{BufReader, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Connection threads: more than a browser's six connections per host, so that a second tab
/// (or a script beside the page) is served too.
pub const CONNECTION_THREADS: usize = 8;

/// How long a kept-alive connection may stay silent.
const IDLE_TIMEOUT: Duration = Duration::from_secs(15);

/// One response.
pub struct Response {
    pub status: (u16, &'static str),
    pub content_type: &'static str,
    pub headers: Vec<(&'static str, String)>,
    pub body: Vec<u8>,
}

impl Response {
    fn ok(content_type: &'static str, body: Vec<u8>) -> Response {
        Response { status: (200, "OK"), content_type, headers: Vec::new(), body }
    }

    fn error(e: &RequestError) -> Response {
        Response {
            status: e.status(),
            content_type: "text/plain; charset=utf-8",
            headers: Vec::new(),
            body: format!("{e}\n").into_bytes(),
        }
    }
}

/// The response to a request target.
pub fn respond(viewer: &Viewer, pool: &rayon::ThreadPool, target: &str) -> Response {
    match route(target).and_then(|r| answer(viewer, pool, r)) {
        Ok(response) => response,
        Err(e) => Response::error(&e),
    }
}

fn answer(viewer: &Viewer, pool: &rayon::ThreadPool, route: Route) -> Result<Response, RequestError> {
    Ok(match route {
        Route::Page => Response::ok("text/html; charset=utf-8", page::INDEX_HTML.as_bytes().to_vec()),
        Route::Script => Response::ok("text/javascript; charset=utf-8", page::VIEWER_JS.as_bytes().to_vec()),
        Route::Info => Response::ok("application/json", viewer.info.to_string().into_bytes()),
        Route::Model => match &viewer.content {
            Content::Vertices { gltf, .. } => Response::ok("model/gltf+json", gltf.as_bytes().to_vec()),
            _ => return Err(RequestError::NotFound("/model.gltf: only vertex models have a mesh to send".into())),
        },
        Route::Env { map } => match &viewer.content {
            Content::Vertices { maps, .. } => {
                let m = maps
                    .get(map)
                    .ok_or_else(|| RequestError::Bad(format!("map={map}: the viewer has {} map(s)", maps.len())))?;
                let body = m.image.pixels.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
                let mut r = Response::ok("application/octet-stream", body);
                r.headers.push(("X-Width", m.width().to_string()));
                r.headers.push(("X-Height", m.height().to_string()));
                r
            }
            _ => return Err(RequestError::NotFound("/env.bin: only vertex models draw the map in the page".into())),
        },
        Route::FramePng(query) => {
            let frame = pool.install(|| viewer.frame(&query))?;
            let png = formats::image::encode_png(std::path::Path::new("frame.png"), &frame.image, query.exposure_ev)
                .map_err(|e| RequestError::Bad(e.to_string()))?;
            let mut r = Response::ok("image/png", png);
            r.headers.push(("X-Relight-Ms", format!("{:.3}", frame.relight_ms)));
            r
        }
        Route::FrameRgb(query) => {
            let frame = pool.install(|| viewer.frame(&query))?;
            let mut r =
                Response::ok("application/octet-stream", formats::image::srgb8(&frame.image, query.exposure_ev));
            r.headers.push(("X-Relight-Ms", format!("{:.3}", frame.relight_ms)));
            r.headers.push(("X-Width", frame.image.width.to_string()));
            r.headers.push(("X-Height", frame.image.height.to_string()));
            r
        }
    })
}

fn write_response(
    stream: &mut TcpStream,
    response: &Response,
    head_only: bool,
    keep_alive: bool,
) -> std::io::Result<()> {
    let mut head = format!(
        "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\nCache-Control: no-store\r\n\
         Access-Control-Expose-Headers: X-Relight-Ms, X-Width, X-Height\r\nConnection: {}\r\n",
        response.status.0,
        response.status.1,
        response.content_type,
        response.body.len(),
        if keep_alive { "keep-alive" } else { "close" }
    );
    for (name, value) in &response.headers {
        head.push_str(&format!("{name}: {value}\r\n"));
    }
    head.push_str("\r\n");
    stream.write_all(head.as_bytes())?;
    if !head_only {
        stream.write_all(&response.body)?;
    }
    stream.flush()
}

fn serve_connection(viewer: &Viewer, pool: &rayon::ThreadPool, stream: TcpStream) -> std::io::Result<()> {
    stream.set_read_timeout(Some(IDLE_TIMEOUT))?;
    stream.set_nodelay(true)?;
    let mut writer = stream.try_clone()?;
    let mut reader = BufReader::new(stream);
    while let Some(request) = read_request(&mut reader)? {
        match request {
            Ok(request) => {
                let response = respond(viewer, pool, &request.target);
                write_response(&mut writer, &response, request.head_only, request.keep_alive)?;
                if !request.keep_alive {
                    break;
                }
            }
            Err(e) => {
                // A head that cannot be read leaves the stream at an unknown place: answer, close.
                write_response(&mut writer, &Response::error(&e), false, false)?;
                break;
            }
        }
    }
    Ok(())
}

/// Serves `listener` until the process is stopped.
pub fn serve(viewer: &'static Viewer, pool: &'static rayon::ThreadPool, listener: TcpListener) -> ! {
    let (send, receive) = mpsc::channel::<TcpStream>();
    let receive = Arc::new(Mutex::new(receive));
    for _ in 0..CONNECTION_THREADS {
        let receive = Arc::clone(&receive);
        std::thread::spawn(move || loop {
            // The lock is held only to take the next connection.
            let next = receive.lock().map(|r| r.recv());
            match next {
                Ok(Ok(stream)) => {
                    // A client that goes away mid-response is its business, not the server's.
                    let _ = serve_connection(viewer, pool, stream);
                }
                _ => return,
            }
        });
    }
    loop {
        if let Ok((stream, _)) = listener.accept() {
            let _ = send.send(stream);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use formats::basis::Basis;
    use formats::envmap::LatLongMap;
    use formats::image::RgbImage;
    use formats::npy::DenseMatrix;
    use formats::sidecar::RowMeaning;
    use models::{DenseTransport, LightingProjector, Model, ModelLayout};

    /// A 3 × 2 pixel-row dense model in cube:1 (six texels) under an 8 × 4 map whose texels
    /// all differ, so that a rotation changes the frame.
    fn viewer() -> Viewer {
        let (width, height) = (3, 2);
        let basis = Basis::Cube { resolution: 1 };
        let layout = ModelLayout {
            basis,
            rows: RowMeaning::Pixels { width, height, camera: 0, pixel_samples: 1 },
            channels: 1,
            albedo_applied: true,
            scene: None,
        };
        let data = (0..width * height * 6).map(|i| ((i * 7) % 5) as f32 * 0.05).collect();
        let model = Model::Dense(DenseTransport::new(layout, DenseMatrix { rows: 6, cols: 6, data }).unwrap());
        let mut image = RgbImage::new(8, 4);
        for (i, p) in image.pixels.iter_mut().enumerate() {
            *p = [i as f32 * 0.1, (i % 3) as f32, 0.5];
        }
        let map: &'static LatLongMap = Box::leak(Box::new(LatLongMap { image }));
        let content = Content::Pixels { model, projectors: vec![LightingProjector::new(map, basis)], width, height };
        Viewer { content, info: serde_json::json!({"mode": "pixels"}) }
    }

    fn pool() -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap()
    }

    #[test]
    fn routes_answer_with_their_status() {
        let (viewer, pool) = (viewer(), pool());
        let status = |target: &str| respond(&viewer, &pool, target).status.0;
        for target in ["/", "/viewer.js", "/info.json", "/frame.png", "/frame.rgb?rotate=45"] {
            assert_eq!(status(target), 200, "{target}");
        }
        for target in ["/frame.png?rotate=abc", "/frame.png?map=1", "/frame.png?terms=5", "/frame.png?light=0,1,0"] {
            assert_eq!(status(target), 400, "{target}");
        }
        for target in ["/nope", "/../T.npy", "/model.gltf", "/env.bin"] {
            assert_eq!(status(target), 404, "{target}");
        }
    }

    #[test]
    fn frames_follow_the_rotation_and_carry_their_size() {
        let (viewer, pool) = (viewer(), pool());
        let frame = |target: &str| respond(&viewer, &pool, target);
        let still = frame("/frame.rgb?rotate=0");
        assert_eq!(still.body.len(), 3 * 2 * 3);
        assert!(still.headers.iter().any(|(k, v)| *k == "X-Width" && v == "3"));
        assert_ne!(frame("/frame.rgb?rotate=90").body, still.body, "a quarter turn changes the frame");
        assert_eq!(frame("/frame.rgb?rotate=360").body, still.body, "a whole turn does not");
        let png = frame("/frame.png?exposure=1");
        assert_eq!(&png.body[1..4], b"PNG");
        assert_eq!(png.content_type, "image/png");
    }
}
