//! A small Chrome DevTools Protocol client for the operator page's tests: launches Debian's
//! headless `chromium` on a profile of its own and drives pages over the DevTools WebSocket
//! (JSON over tungstenite, flat sessions). Shared by `tests/it` and the binary's unit tests
//! (`src/cli/station/server.rs` includes this file), so some items are unused in each.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// Where Debian's `chromium` package puts the browser.
pub const CHROMIUM: &str = "/usr/bin/chromium";

/// How long any one DevTools call or wait may take before the test fails.
const DEADLINE: Duration = Duration::from_secs(30);

/// A headless Chromium, killed on drop.
pub struct Browser {
    child: Child,
    ws: WebSocket<MaybeTlsStream<TcpStream>>,
    next_id: u64,
    /// Every DevTools event received so far (messages with a `method` and no `id`).
    pub events: Vec<Value>,
    _profile: tempfile::TempDir,
}

/// One page (a target) with its flat session.
#[derive(Clone, Debug)]
pub struct Page {
    /// The target id (for `Target.closeTarget`).
    pub target: String,
    /// The session id its commands go to.
    pub session: String,
}

/// A key for [`Browser::key`]: DOM `key`, DOM `code`, Windows virtual key code.
#[derive(Clone, Copy, Debug)]
pub struct Key(pub &'static str, pub &'static str, pub i64);

/// The Shift key.
pub const SHIFT: Key = Key("Shift", "ShiftLeft", 16);
/// The up arrow.
pub const ARROW_UP: Key = Key("ArrowUp", "ArrowUp", 38);
/// The space bar.
pub const SPACE: Key = Key(" ", "Space", 32);
/// The Shift bit of `Input.dispatchKeyEvent`'s modifiers.
pub const MOD_SHIFT: i64 = 8;

