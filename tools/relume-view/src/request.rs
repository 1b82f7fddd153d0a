//! HTTP/1.1 requests as the viewer reads them: the request line and headers of a GET (RFC 9112
//! §3, §5), and the routes. Every route is a fixed name; nothing in a request names a file, so
//! a path such as `/../model.npz` or `/%2e%2e/x` is simply not a route (404). Query values are
//! numbers and indices, checked here: a bad one is a 400 with the parameter named, before any
//! work.

use std::io::BufRead;

/// Longest request head accepted (request line and headers together).
pub const MAX_HEAD_BYTES: usize = 16 << 10;

/// What a request asks for.
#[derive(Clone, Debug, PartialEq)]
pub enum Route {
    /// `/`: the page.
    Page,
    /// `/viewer.js`: the page's script.
    Script,
    /// `/info.json`: the model, its maps and controls.
    Info,
    /// `/frame.png?…`: the frame as relight's PNG.
    FramePng(FrameQuery),
    /// `/frame.rgb?…`: the same frame's 8-bit sRGB pixels, uncompressed (the page's stream).
    FrameRgb(FrameQuery),
    /// `/model.gltf`: vertex models' mesh and per-vertex SH transfer (the glTF export).
    Model,
    /// `/env.bin?map=I`: map I's linear RGB texels (f32, little-endian), for the page's
    /// background of vertex models.
    Env { map: usize },
}

/// The parameters of one frame; absent ones take the defaults (no rotation, the first map,
/// the model's own K, no exposure, the scene's lights).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameQuery {
    /// `rotate=DEG`: the lighting turned about +Y.
    pub rotate_deg: f64,
    /// `map=I`: which of the maps given on the command line.
    pub map: usize,
    /// `terms=K`: Haar models' lighting terms (K ≥ 1).
    pub terms: Option<usize>,
    /// `exposure=EV`: stops applied to the 8-bit frame.
    pub exposure_ev: f32,
    /// `light=x,y,z`: DTIT models' first light moved there.
    pub light: Option<[f64; 3]>,
    /// `aim=x,y,z`: DTIT models' first light pointed that way (spots).
    pub aim: Option<[f64; 3]>,
}

/// A request the viewer refuses, with its HTTP status.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RequestError {
    #[error("400 bad request: {0}")]
    Bad(String),
    #[error("404 not found: {0}")]
    NotFound(String),
    #[error("405 method not allowed: {0} (only GET and HEAD)")]
    Method(String),
    #[error("431 request head longer than {MAX_HEAD_BYTES} bytes")]
    TooLarge,
}

impl RequestError {
    pub fn status(&self) -> (u16, &'static str) {
        match self {
            RequestError::Bad(_) => (400, "Bad Request"),
            RequestError::NotFound(_) => (404, "Not Found"),
            RequestError::Method(_) => (405, "Method Not Allowed"),
            RequestError::TooLarge => (431, "Request Header Fields Too Large"),
        }
    }
}

/// One parsed request head.
#[derive(Clone, Debug, PartialEq)]
pub struct Request {
    /// `GET` or `HEAD`.
    pub head_only: bool,
    /// The request target, as sent.
    pub target: String,
    /// Whether the connection stays open after the response (HTTP/1.1 unless
    /// `Connection: close`; HTTP/1.0 only with `Connection: keep-alive`).
    pub keep_alive: bool,
}

/// Reads one request head; `Ok(None)` at a clean end of the connection.
pub fn read_request(reader: &mut impl BufRead) -> std::io::Result<Option<Result<Request, RequestError>>> {
    let mut head = Vec::new();
    loop {
        let mut line = Vec::new();
        let room = (MAX_HEAD_BYTES + 1 - head.len().min(MAX_HEAD_BYTES)) as u64;
        let n = std::io::Read::take(&mut *reader, room).read_until(b'\n', &mut line)?;
        if n == 0 {
            return Ok(if head.is_empty() { None } else { Some(Err(RequestError::Bad("truncated request".into()))) });
        }
        head.extend_from_slice(&line);
        if head.len() > MAX_HEAD_BYTES {
            return Ok(Some(Err(RequestError::TooLarge)));
        }
        // A blank line ends the head (CRLF, or a bare LF, RFC 9112 §2.2); blank lines before
        // the request line are ignored.
        if line == b"\r\n" || line == b"\n" {
            if head.len() == line.len() {
                head.clear();
                continue;
            }
            break;
        }
    }
    Ok(Some(parse_head(&String::from_utf8_lossy(&head))))
}

