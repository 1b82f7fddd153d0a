//! A minimal W3C WebDriver client (plain HTTP/1.1 JSON over `std::net::TcpStream`, one
//! request per connection) and the processes a viewer test starts, each killed when its guard
//! is dropped, so that a failing assertion (a panic unwinds through the guards) leaves no
//! chromedriver, chromium or server behind.

use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A child process killed (and reaped) on drop.
pub struct Killed(pub Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// `METHOD http://host:port/path` with an optional JSON body: (status, body bytes).
pub fn http(method: &str, url: &str, body: Option<&Value>) -> (u16, Vec<u8>) {
    let rest = url.strip_prefix("http://").expect("http:// URL");
    let (host, path) = rest.split_once('/').map_or((rest, "/".to_string()), |(h, p)| (h, format!("/{p}")));
    let mut stream = TcpStream::connect(host).unwrap_or_else(|e| panic!("connect {host}: {e}"));
    stream.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    let body = body.map(|b| b.to_string()).unwrap_or_default();
    let head = format!(
        "{method} {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes()).unwrap();
    stream.write_all(body.as_bytes()).unwrap();
    let mut reader = BufReader::new(stream);
    let mut status_line = String::new();
    reader.read_line(&mut status_line).unwrap();
    let status: u16 = status_line.split_whitespace().nth(1).and_then(|s| s.parse().ok()).unwrap_or(0);
    let mut length = None;
    loop {
        let mut line = String::new();
        reader.read_line(&mut line).unwrap();
        if line.trim().is_empty() {
            break;
        }
        if let Some((k, v)) = line.split_once(':') {
            if k.trim().eq_ignore_ascii_case("content-length") {
                length = v.trim().parse::<usize>().ok();
            }
        }
    }
    let mut bytes = Vec::new();
    match length {
        Some(n) => {
            bytes.resize(n, 0);
            reader.read_exact(&mut bytes).unwrap();
        }
        None => {
            reader.read_to_end(&mut bytes).unwrap();
        }
    }
    (status, bytes)
}

/// A free TCP port on 127.0.0.1 (bound and released: chromedriver takes its port as a number).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// chromedriver and one headless chromium session.
pub struct Browser {
    base: String,
    session: String,
    _driver: Killed,
}

impl Browser {
    /// Starts chromedriver and a headless chromium whose WebGL2 runs on SwiftShader (no GPU).
    pub fn start(window: (u32, u32)) -> Browser {
        let port = free_port();
        let driver = Command::new("chromedriver")
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("cannot start chromedriver");
        let driver = Killed(driver);
        let base = format!("http://127.0.0.1:{port}");
        let start = Instant::now();
        while TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(start.elapsed() < Duration::from_secs(20), "chromedriver did not listen on {port}");
            std::thread::sleep(Duration::from_millis(50));
        }
        let capabilities = json!({"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": "/usr/bin/chromium",
                "args": ["--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--use-angle=swiftshader",
                         "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist", "--force-device-scale-factor=1",
                         format!("--window-size={},{}", window.0, window.1)]
            }
        }}});
        let (status, body) = http("POST", &format!("{base}/session"), Some(&capabilities));
        let reply: Value = serde_json::from_slice(&body).unwrap_or(Value::Null);
        assert_eq!(status, 200, "new session: {reply}");
        let session = reply["value"]["sessionId"].as_str().expect("a session id").to_string();
        Browser { base, session, _driver: driver }
    }

    /// A WebDriver command: its `value`; panics with the error otherwise.
    pub fn command(&self, method: &str, path: &str, body: Option<Value>) -> Value {
        let url = format!("{}/session/{}{path}", self.base, self.session);
        let (status, bytes) = http(method, &url, body.as_ref());
        let reply: Value = serde_json::from_slice(&bytes).unwrap_or(Value::Null);
        assert_eq!(status, 200, "{method} {path}: {reply}");
        reply["value"].clone()
    }

    pub fn open(&self, url: &str) {
        self.command("POST", "/url", Some(json!({"url": url})));
    }

    /// Runs `script` (a function body) in the page with `args`; its return value.
    pub fn eval(&self, script: &str, args: Value) -> Value {
        self.command("POST", "/execute/sync", Some(json!({"script": script, "args": args})))
    }

    /// Polls `condition` (a JS expression) until it is true; panics with `what` and the page's
    /// error after `seconds`.
    pub fn wait_for(&self, condition: &str, what: &str, seconds: f64) {
        let start = Instant::now();
        loop {
            let ok = self.eval(&format!("return !!({condition});"), json!([]));
            if ok == Value::Bool(true) {
                return;
            }
            if start.elapsed().as_secs_f64() > seconds {
                let error =
                    self.eval("return window.relumeView ? window.relumeView.error : 'no relumeView';", json!([]));
                panic!("{what}: not after {seconds} s (page error: {error})");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// The element of a CSS selector (its WebDriver reference).
    pub fn element(&self, css: &str) -> Value {
        let found = self.command("POST", "/element", Some(json!({"using": "css selector", "value": css})));
        found.as_object().and_then(|o| o.values().next().cloned()).expect("element reference")
    }

    /// A pointer drag from the element's centre by (dx, dy) CSS pixels, in steps.
    pub fn drag(&self, element: &Value, dx: i64, dy: i64) {
        let id = element.as_str().unwrap();
        let origin = json!({"element-6066-11e4-a52e-4f735466cecf": id});
        let mut actions = vec![
            json!({"type": "pointerMove", "duration": 0, "origin": origin, "x": 0, "y": 0}),
            json!({"type": "pointerDown", "button": 0}),
        ];
        for k in 1..=5 {
            actions.push(json!({"type": "pointerMove", "duration": 20, "origin": "pointer", "x": dx / 5, "y": dy / 5}));
            let _ = k;
        }
        actions.push(json!({"type": "pointerUp", "button": 0}));
        let body = json!({"actions": [{"type": "pointer", "id": "mouse", "parameters": {"pointerType": "mouse"}, "actions": actions}]});
        self.command("POST", "/actions", Some(body));
    }

    /// A PNG screenshot of the window.
    pub fn screenshot(&self) -> Vec<u8> {
        let text = self.command("GET", "/screenshot", None);
        base64_decode(text.as_str().expect("base64 screenshot"))
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        // Ends chromium; chromedriver itself is killed by its guard.
        let _ = http("DELETE", &format!("{}/session/{}", self.base, self.session), None);
    }
}

/// Standard base64 (RFC 4648 §4), padding and whitespace ignored.
pub fn base64_decode(text: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => Some(c - b'A'),
        b'a'..=b'z' => Some(c - b'a' + 26),
        b'0'..=b'9' => Some(c - b'0' + 52),
        b'+' => Some(62),
        b'/' => Some(63),
        _ => None,
    };
    let digits: Vec<u8> = text.bytes().filter_map(value).collect();
    let mut out = Vec::with_capacity(digits.len() * 3 / 4);
    for chunk in digits.chunks(4) {
        let n = chunk.iter().enumerate().fold(0u32, |n, (i, &d)| n | (u32::from(d) << (18 - 6 * i)));
        for k in 0..chunk.len().saturating_sub(1) {
            out.push((n >> (16 - 8 * k)) as u8);
        }
    }
    out
}