impl Browser {
    /// Starts Chromium headless with remote debugging on a port it picks, and connects.
    /// Fails (never skips) when Chromium is not installed.
    #[track_caller]
    pub fn launch() -> Browser {
        assert!(
            Path::new(CHROMIUM).exists(),
            "install chromium (apt-get install chromium): {CHROMIUM} is missing, and the \
             operator page's tests drive it"
        );
        let profile = tempfile::tempdir().expect("a temporary profile directory");
        let mut child = Command::new(CHROMIUM)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--no-default-browser-check",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--disable-extensions",
                "--disable-features=MediaRouter,OptimizationHints,Translate",
                "--window-size=1280,820",
                "--remote-debugging-address=127.0.0.1",
                "--remote-debugging-port=0",
            ])
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .arg("about:blank")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {CHROMIUM}: {e}"));
        let stderr = child.stderr.take().expect("piped stderr");
        let (tx, rx) = mpsc::channel();
        // Reads stderr to its end (so that Chromium never blocks on a full pipe).
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines() {
                let Ok(line) = line else { break };
                if let Some(at) = line.find("ws://") {
                    let _ = tx.send(line[at..].trim().to_string());
                }
            }
        });
        let url = match rx.recv_timeout(DEADLINE) {
            Ok(url) => url,
            Err(_) => {
                let _ = child.kill();
                panic!("chromium printed no 'DevTools listening on ws://...' line in 30 s");
            }
        };
        let (ws, _) = tungstenite::connect(url.as_str())
            .unwrap_or_else(|e| panic!("cannot connect to chromium's DevTools at {url}: {e}"));
        if let MaybeTlsStream::Plain(s) = ws.get_ref() {
            s.set_read_timeout(Some(DEADLINE)).expect("a read timeout");
        }
        Browser {
            child,
            ws,
            next_id: 1,
            events: Vec::new(),
            _profile: profile,
        }
    }

    /// Sends one DevTools command (to `session`, or to the browser) and returns its result;
    /// a protocol error fails the test.
    #[track_caller]
    pub fn call(&mut self, session: Option<&str>, method: &str, params: Value) -> Value {
        let id = self.next_id;
        self.next_id += 1;
        let mut msg = json!({"id": id, "method": method, "params": params});
        if let Some(s) = session {
            msg["sessionId"] = json!(s);
        }
        self.ws
            .send(Message::text(msg.to_string()))
            .unwrap_or_else(|e| panic!("{method}: cannot send to chromium: {e}"));
        let start = Instant::now();
        loop {
            assert!(start.elapsed() < DEADLINE, "{method}: no answer in 30 s");
            let reply = match self.ws.read() {
                Ok(Message::Text(t)) => t,
                Ok(_) => continue,
                Err(e) => panic!("{method}: chromium's DevTools socket failed: {e}"),
            };
            let v: Value = serde_json::from_str(reply.as_str()).expect("DevTools sends JSON");
            if v.get("id").and_then(Value::as_u64) == Some(id) {
                if let Some(err) = v.get("error") {
                    panic!("{method}: {err}");
                }
                return v["result"].clone();
            }
            if v.get("method").is_some() {
                self.events.push(v);
            }
        }
    }

    /// Opens a new page on `about:blank`, attached, with the Page, Runtime and Network
    /// domains on (so that every request it makes is in [`Browser::request_urls`]) and focus
    /// emulated (a headless page otherwise has none, and the operator page releases the
    /// controls on blur).
    pub fn new_page(&mut self) -> Page {
        let target =
            self.call(None, "Target.createTarget", json!({"url": "about:blank"}))["targetId"]
                .as_str()
                .expect("a target id")
                .to_string();
        let session = self.call(
            None,
            "Target.attachToTarget",
            json!({"targetId": target, "flatten": true}),
        )["sessionId"]
            .as_str()
            .expect("a session id")
            .to_string();
        let page = Page { target, session };
        let s = Some(page.session.as_str());
        self.call(s, "Page.enable", json!({}));
        self.call(s, "Runtime.enable", json!({}));
        self.call(s, "Network.enable", json!({}));
        self.call(
            s,
            "Emulation.setFocusEmulationEnabled",
            json!({"enabled": true}),
        );
        page
    }

    /// Loads `url` in the page.
    pub fn navigate(&mut self, page: &Page, url: &str) {
        let r = self.call(Some(&page.session), "Page.navigate", json!({"url": url}));
        assert!(r.get("errorText").is_none(), "navigate to {url}: {r}");
    }

    /// Evaluates `expression` in the page and returns its value (JSON); an exception fails
    /// the test.
    #[track_caller]
    pub fn eval(&mut self, page: &Page, expression: &str) -> Value {
        let r = self.call(
            Some(&page.session),
            "Runtime.evaluate",
            json!({"expression": expression, "returnByValue": true, "awaitPromise": true}),
        );
        if let Some(e) = r.get("exceptionDetails") {
            panic!("{expression}: threw {e}");
        }
        r["result"]["value"].clone()
    }

    /// Evaluates `expression` until it is truthy (every 10 ms) and returns its value; fails
    /// after 30 s saying what it waited for.
    #[track_caller]
    pub fn wait_for(&mut self, page: &Page, expression: &str) -> Value {
        let start = Instant::now();
        loop {
            let v = self.eval(page, expression);
            let truthy = match &v {
                Value::Null => false,
                Value::Bool(b) => *b,
                Value::Number(n) => n.as_f64() != Some(0.0),
                Value::String(s) => !s.is_empty(),
                _ => true,
            };
            if truthy {
                return v;
            }
            assert!(
                start.elapsed() < DEADLINE,
                "waited 30 s for the page: {expression}"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Sends one key event: `kind` is `keyDown` or `keyUp`, `modifiers` a bit set
    /// ([`MOD_SHIFT`]).
    pub fn key(&mut self, page: &Page, kind: &str, key: Key, modifiers: i64) {
        self.call(
            Some(&page.session),
            "Input.dispatchKeyEvent",
            json!({"type": kind, "key": key.0, "code": key.1,
                   "windowsVirtualKeyCode": key.2, "nativeVirtualKeyCode": key.2,
                   "modifiers": modifiers}),
        );
    }

    /// A PNG screenshot of the page.
    pub fn screenshot(&mut self, page: &Page) -> Vec<u8> {
        let r = self.call(
            Some(&page.session),
            "Page.captureScreenshot",
            json!({"format": "png"}),
        );
        base64_decode(r["data"].as_str().expect("screenshot data"))
    }

    /// Closes the page (as an operator closing the tab).
    pub fn close(&mut self, page: &Page) {
        self.call(None, "Target.closeTarget", json!({"targetId": page.target}));
    }

    /// Every URL a page requested so far (HTTP requests and WebSockets), from the Network
    /// events.
    pub fn request_urls(&mut self) -> Vec<String> {
        // Collect what arrived since the last call (a cheap command flushes the socket).
        self.call(None, "Target.getTargets", json!({}));
        self.events
            .iter()
            .filter_map(|e| match e["method"].as_str() {
                Some("Network.requestWillBeSent") => e["params"]["request"]["url"].as_str(),
                Some("Network.webSocketCreated") => e["params"]["url"].as_str(),
                _ => None,
            })
            .map(str::to_string)
            .collect()
    }

    /// The page's console messages and exceptions so far, for failure messages.
    pub fn console(&self) -> Vec<String> {
        self.events
            .iter()
            .filter_map(|e| match e["method"].as_str() {
                Some("Runtime.consoleAPICalled") => Some(e["params"]["args"].to_string()),
                Some("Runtime.exceptionThrown") => {
                    Some(e["params"]["exceptionDetails"].to_string())
                }
                _ => None,
            })
            .collect()
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Standard base64 (DevTools' screenshots), padding and whitespace ignored.
pub fn base64_decode(text: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => Some(c - b'A'),
        b'a'..=b'z' => Some(c - b'a' + 26),
        b'0'..=b'9' => Some(c - b'0' + 52),
        b'+' => Some(62),
        b'/' => Some(63),
        _ => None,
    };
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for v in text.bytes().filter_map(value) {
        acc = ((acc << 6) | u32::from(v)) & 0xFFFF;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn base64_decodes() {
        assert_eq!(super::base64_decode("aGVsbG8gd29ybGQ="), b"hello world");
        assert_eq!(super::base64_decode("AAEC/w=="), [0, 1, 2, 255]);
    }
}
