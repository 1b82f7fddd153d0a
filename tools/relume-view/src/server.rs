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