/// Parses a request head (request line, then `Name: value` lines).
pub fn parse_head(head: &str) -> Result<Request, RequestError> {
    let mut lines = head.lines();
    let line = lines.next().unwrap_or("");
    let mut parts = line.split_ascii_whitespace();
    let (Some(method), Some(target), Some(version), None) = (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Err(RequestError::Bad(format!("request line {line:?}: expected METHOD TARGET HTTP/1.x")));
    };
    let http10 = match version {
        "HTTP/1.1" => false,
        "HTTP/1.0" => true,
        other => return Err(RequestError::Bad(format!("unsupported protocol {other:?}"))),
    };
    let head_only = match method {
        "GET" => false,
        "HEAD" => true,
        other => return Err(RequestError::Method(other.into())),
    };
    let mut keep_alive = !http10;
    for header in lines {
        if let Some((name, value)) = header.split_once(':') {
            if name.trim().eq_ignore_ascii_case("connection") {
                let value = value.trim().to_ascii_lowercase();
                if value.split(',').any(|t| t.trim() == "close") {
                    keep_alive = false;
                } else if value.split(',').any(|t| t.trim() == "keep-alive") {
                    keep_alive = true;
                }
            }
        }
    }
    Ok(Request { head_only, target: target.to_string(), keep_alive })
}

/// The route of a request target (`/path?query`).
pub fn route(target: &str) -> Result<Route, RequestError> {
    let (path, query) = target.split_once('?').unwrap_or((target, ""));
    let params = parse_query(query)?;
    let only = |allowed: &[&str]| -> Result<(), RequestError> {
        match params.iter().find(|(k, _)| !allowed.contains(&k.as_str())) {
            Some((k, _)) => Err(RequestError::Bad(format!("{path} takes no parameter {k:?}"))),
            None => Ok(()),
        }
    };
    match path {
        "/" | "/index.html" => only(&[]).map(|_| Route::Page),
        "/viewer.js" => only(&[]).map(|_| Route::Script),
        "/info.json" => only(&[]).map(|_| Route::Info),
        "/model.gltf" => only(&[]).map(|_| Route::Model),
        "/frame.png" => frame_query(&params).map(Route::FramePng),
        "/frame.rgb" => frame_query(&params).map(Route::FrameRgb),
        "/env.bin" => {
            only(&["map"])?;
            let map = match params.iter().find(|(k, _)| k == "map") {
                Some((_, v)) => index("map", v)?,
                None => 0,
            };
            Ok(Route::Env { map })
        }
        other => {
            Err(RequestError::NotFound(format!("no page {other:?} (the viewer serves /, /frame.png, /info.json)")))
        }
    }
}

/// `key=value` pairs of a query string, percent-decoded (RFC 3986 §2.1; `+` is a space, as
/// HTML forms send it). A repeated key is refused: which one would count is a guess.
pub fn parse_query(query: &str) -> Result<Vec<(String, String)>, RequestError> {
    let mut pairs: Vec<(String, String)> = Vec::new();
    for part in query.split('&').filter(|p| !p.is_empty()) {
        let (k, v) = part.split_once('=').unwrap_or((part, ""));
        let (k, v) = (percent_decode(k)?, percent_decode(v)?);
        if pairs.iter().any(|(seen, _)| *seen == k) {
            return Err(RequestError::Bad(format!("parameter {k:?} given twice")));
        }
        pairs.push((k, v));
    }
    Ok(pairs)
}

fn percent_decode(text: &str) -> Result<String, RequestError> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'%' => {
                let hex = bytes.get(i + 1..i + 3).and_then(|h| std::str::from_utf8(h).ok());
                let byte = hex.and_then(|h| u8::from_str_radix(h, 16).ok());
                out.push(byte.ok_or_else(|| RequestError::Bad(format!("bad percent escape in {text:?}")))?);
                i += 3;
            }
            b'+' => {
                out.push(b' ');
                i += 1;
            }
            b => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8(out).map_err(|_| RequestError::Bad(format!("{text:?} is not UTF-8")))
}

fn frame_query(params: &[(String, String)]) -> Result<FrameQuery, RequestError> {
    let mut q = FrameQuery::default();
    for (k, v) in params {
        match k.as_str() {
            "rotate" => q.rotate_deg = finite("rotate", v)?,
            "map" => q.map = index("map", v)?,
            "terms" => {
                let k = index("terms", v)?;
                if k == 0 {
                    return Err(RequestError::Bad("terms=0: a Haar model needs at least one lighting term".into()));
                }
                q.terms = Some(k);
            }
            "exposure" => q.exposure_ev = finite("exposure", v)? as f32,
            "light" => q.light = Some(vector("light", v)?),
            "aim" => {
                let aim = vector("aim", v)?;
                if aim.iter().all(|&c| c == 0.0) {
                    return Err(RequestError::Bad("aim=0,0,0 has no direction".into()));
                }
                q.aim = Some(aim);
            }
            other => {
                return Err(RequestError::Bad(format!(
                    "unknown frame parameter {other:?} (rotate, map, terms, exposure, light, aim)"
                )))
            }
        }
    }
    Ok(q)
}

/// A finite number (degrees and stops beyond ±1e6 are typing errors, not angles).
fn finite(name: &str, text: &str) -> Result<f64, RequestError> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v.abs() <= 1e6 => Ok(v),
        _ => Err(RequestError::Bad(format!("{name}={text:?}: expected a finite number of at most 1e6"))),
    }
}

fn index(name: &str, text: &str) -> Result<usize, RequestError> {
    text.trim()
        .parse::<usize>()
        .map_err(|_| RequestError::Bad(format!("{name}={text:?}: expected a non-negative integer")))
}

fn vector(name: &str, text: &str) -> Result<[f64; 3], RequestError> {
    let parts: Vec<&str> = text.split(',').collect();
    if parts.len() != 3 {
        return Err(RequestError::Bad(format!("{name}={text:?}: expected x,y,z")));
    }
    let mut v = [0.0; 3];
    for (c, part) in v.iter_mut().zip(parts) {
        *c = finite(name, part)?;
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bad(target: &str) -> String {
        match route(target) {
            Err(RequestError::Bad(why)) => why,
            other => panic!("{target}: expected 400, got {other:?}"),
        }
    }

    #[test]
    fn frame_parameters_are_parsed() {
        let r = route("/frame.png?rotate=-45.5&map=1&terms=200&exposure=%2B1.5&light=0.1,1.2,-3&aim=0,-1,0").unwrap();
        let q = FrameQuery {
            rotate_deg: -45.5,
            map: 1,
            terms: Some(200),
            exposure_ev: 1.5,
            light: Some([0.1, 1.2, -3.0]),
            aim: Some([0.0, -1.0, 0.0]),
        };
        assert_eq!(r, Route::FramePng(q));
        assert_eq!(route("/frame.rgb").unwrap(), Route::FrameRgb(FrameQuery::default()));
        assert_eq!(route("/env.bin?map=2").unwrap(), Route::Env { map: 2 });
    }

    #[test]
    fn bad_values_are_refused_naming_the_parameter() {
        for (target, named) in [
            ("/frame.png?rotate=abc", "rotate"),
            ("/frame.png?rotate=NaN", "rotate"),
            ("/frame.png?rotate=inf", "rotate"),
            ("/frame.png?rotate=1e300", "rotate"),
            ("/frame.png?rotate=", "rotate"),
            ("/frame.png?map=-1", "map"),
            ("/frame.png?map=1.5", "map"),
            ("/frame.png?terms=0", "terms"),
            ("/frame.png?light=1,2", "light"),
            ("/frame.png?light=1,2,x", "light"),
            ("/frame.png?aim=0,0,0", "aim"),
            ("/frame.png?rotate=1&rotate=2", "rotate"),
            ("/frame.png?zoom=2", "zoom"),
            ("/frame.png?rotate=%zz", "percent"),
            ("/info.json?map=0", "map"),
        ] {
            let why = bad(target);
            assert!(why.contains(named), "{target}: {why}");
        }
    }

    #[test]
    fn unknown_paths_and_traversal_are_not_found() {
        for target in [
            "/nope",
            "/../model.npz",
            "/%2e%2e/etc/passwd",
            "/frame.png/../../etc/passwd",
            "//etc/passwd",
            "/assets/envmaps/courtyard.exr",
            "/viewer.js/",
            "",
        ] {
            assert!(matches!(route(target), Err(RequestError::NotFound(_))), "{target}: {:?}", route(target));
        }
    }

    #[test]
    fn heads_are_parsed() {
        let r = parse_head("GET /frame.png?rotate=3 HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
        assert_eq!(r, Request { head_only: false, target: "/frame.png?rotate=3".into(), keep_alive: true });
        let r = parse_head("HEAD / HTTP/1.1\r\nConnection: close\r\n\r\n").unwrap();
        assert!(r.head_only && !r.keep_alive);
        assert!(!parse_head("GET / HTTP/1.0\r\n\r\n").unwrap().keep_alive);
        assert!(matches!(parse_head("POST / HTTP/1.1\r\n\r\n"), Err(RequestError::Method(_))));
        assert!(matches!(parse_head("GET /\r\n\r\n"), Err(RequestError::Bad(_))));
        assert!(matches!(parse_head("GET / SPDY/3\r\n\r\n"), Err(RequestError::Bad(_))));
        assert!(matches!(parse_head("\r\n"), Err(RequestError::Bad(_))));
    }

    #[test]
    fn heads_are_read_from_a_stream_and_bounded() {
        let text = b"\r\nGET /a HTTP/1.1\r\nHost: x\r\n\r\nGET /b HTTP/1.1\r\n\r\n";
        let mut reader = std::io::BufReader::new(&text[..]);
        assert_eq!(read_request(&mut reader).unwrap().unwrap().unwrap().target, "/a");
        assert_eq!(read_request(&mut reader).unwrap().unwrap().unwrap().target, "/b");
        assert!(read_request(&mut reader).unwrap().is_none());
        let long = format!("GET / HTTP/1.1\r\nX: {}\r\n\r\n", "a".repeat(MAX_HEAD_BYTES));
        let mut reader = std::io::BufReader::new(long.as_bytes());
        assert_eq!(read_request(&mut reader).unwrap().unwrap(), Err(RequestError::TooLarge));
        let mut reader = std::io::BufReader::new(&b"GET / HTTP/1.1\r\nHost"[..]);
        assert!(matches!(read_request(&mut reader).unwrap().unwrap(), Err(RequestError::Bad(_))));
    }
}
