//! The operator page's server: HTTP for the page's three embedded files and one WebSocket
//! per page (the protocol of [`wavegate::station::wire`]), on std threads with sync
//! tungstenite.
//!
//! Threads: one accepts; each connection gets one that reads the HTTP head and answers it;
//! a WebSocket page keeps that thread as its reader and gets a writer thread of its own.
//! Splitting the two is what makes a published frame go out at once: the writer sleeps on a
//! condition variable that `publish_*` signals (no polling interval to wait out), while the
//! reader sleeps in `read` on the same socket. The callers of `publish_*` only swap a slot
//! or push on a bounded queue under a short lock, so a stalled page never blocks them.

use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

use anyhow::Context;
use serde::{Deserialize, Serialize};
use tungstenite::protocol::{Role, WebSocketConfig};
use tungstenite::{Bytes, Message, Utf8Bytes, WebSocket};
use wavegate::station::command::OperatorInput;
use wavegate::station::wire::Hello;

const INDEX_HTML: &str = include_str!("page/index.html");
const STATION_JS: &str = include_str!("page/station.js");
const STATION_CSS: &str = include_str!("page/station.css");

/// Largest HTTP request head read; a longer one gets 400.
const MAX_HEAD: usize = 8 * 1024;
/// Headers parsed at most; more get 400.
const MAX_HEADERS: usize = 64;
/// Time a client has to send its whole request head.
const HEAD_TIMEOUT: Duration = Duration::from_secs(5);
/// Text messages queued per page before the page is closed as too slow.
const MAX_TEXT_QUEUE: usize = 256;
/// Largest message a page may send (its messages are ~150 bytes of JSON).
const MAX_PAGE_MESSAGE: usize = 64 * 1024;
/// The writer pings a page it has had nothing to send to for this long...
const PING_EVERY: Duration = Duration::from_secs(2);
/// ...and the reader closes a page that sent nothing (not even the pong) for this long.
const PAGE_SILENT: Duration = Duration::from_secs(10);
/// A write that makes no progress this long closes the page (its socket stalled).
const WRITE_STALL: Duration = Duration::from_secs(5);
/// Connections served at once; more are dropped at accept.
const MAX_CONNECTIONS: usize = 64;

/// What the pages tell the station.
#[derive(Clone, Debug, PartialEq)]
pub enum PageEvent {
    /// A page opened its WebSocket (`page` numbers the connections from 1).
    Connected {
        /// The page's connection number.
        page: u64,
    },
    /// The page's operator input (`{"type":"input",...}`).
    Input {
        /// The page's connection number.
        page: u64,
        /// The input as the page sent it.
        input: OperatorInput,
    },
    /// The page painted a frame (`{"type":"painted","frame":N,"t":MS}`).
    Painted {
        /// The page's connection number.
        page: u64,
        /// The frame number painted.
        frame: u64,
        /// When it was painted, ms since the Unix epoch (the page's clock).
        t: f64,
    },
    /// The page's socket closed, failed, or went silent for too long.
    Closed {
        /// The page's connection number.
        page: u64,
    },
}

/// The page server: serves the operator's page and broadcasts the station's messages to every
/// connected page. Dropping it stops accepting and closes the pages.
#[derive(Debug)]
pub struct PageServer {
    shared: Arc<Shared>,
    addr: SocketAddr,
}

impl PageServer {
    /// Binds `addr` now (a taken port is an error now) and accepts on a thread of its own.
    /// The receiver gets every [`PageEvent`]; it is unbounded, so read it.
    pub fn spawn(
        addr: SocketAddr,
        hello: Hello,
    ) -> anyhow::Result<(PageServer, Receiver<PageEvent>)> {
        let listener = TcpListener::bind(addr)
            .with_context(|| format!("cannot listen for the page on {addr}"))?;
        let addr = listener
            .local_addr()
            .context("cannot read the page server's address")?;
        let (events, rx) = mpsc::channel();
        let shared = Arc::new(Shared {
            hello: Mutex::new(hello),
            pages: Mutex::new(Pages::default()),
            stop: AtomicBool::new(false),
            next_page: AtomicU64::new(1),
            ignored: AtomicU64::new(0),
            connections: AtomicUsize::new(0),
            events,
        });
        let accept = Arc::clone(&shared);
        std::thread::Builder::new()
            .name("page-accept".into())
            .spawn(move || accept_loop(&listener, &accept))
            .context("cannot start the page server's thread")?;
        Ok((PageServer { shared, addr }, rx))
    }

    /// The address bound (with the port the system chose for port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Replaces the hello sent to pages that connect from now on (frame size known after the
    /// first frame; events appended).
    pub fn set_hello(&self, hello: Hello) {
        *lock(&self.shared.hello) = hello;
    }

    /// Broadcasts one frame: the state JSON text message, then the binary frame message. Per
    /// page only the newest unsent frame is kept (a slow page skips frames, it never queues
    /// them); a page that connects later starts with the newest one.
    pub fn publish_frame(&self, state_json: Arc<str>, frame_message: Arc<[u8]>) {
        let slot = FrameSlot {
            state: state_json,
            frame: frame_message,
        };
        let mut pages = lock(&self.shared.pages);
        for page in &pages.open {
            let mut out = lock(&page.outbox);
            out.frame = Some(slot.clone());
            page.wake.notify_one();
        }
        pages.last_frame = Some(slot);
    }

    /// Broadcasts a text message (event, command echo) to every page, queued per page
    /// (bounded; a page that falls [`MAX_TEXT_QUEUE`] behind is closed).
    pub fn publish_text(&self, json: Arc<str>) {
        let pages = lock(&self.shared.pages);
        for page in &pages.open {
            let mut out = lock(&page.outbox);
            if out.texts.len() >= MAX_TEXT_QUEUE {
                // Too slow: end it now (the shut socket fails the writer's stalled write).
                out.closing = true;
                let _ = page.socket.shutdown(Shutdown::Both);
            } else {
                out.texts.push_back(Outgoing::Text(Arc::clone(&json)));
            }
            page.wake.notify_one();
        }
    }

    /// Pages connected now.
    // Part of the API the station codes against; the station does not read it yet.
    #[cfg_attr(not(test), allow(dead_code))]
    pub fn pages(&self) -> usize {
        lock(&self.shared.pages).open.len()
    }

    /// Page messages ignored so far: not JSON, of an unknown type, malformed, or binary
    /// (for the station's summary).
    #[cfg_attr(not(test), allow(dead_code))]
    pub fn ignored_messages(&self) -> u64 {
        self.shared.ignored.load(Ordering::Relaxed)
    }
}

impl Drop for PageServer {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        // Wake the accept thread out of `accept` with a connection of our own.
        let ip = match self.addr.ip() {
            IpAddr::V4(ip) if ip.is_unspecified() => IpAddr::V4(Ipv4Addr::LOCALHOST),
            IpAddr::V6(ip) if ip.is_unspecified() => IpAddr::V6(Ipv6Addr::LOCALHOST),
            ip => ip,
        };
        let _ = TcpStream::connect_timeout(
            &SocketAddr::new(ip, self.addr.port()),
            Duration::from_secs(1),
        );
        for page in &lock(&self.shared.pages).open {
            lock(&page.outbox).closing = true;
            page.wake.notify_one();
        }
    }
}

/// A frame as published: both messages, shared by every page.
#[derive(Clone, Debug)]
struct FrameSlot {
    state: Arc<str>,
    frame: Arc<[u8]>,
}

#[derive(Debug)]
struct Shared {
    hello: Mutex<Hello>,
    pages: Mutex<Pages>,
    stop: AtomicBool,
    next_page: AtomicU64,
    ignored: AtomicU64,
    connections: AtomicUsize,
    events: Sender<PageEvent>,
}

#[derive(Debug, Default)]
struct Pages {
    open: Vec<Arc<Page>>,
    last_frame: Option<FrameSlot>,
}

/// One connected page, shared by its reader and writer threads.
#[derive(Debug)]
struct Page {
    id: u64,
    outbox: Mutex<Outbox>,
    wake: Condvar,
    /// A handle on the socket, for the writer to shut it down.
    socket: TcpStream,
    /// Set by the first thread to see the page end.
    ended: AtomicBool,
}

#[derive(Debug, Default)]
struct Outbox {
    frame: Option<FrameSlot>,
    texts: VecDeque<Outgoing>,
    closing: bool,
}

#[derive(Debug)]
enum Outgoing {
    Text(Arc<str>),
    Pong(Bytes),
}

/// The hello as sent: `{"type":"hello", ...}`.
#[derive(Serialize)]
struct HelloMessage<'a> {
    #[serde(rename = "type")]
    message: &'static str,
    #[serde(flatten)]
    hello: &'a Hello,
}

/// What a page may send.
#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
enum FromPage {
    Input(OperatorInput),
    Painted { frame: u64, t: f64 },
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panicking holder cannot leave these structures half-made: keep serving.
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

fn accept_loop(listener: &TcpListener, shared: &Arc<Shared>) {
    loop {
        let accepted = listener.accept();
        if shared.stop.load(Ordering::SeqCst) {
            return;
        }
        let Ok((stream, _)) = accepted else {
            // Out of descriptors and the like: wait a little rather than spin.
            std::thread::sleep(Duration::from_millis(10));
            continue;
        };
        if shared.connections.fetch_add(1, Ordering::SeqCst) >= MAX_CONNECTIONS {
            shared.connections.fetch_sub(1, Ordering::SeqCst);
            continue;
        }
        let conn = Arc::clone(shared);
        let spawned = std::thread::Builder::new()
            .name("page-conn".into())
            .spawn(move || {
                serve_connection(stream, &conn);
                conn.connections.fetch_sub(1, Ordering::SeqCst);
            });
        if spawned.is_err() {
            shared.connections.fetch_sub(1, Ordering::SeqCst);
        }
    }
}

/// A parsed request head: what the routing needs.
struct Head {
    method: String,
    path: String,
    headers: Vec<(String, String)>,
    len: usize,
}

impl Head {
    fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }

    fn header_has_token(&self, name: &str, token: &str) -> bool {
        self.headers
            .iter()
            .filter(|(n, _)| n.eq_ignore_ascii_case(name))
            .flat_map(|(_, v)| v.split(','))
            .any(|t| t.trim().eq_ignore_ascii_case(token))
    }
}

/// Reads the request head into `buf`; `None` (answered 400) when it is malformed, too long
/// or too slow.
fn read_head(stream: &mut TcpStream, buf: &mut Vec<u8>) -> Option<Head> {
    let mut chunk = [0u8; 2048];
    loop {
        let mut headers = [httparse::EMPTY_HEADER; MAX_HEADERS];
        let mut req = httparse::Request::new(&mut headers);
        match req.parse(buf) {
            Ok(httparse::Status::Complete(len)) => {
                let method = req.method?.to_string();
                let path = req.path?.to_string();
                let headers = req
                    .headers
                    .iter()
                    .map(|h| {
                        (
                            h.name.to_string(),
                            String::from_utf8_lossy(h.value).trim().to_string(),
                        )
                    })
                    .collect();
                return Some(Head {
                    method,
                    path,
                    headers,
                    len,
                });
            }
            Ok(httparse::Status::Partial) if buf.len() < MAX_HEAD => {}
            _ => return None,
        }
        match stream.read(&mut chunk) {
            Ok(0) | Err(_) => return None,
            Ok(n) => buf.extend_from_slice(&chunk[..n]),
        }
    }
}

fn respond(stream: &mut TcpStream, status: &str, extra: &str, content_type: &str, body: &[u8]) {
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\n\
         Cache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\n{extra}\
         Connection: close\r\n\r\n",
        body.len()
    );
    let _ = stream
        .write_all(head.as_bytes())
        .and_then(|()| stream.write_all(body))
        .and_then(|()| stream.flush());
    let _ = stream.shutdown(Shutdown::Write);
}

fn respond_error(stream: &mut TcpStream, status: &str, extra: &str) {
    let body = format!("{status}\n");
    respond(
        stream,
        status,
        extra,
        "text/plain; charset=utf-8",
        body.as_bytes(),
    );
    // Closing with unread input makes the kernel reset the connection, which can discard
    // the answer before the client reads it: read (a little of) what it still sends.
    let _ = stream.set_read_timeout(Some(Duration::from_millis(100)));
    let mut sink = [0u8; 4096];
    for _ in 0..16 {
        match stream.read(&mut sink) {
            Ok(0) | Err(_) => break,
            Ok(_) => {}
        }
    }
}

/// The page may talk only to its own server, and may not be framed by another site.
const PAGE_POLICY: &str = "Content-Security-Policy: default-src 'self'; connect-src 'self'; \
                           img-src 'self' data:; frame-ancestors 'none'\r\n";

fn serve_connection(mut stream: TcpStream, shared: &Arc<Shared>) {
    let _ = stream.set_read_timeout(Some(HEAD_TIMEOUT));
    let _ = stream.set_write_timeout(Some(WRITE_STALL));
    let _ = stream.set_nodelay(true);
    let mut buf = Vec::with_capacity(1024);
    let Some(head) = read_head(&mut stream, &mut buf) else {
        respond_error(&mut stream, "400 Bad Request", "");
        return;
    };
    if head.method != "GET" {
        respond_error(&mut stream, "405 Method Not Allowed", "Allow: GET\r\n");
        return;
    }
    let path = head.path.split('?').next().unwrap_or_default();
    let file = match path {
        "/" | "/index.html" => Some(("text/html; charset=utf-8", INDEX_HTML)),
        "/station.js" => Some(("text/javascript; charset=utf-8", STATION_JS)),
        "/station.css" => Some(("text/css; charset=utf-8", STATION_CSS)),
        _ => None,
    };
    if let Some((content_type, body)) = file {
        respond(
            &mut stream,
            "200 OK",
            PAGE_POLICY,
            content_type,
            body.as_bytes(),
        );
        return;
    }
    if path != "/ws" {
        respond_error(&mut stream, "404 Not Found", "");
        return;
    }
    if !head.header_has_token("upgrade", "websocket")
        || !head.header_has_token("connection", "upgrade")
    {
        respond_error(
            &mut stream,
            "426 Upgrade Required",
            "Upgrade: websocket\r\nConnection: Upgrade\r\n",
        );
        return;
    }
    if head.header("sec-websocket-version") != Some("13") {
        respond_error(
            &mut stream,
            "426 Upgrade Required",
            "Sec-WebSocket-Version: 13\r\n",
        );
        return;
    }
    let Some(key) = head.header("sec-websocket-key").filter(|k| !k.is_empty()) else {
        respond_error(&mut stream, "400 Bad Request", "");
        return;
    };
    if !same_origin(head.header("origin"), head.header("host"))
        || !head.header("host").is_some_and(host_is_an_address)
    {
        // Another site open in the operator's browser must not drive the robot, neither
        // directly (its Origin differs) nor by DNS rebinding (its name then resolves here,
        // so Origin and Host agree, but Host is that name, not an address).
        respond_error(&mut stream, "403 Forbidden", "");
        return;
    }
    let accept = tungstenite::handshake::derive_accept_key(key.as_bytes());
    let response = format!(
        "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Accept: {accept}\r\n\r\n"
    );
    if stream.write_all(response.as_bytes()).is_err() {
        return;
    }
    let rest = buf.get(head.len..).unwrap_or_default().to_vec();
    run_page(stream, rest, shared);
}

/// Whether a WebSocket request comes from the page itself: no `Origin` (not a browser), or an
/// `Origin` whose host:port is the `Host` the request was sent to.
fn same_origin(origin: Option<&str>, host: Option<&str>) -> bool {
    let Some(origin) = origin else {
        return true;
    };
    let Some(host) = host else {
        return false;
    };
    let Some(authority) = origin
        .strip_prefix("http://")
        .or_else(|| origin.strip_prefix("https://"))
    else {
        // `null` (a file or sandboxed page) and other schemes.
        return false;
    };
    let authority = authority.trim_end_matches('/');
    !authority.is_empty() && authority.eq_ignore_ascii_case(host)
}

/// Whether a `Host` header names the station by address (an IP literal or `localhost`,
/// with an optional port), as the operator's browser does; a DNS name is refused.
fn host_is_an_address(host: &str) -> bool {
    let name = match host.strip_prefix('[') {
        // [v6]:port
        Some(rest) => {
            return rest
                .split_once(']')
                .is_some_and(|(ip, _)| ip.parse::<std::net::Ipv6Addr>().is_ok());
        }
        None => host.rsplit_once(':').map_or(host, |(name, _)| name),
    };
    name.eq_ignore_ascii_case("localhost") || name.parse::<std::net::Ipv4Addr>().is_ok()
}

/// The reader's view of the socket: its writes go nowhere, since the writer thread owns the
/// outgoing side (tungstenite queues its automatic pong and close replies there; the reader
/// passes pongs to the writer instead, and the writer sends the close).
struct ReadHalf(TcpStream);

impl Read for ReadHalf {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.0.read(buf)
    }
}

impl Write for ReadHalf {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

fn ws_config() -> WebSocketConfig {
    WebSocketConfig::default()
        .max_message_size(Some(MAX_PAGE_MESSAGE))
        .max_frame_size(Some(MAX_PAGE_MESSAGE))
}

fn run_page(stream: TcpStream, rest: Vec<u8>, shared: &Arc<Shared>) {
    let (Ok(write_side), Ok(handle)) = (stream.try_clone(), stream.try_clone()) else {
        return;
    };
    if shared.stop.load(Ordering::SeqCst) {
        return;
    }
    let _ = stream.set_read_timeout(Some(PAGE_SILENT));
    let id = shared.next_page.fetch_add(1, Ordering::SeqCst);
    let hello = serde_json::to_string(&HelloMessage {
        message: "hello",
        hello: &lock(&shared.hello),
    });
    let Ok(hello) = hello else {
        return;
    };
    let page = {
        let mut pages = lock(&shared.pages);
        let page = Arc::new(Page {
            id,
            outbox: Mutex::new(Outbox {
                frame: pages.last_frame.clone(),
                texts: VecDeque::from([Outgoing::Text(Arc::from(hello))]),
                closing: false,
            }),
            wake: Condvar::new(),
            socket: handle,
            ended: AtomicBool::new(false),
        });
        pages.open.push(Arc::clone(&page));
        page
    };
    let _ = shared.events.send(PageEvent::Connected { page: id });
    let writer_page = Arc::clone(&page);
    let writer_shared = Arc::clone(shared);
    let writer = std::thread::Builder::new()
        .name("page-write".into())
        .spawn(move || {
            let ws = WebSocket::from_raw_socket(write_side, Role::Server, Some(ws_config()));
            write_loop(ws, &writer_page);
            end_page(&writer_page, &writer_shared);
            let _ = writer_page.socket.shutdown(Shutdown::Both);
        });
    if writer.is_err() {
        end_page(&page, shared);
        let _ = page.socket.shutdown(Shutdown::Both);
        return;
    }
    let ws =
        WebSocket::from_partially_read(ReadHalf(stream), rest, Role::Server, Some(ws_config()));
    read_loop(ws, &page, shared);
    end_page(&page, shared);
}

/// Reads the page's messages until it closes, fails or goes silent.
fn read_loop(mut ws: WebSocket<ReadHalf>, page: &Page, shared: &Shared) {
    loop {
        let message = match ws.read() {
            Ok(m) => m,
            Err(_) => return,
        };
        match message {
            Message::Text(text) => match serde_json::from_str::<FromPage>(text.as_str()) {
                Ok(FromPage::Input(input)) => {
                    let _ = shared.events.send(PageEvent::Input {
                        page: page.id,
                        input,
                    });
                }
                Ok(FromPage::Painted { frame, t }) => {
                    let _ = shared.events.send(PageEvent::Painted {
                        page: page.id,
                        frame,
                        t,
                    });
                }
                Err(_) => {
                    shared.ignored.fetch_add(1, Ordering::Relaxed);
                }
            },
            Message::Ping(data) => {
                let mut out = lock(&page.outbox);
                if out.texts.len() < MAX_TEXT_QUEUE {
                    out.texts.push_back(Outgoing::Pong(data));
                    page.wake.notify_one();
                }
            }
            Message::Pong(_) => {}
            Message::Close(_) => return,
            Message::Binary(_) | Message::Frame(_) => {
                shared.ignored.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

fn text_message(text: &Arc<str>) -> Message {
    struct Owner(Arc<str>);
    impl AsRef<[u8]> for Owner {
        fn as_ref(&self) -> &[u8] {
            self.0.as_bytes()
        }
    }
    // Shared with every page, not copied; a `str` is UTF-8, so the check passes.
    match Utf8Bytes::try_from(Bytes::from_owner(Owner(Arc::clone(text)))) {
        Ok(t) => Message::Text(t),
        Err(_) => Message::Text(Utf8Bytes::from(&**text)),
    }
}

/// Writes what is published to the page as soon as it is, until the page closes.
fn write_loop(mut ws: WebSocket<TcpStream>, page: &Page) {
    loop {
        let (texts, frame, closing, idle) = {
            let mut out = lock(&page.outbox);
            let mut idle = false;
            if !out.closing && out.texts.is_empty() && out.frame.is_none() {
                let (o, timeout) = page
                    .wake
                    .wait_timeout_while(out, PING_EVERY, |o| {
                        !o.closing && o.texts.is_empty() && o.frame.is_none()
                    })
                    .unwrap_or_else(PoisonError::into_inner);
                out = o;
                idle = timeout.timed_out();
            }
            (
                std::mem::take(&mut out.texts),
                out.frame.take(),
                out.closing,
                idle,
            )
        };
        if closing {
            let _ = ws.close(None);
            let _ = ws.flush();
            return;
        }
        let mut sent = Ok(());
        for t in texts {
            let m = match t {
                Outgoing::Text(s) => text_message(&s),
                Outgoing::Pong(data) => Message::Pong(data),
            };
            sent = sent.and_then(|()| ws.write(m));
        }
        if let Some(slot) = frame {
            sent = sent
                .and_then(|()| ws.write(text_message(&slot.state)))
                .and_then(|()| ws.write(Message::Binary(Bytes::from_owner(slot.frame))));
        }
        if idle {
            sent = sent.and_then(|()| ws.write(Message::Ping(Bytes::new())));
        }
        if sent.and_then(|()| ws.flush()).is_err() {
            return;
        }
    }
}

/// Ends a page once, from whichever thread sees the end first: the writer told to close,
/// the page forgotten, and one `Closed` event. Only the writer shuts the socket (after its
/// close frame, or when a stalled write gives up), which wakes the reader.
fn end_page(page: &Arc<Page>, shared: &Shared) {
    {
        let mut out = lock(&page.outbox);
        out.closing = true;
        page.wake.notify_one();
    }
    if page.ended.swap(true, Ordering::SeqCst) {
        return;
    }
    lock(&shared.pages).open.retain(|p| !Arc::ptr_eq(p, page));
    let _ = shared.events.send(PageEvent::Closed { page: page.id });
}

#[cfg(test)]
#[path = "../../../tests/it/browser.rs"]
mod browser;

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::Ipv4Addr;
    use tungstenite::client::IntoClientRequest;

    pub(super) fn hello() -> Hello {
        Hello {
            schema_version: 1,
            mode: "live".into(),
            width: 64,
            height: 48,
            max_linear: 0.5,
            max_angular: 1.0,
            assist: true,
            commands: true,
            gallery: false,
            d0: 20.0,
            units: "px".into(),
            events: Vec::new(),
        }
    }

    fn start() -> (PageServer, Receiver<PageEvent>) {
        PageServer::spawn(SocketAddr::from((Ipv4Addr::LOCALHOST, 0)), hello())
            .expect("a free port on 127.0.0.1")
    }

    /// Sends `request` as is and returns the whole response.
    fn http(server: &PageServer, request: &[u8]) -> String {
        let mut s = TcpStream::connect(server.local_addr()).expect("connect");
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        let _ = s.write_all(request);
        let mut out = Vec::new();
        let _ = s.read_to_end(&mut out);
        String::from_utf8_lossy(&out).into_owned()
    }

    fn next_event(rx: &Receiver<PageEvent>) -> PageEvent {
        rx.recv_timeout(Duration::from_secs(10))
            .expect("a page event within 10 s")
    }

    type Client = WebSocket<tungstenite::stream::MaybeTlsStream<TcpStream>>;

    fn connect(server: &PageServer, origin: Option<&str>) -> Result<Client, tungstenite::Error> {
        let addr = server.local_addr();
        let mut req = format!("ws://{addr}/ws").into_client_request()?;
        if let Some(o) = origin {
            req.headers_mut()
                .insert("Origin", o.parse().expect("a header value"));
        }
        let stream = TcpStream::connect(addr).expect("connect");
        stream
            .set_read_timeout(Some(Duration::from_secs(10)))
            .unwrap();
        let (ws, _) = tungstenite::client(req, tungstenite::stream::MaybeTlsStream::Plain(stream))
            .map_err(|e| match e {
                tungstenite::HandshakeError::Failure(e) => e,
                tungstenite::HandshakeError::Interrupted(_) => {
                    panic!("handshake interrupted")
                }
            })?;
        Ok(ws)
    }

    fn read_text(ws: &mut Client) -> serde_json::Value {
        match ws.read().expect("a message") {
            Message::Text(t) => serde_json::from_str(t.as_str()).expect("JSON"),
            other => panic!("expected a text message, got {other:?}"),
        }
    }

    #[test]
    fn serves_the_three_files_and_refuses_the_rest() {
        let (server, _rx) = start();
        for (path, ty, needle) in [
            ("/", "text/html", "<canvas"),
            ("/station.js", "text/javascript", "WebSocket"),
            ("/station.css", "text/css", "canvas"),
        ] {
            let r = http(
                &server,
                format!("GET {path} HTTP/1.1\r\nHost: x\r\n\r\n").as_bytes(),
            );
            assert!(r.starts_with("HTTP/1.1 200 OK\r\n"), "{path}: {r:.80}");
            assert!(r.contains(&format!("Content-Type: {ty}")), "{path}");
            assert!(r.contains("Cache-Control: no-store"), "{path}");
            assert!(r.contains(needle), "{path} lacks {needle}");
        }
        let r = http(&server, b"GET /nope HTTP/1.1\r\nHost: x\r\n\r\n");
        assert!(r.starts_with("HTTP/1.1 404 "), "{r}");
        let r = http(
            &server,
            b"POST / HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\n\r\n",
        );
        assert!(r.starts_with("HTTP/1.1 405 "), "{r}");
        let r = http(&server, b"GET /ws HTTP/1.1\r\nHost: x\r\n\r\n");
        assert!(r.starts_with("HTTP/1.1 426 "), "{r}");
    }

    #[test]
    fn malformed_or_oversized_requests_get_400() {
        let (server, _rx) = start();
        let r = http(&server, b"\x00\x01\x02 garbage\r\n\r\n");
        assert!(r.starts_with("HTTP/1.1 400 "), "{r}");
        let mut big = b"GET / HTTP/1.1\r\nHost: x\r\nX-Pad: ".to_vec();
        big.resize(9 * 1024, b'a');
        big.extend_from_slice(b"\r\n\r\n");
        let r = http(&server, &big);
        assert!(r.starts_with("HTTP/1.1 400 "), "{r}");
        let r = http(&server, b"GET / HTTP/1.1\r\n");
        assert!(r.starts_with("HTTP/1.1 400 "), "a head cut short: {r}");
        // Still serving.
        let r = http(&server, b"GET / HTTP/1.1\r\nHost: x\r\n\r\n");
        assert!(r.starts_with("HTTP/1.1 200 "), "{r}");
    }

    #[test]
    fn a_cross_origin_websocket_is_refused() {
        let (server, rx) = start();
        let addr = server.local_addr();
        for origin in ["http://evil.example", "null", "http://127.0.0.1:1"] {
            match connect(&server, Some(origin)) {
                Err(tungstenite::Error::Http(r)) => assert_eq!(r.status(), 403, "{origin}"),
                Err(e) => panic!("{origin}: expected 403, got {e}"),
                Ok(_) => panic!("{origin}: a cross-origin WebSocket was accepted"),
            }
        }
        assert!(rx.try_recv().is_err(), "a refused socket made an event");
        let mut ws = connect(&server, Some(&format!("http://{addr}"))).expect("same origin");
        assert_eq!(read_text(&mut ws)["type"], "hello");
    }

    #[test]
    fn a_page_gets_hello_then_frames_and_its_messages_become_events() {
        let (server, rx) = start();
        let mut ws = connect(&server, None).expect("connect");
        let page = match next_event(&rx) {
            PageEvent::Connected { page } => page,
            e => panic!("expected Connected, got {e:?}"),
        };
        let hello = read_text(&mut ws);
        assert_eq!(hello["type"], "hello");
        assert_eq!(hello["width"], 64);
        assert_eq!(server.pages(), 1);

        let bytes: Arc<[u8]> = (0..=255u8).collect::<Vec<_>>().into();
        server.publish_text(Arc::from(r#"{"type":"event","frame":1}"#));
        server.publish_frame(
            Arc::from(r#"{"type":"state","frame":7}"#),
            Arc::clone(&bytes),
        );
        assert_eq!(read_text(&mut ws)["type"], "event");
        assert_eq!(read_text(&mut ws)["frame"], 7);
        match ws.read().expect("the frame") {
            Message::Binary(b) => assert_eq!(&b[..], &bytes[..]),
            other => panic!("expected the binary frame, got {other:?}"),
        }

        ws.send(Message::text("not json")).unwrap();
        ws.send(Message::text(r#"{"type":"launch","missiles":true}"#))
            .unwrap();
        ws.send(Message::binary(vec![1u8, 2, 3])).unwrap();
        ws.send(Message::text(
            r#"{"type":"input","seq":3,"linear":0.25,"angular":-0.5,"enable":true,"t":1.5}"#,
        ))
        .unwrap();
        ws.send(Message::text(r#"{"type":"painted","frame":7,"t":2.5}"#))
            .unwrap();
        assert_eq!(
            next_event(&rx),
            PageEvent::Input {
                page,
                input: OperatorInput {
                    seq: 3,
                    linear: 0.25,
                    angular: -0.5,
                    enable: true,
                    t: 1.5
                }
            }
        );
        assert_eq!(
            next_event(&rx),
            PageEvent::Painted {
                page,
                frame: 7,
                t: 2.5
            }
        );
        assert_eq!(server.ignored_messages(), 3);
        ws.close(None).unwrap();
        assert_eq!(next_event(&rx), PageEvent::Closed { page });
        assert_eq!(server.pages(), 0);
    }

    #[test]
    fn every_page_gets_every_text_and_the_newest_frame() {
        let (server, rx) = start();
        let mut a = connect(&server, None).expect("page a");
        let mut b = connect(&server, None).expect("page b");
        for _ in 0..2 {
            assert!(matches!(next_event(&rx), PageEvent::Connected { .. }));
        }
        assert_eq!(server.pages(), 2);
        server.publish_text(Arc::from(r#"{"type":"command","seq":1}"#));
        server.publish_frame(Arc::from(r#"{"frame":9}"#), Arc::from(&[9u8][..]));
        for ws in [&mut a, &mut b] {
            assert_eq!(read_text(ws)["type"], "hello");
            assert_eq!(read_text(ws)["seq"], 1);
            assert_eq!(read_text(ws)["frame"], 9);
            assert!(matches!(ws.read().expect("frame"), Message::Binary(b) if b[..] == [9]));
        }
    }

    #[test]
    fn a_late_page_starts_with_the_newest_frame() {
        let (server, _rx) = start();
        server.publish_frame(Arc::from(r#"{"frame":1}"#), Arc::from(&[1u8][..]));
        server.publish_frame(Arc::from(r#"{"frame":2}"#), Arc::from(&[2u8][..]));
        let mut ws = connect(&server, None).expect("connect");
        assert_eq!(read_text(&mut ws)["type"], "hello");
        assert_eq!(read_text(&mut ws)["frame"], 2);
        assert!(matches!(ws.read().expect("frame"), Message::Binary(b) if b[..] == [2]));
    }

    #[test]
    fn a_hostile_client_never_panics_the_server() {
        let (server, rx) = start();
        let addr = server.local_addr();
        // Garbage after a valid handshake: unmasked, reserved bits, a huge length, ...
        let garbage: [&[u8]; 4] = [
            &[0x81, 0x05, b'h', b'e', b'l', b'l', b'o'],
            &[0xF1, 0x80, 0, 0, 0, 0],
            &[
                0x82, 0xFF, 0x7F, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0, 0, 0, 0,
            ],
            &[0xFF; 64],
        ];
        for g in garbage {
            let mut s = TcpStream::connect(addr).expect("connect");
            s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
            s.write_all(
                b"GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
                  Sec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n",
            )
            .unwrap();
            let _ = s.write_all(g);
            assert!(matches!(next_event(&rx), PageEvent::Connected { .. }));
            assert!(matches!(next_event(&rx), PageEvent::Closed { .. }));
            let mut rest = Vec::new();
            let _ = s.read_to_end(&mut rest);
            assert!(rest.starts_with(b"HTTP/1.1 101 "));
        }
        // A handshake with no key, and one cut off.
        let r = http(
            &server,
            b"GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
              Sec-WebSocket-Version: 13\r\n\r\n",
        );
        assert!(r.starts_with("HTTP/1.1 400 "), "{r}");
        let mut ws = connect(&server, None).expect("still serving");
        assert_eq!(read_text(&mut ws)["type"], "hello");
    }

    #[test]
    fn a_page_that_does_not_read_is_closed_and_never_blocks_publishing() {
        let (server, rx) = start();
        let ws = connect(&server, None).expect("connect");
        assert!(matches!(next_event(&rx), PageEvent::Connected { .. }));
        // A frame larger than the socket's buffers stalls the writer (the page reads
        // nothing), then the text queue overflows: the page is closed. None of these calls
        // may block.
        let big: Arc<[u8]> = vec![0u8; 64 << 20].into();
        server.publish_frame(Arc::from("{}"), big);
        std::thread::sleep(Duration::from_millis(300));
        for _ in 0..=MAX_TEXT_QUEUE + 8 {
            server.publish_text(Arc::from(r#"{"type":"event"}"#));
        }
        // Sooner than the silent-page timeout, which would close it too.
        let closed = rx.recv_timeout(PAGE_SILENT / 2);
        assert!(
            matches!(closed, Ok(PageEvent::Closed { .. })),
            "the overflowing page was not closed: {closed:?}"
        );
        drop(ws);
    }

    #[test]
    fn dropping_the_server_closes_its_pages() {
        let (server, rx) = start();
        let mut ws = connect(&server, None).expect("connect");
        assert_eq!(read_text(&mut ws)["type"], "hello");
        drop(server);
        loop {
            match ws.read() {
                Ok(Message::Close(_)) | Err(_) => break,
                Ok(_) => {}
            }
        }
        assert!(matches!(next_event(&rx), PageEvent::Connected { .. }));
        assert!(matches!(next_event(&rx), PageEvent::Closed { .. }));
    }

    #[test]
    fn origins_compare_host_and_port() {
        assert!(same_origin(None, None));
        assert!(same_origin(
            Some("http://127.0.0.1:8080"),
            Some("127.0.0.1:8080")
        ));
        assert!(same_origin(
            Some("http://LocalHost:8080"),
            Some("localhost:8080")
        ));
        assert!(!same_origin(
            Some("http://127.0.0.1:8081"),
            Some("127.0.0.1:8080")
        ));
        assert!(!same_origin(Some("http://127.0.0.1:8080"), None));
        assert!(!same_origin(Some("null"), Some("127.0.0.1:8080")));
        assert!(!same_origin(Some("http://"), Some("")));
    }

    #[test]
    fn only_an_address_may_name_the_station() {
        for ok in [
            "127.0.0.1:8080",
            "localhost:8080",
            "LOCALHOST",
            "10.0.0.7",
            "[::1]:8080",
        ] {
            assert!(host_is_an_address(ok), "{ok}");
        }
        for bad in [
            "evil.example:8080",
            "evil.example",
            "127.0.0.1.evil.example:80",
            "[nope]:1",
            "",
        ] {
            assert!(!host_is_an_address(bad), "{bad}");
        }
    }
}

/// The page in a real headless Chromium, against the server alone (synthetic frames).
#[cfg(test)]
mod in_chromium {
    use super::browser::{ARROW_UP, Browser, MOD_SHIFT, Page, SHIFT, SPACE};
    use super::tests::hello;
    use super::*;
    use serde_json::{Value, json};
    use std::net::Ipv4Addr;
    use std::time::{Instant, SystemTime, UNIX_EPOCH};
    use wavegate::plane::Plane;
    use wavegate::station::wire::{FrameLayers, encode_frame};
    use wavegate::teleop::FrameKind;

    const W: usize = 64;
    const H: usize = 48;
    const EDGE_X: usize = 20;

    fn unix_ms() -> f64 {
        SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64() * 1e3)
    }

    fn grey_at(x: usize, y: usize) -> u8 {
        ((x * 7 + y * 13) % 256) as u8
    }

    /// A frame message: a known pattern, an edge column, its distance ramp.
    fn frame_message(frame: u64, w: usize, h: usize, arrived: f64) -> Arc<[u8]> {
        let grey = Plane::from_fn(w, h, grey_at);
        let edges = Plane::from_fn(w, h, |x, _| if x == EDGE_X { 255 } else { 0 });
        let distance = Plane::from_fn(w, h, |x, _| (x.abs_diff(EDGE_X) * 25).min(255) as u8);
        let mut out = Vec::new();
        encode_frame(
            &FrameLayers {
                frame,
                kind: FrameKind::Real,
                arrived_unix_ms: arrived,
                grey: &grey,
                edges: Some(&edges),
                distance: Some(&distance),
            },
            &mut out,
        )
        .expect("a small frame");
        out.into()
    }

    /// A state message shaped like the station's (`StationFrame`).
    fn state_message(frame: u64, arrived: f64) -> Arc<str> {
        let footprint: Vec<Value> = (0..16)
            .map(|i| {
                let a = f64::from(i) / 16.0 * std::f64::consts::TAU;
                json!({"x": 32.0 + 6.0 * a.cos(), "y": 40.0 + 6.0 * a.sin()})
            })
            .collect();
        let state = json!({
            "type": "state", "schema_version": 1, "frame": frame, "time": frame as f64 / 30.0,
            "shown": "real", "concealed_lines": 0, "link": "up", "person": null,
            "frame_identity": null, "faces_found": 1,
            "face": {"x": 40, "y": 6, "width": 14, "height": 16, "score": 2.5},
            "force": {"fx": 0.4, "fy": -0.1, "magnitude": 0.41, "axes": "image"},
            "raw_force": {"fx": 0.4, "fy": -0.1, "magnitude": 0.41, "axes": "image"},
            "clearance": 6.0, "units": "px", "nearest": {"x": 20.0, "y": 40.0}, "ms": 3.0,
            "packets": {"received": 950, "late": 2, "dropped": 0, "lost": 50, "duplicates": 0,
                        "relocks": 0, "resyncs": 0},
            "frames": {"shown": frame, "real": frame, "concealed": 0, "predicted": 3,
                       "skipped": 0},
            "on_time": true, "added_latency_ms": 1.2, "arrived_unix_ms": arrived,
            "scan": {},
            "overlay": {"footprint": footprint, "centre": {"x": 32.0, "y": 40.0},
                        "nearest": {"x": 20.0, "y": 40.0},
                        "rays": [{"x": 20.0, "y": 40.0}, {"x": 32.0, "y": 10.0}],
                        "force_tip": {"x": 44.0, "y": 37.0}},
        });
        Arc::from(state.to_string())
    }

    /// The base canvas's pixels, RGBA.
    fn canvas(b: &mut Browser, page: &Page) -> Vec<u8> {
        let v = b.eval(
            page,
            "(() => { const c = document.getElementById('view'); \
             return Array.from(c.getContext('2d').getImageData(0, 0, c.width, c.height).data); })()",
        );
        v.as_array()
            .expect("an array of pixel values")
            .iter()
            .map(|x| x.as_u64().unwrap_or(999) as u8)
            .collect()
    }

    /// Pixels of the vector overlay canvas that are not transparent.
    fn vector_pixels(b: &mut Browser, page: &Page) -> u64 {
        b.eval(
            page,
            "(() => { const c = document.getElementById('vectors'); \
             const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; \
             let n = 0; for (let i = 3; i < d.length; i += 4) if (d[i]) n++; return n; })()",
        )
        .as_u64()
        .expect("a count")
    }

    const ALL_OFF: &str = "wavegate.setOverlays({edges: false, distance: false, nearest: false, \
                           rays: false, force: false, footprint: false, face: false})";

    /// The next input event, skipping paint reports.
    fn next_input(rx: &Receiver<PageEvent>) -> (OperatorInput, f64) {
        loop {
            match rx.recv_timeout(Duration::from_secs(10)) {
                Ok(PageEvent::Input { input, .. }) => return (input, unix_ms()),
                Ok(PageEvent::Painted { .. }) => {}
                Ok(e) => panic!("expected an input, got {e:?}"),
                Err(_) => panic!("no input from the page in 10 s"),
            }
        }
    }

    fn percentile(sorted: &[f64], p: f64) -> f64 {
        if sorted.is_empty() {
            return f64::NAN;
        }
        sorted[((sorted.len() - 1) as f64 * p).round() as usize]
    }

    fn start_page(b: &mut Browser, hello: Hello) -> (PageServer, Receiver<PageEvent>, Page) {
        let (server, rx) = PageServer::spawn(SocketAddr::from((Ipv4Addr::LOCALHOST, 0)), hello)
            .expect("a free port");
        let page = b.new_page();
        b.navigate(&page, &format!("http://{}/", server.local_addr()));
        match rx.recv_timeout(Duration::from_secs(30)) {
            Ok(PageEvent::Connected { .. }) => {}
            other => panic!(
                "the page did not connect: {other:?}; console: {:?}",
                b.console()
            ),
        }
        b.wait_for(&page, "window.wavegate && wavegate.hello !== null");
        (server, rx, page)
    }

    #[test]
    fn the_page_shows_the_frame_drives_on_shift_and_stops_when_closed() {
        let mut b = Browser::launch();
        let (server, rx, page) = start_page(&mut b, hello());
        let port = server.local_addr().port();

        server.publish_frame(
            state_message(1, unix_ms()),
            frame_message(1, W, H, unix_ms()),
        );
        b.wait_for(&page, "wavegate.lastFrame === 1");
        // (The page also sends its initial input, enable false, on connecting.)
        loop {
            match rx.recv_timeout(Duration::from_secs(10)) {
                Ok(PageEvent::Painted { frame: 1, .. }) => break,
                Ok(PageEvent::Input { input, .. }) => assert!(!input.enable, "{input:?}"),
                other => panic!("expected the page to report painting frame 1: {other:?}"),
            }
        }

        // Overlays off: the canvas is the frame, exactly (every pixel).
        b.eval(&page, ALL_OFF);
        let px = canvas(&mut b, &page);
        assert_eq!(px.len(), W * H * 4, "the canvas has the frame's size");
        for y in 0..H {
            for x in 0..W {
                let g = grey_at(x, y);
                let at = (y * W + x) * 4;
                assert_eq!(&px[at..at + 4], &[g, g, g, 255], "pixel ({x}, {y})");
            }
        }
        assert_eq!(vector_pixels(&mut b, &page), 0, "no vector overlay drawn");

        // The edge layer paints its column red and nothing else.
        b.eval(&page, "wavegate.setOverlays({edges: true})");
        let px = canvas(&mut b, &page);
        for y in 0..H {
            for x in 0..W {
                let at = (y * W + x) * 4;
                let g = grey_at(x, y);
                let want = if x == EDGE_X {
                    [255, 0, 0, 255]
                } else {
                    [g, g, g, 255]
                };
                assert_eq!(px[at..at + 4], want, "edges overlay at ({x}, {y})");
            }
        }
        // The distance field tints what lies within d0, and only that.
        b.eval(
            &page,
            "wavegate.setOverlays({edges: false, distance: true})",
        );
        let px = canvas(&mut b, &page);
        let tinted = (0..W * H)
            .filter(|i| {
                let (x, y) = (i % W, i / W);
                let g = grey_at(x, y);
                px[i * 4..i * 4 + 3] != [g, g, g]
            })
            .count();
        let within = (0..W).filter(|x| x.abs_diff(EDGE_X) * 25 < 255).count() * H;
        assert!(
            tinted > within / 2 && tinted <= within,
            "{tinted} tinted, {within} near"
        );
        b.eval(
            &page,
            "wavegate.setOverlays({distance: false, force: true, face: true})",
        );
        assert!(
            vector_pixels(&mut b, &page) > 50,
            "the force and face overlays drawn"
        );
        assert_eq!(
            b.eval(&page, "document.getElementById('badge').textContent"),
            "REAL"
        );

        // Shift held and the up arrow: driving forward; the key → event time is measured.
        b.key(&page, "keyDown", SHIFT, MOD_SHIFT);
        let (input, _) = loop {
            let i = next_input(&rx);
            if i.0.enable {
                break i;
            }
        };
        assert_eq!(input.linear, 0.0, "{input:?}");
        let mut key_to_event = Vec::new();
        let mut page_to_event = Vec::new();
        for _ in 0..20 {
            let sent = unix_ms();
            b.key(&page, "keyDown", ARROW_UP, MOD_SHIFT);
            let (input, got) = loop {
                let (i, got) = next_input(&rx);
                if i.linear > 0.0 {
                    break (i, got);
                }
            };
            assert!(input.enable, "{input:?}");
            assert_eq!(input.linear, 0.5, "forward at max_linear");
            key_to_event.push(got - sent);
            page_to_event.push(got - input.t);
            b.key(&page, "keyUp", ARROW_UP, MOD_SHIFT);
            while next_input(&rx).0.linear != 0.0 {}
        }
        // Space stops at once, Shift still held; the heartbeat does not re-enable.
        b.key(&page, "keyDown", SPACE, MOD_SHIFT);
        let (input, _) = next_input(&rx);
        assert!(!input.enable, "space: {input:?}");
        b.key(&page, "keyUp", SPACE, MOD_SHIFT);
        b.key(&page, "keyUp", SHIFT, 0);
        b.key(&page, "keyDown", SHIFT, MOD_SHIFT);
        while !next_input(&rx).0.enable {}
        // Leaving the page (blur) releases the controls.
        b.eval(&page, "window.dispatchEvent(new Event('blur'))");
        while next_input(&rx).0.enable {}
        b.key(&page, "keyUp", SHIFT, 0);
        b.key(&page, "keyDown", SHIFT, MOD_SHIFT);
        while !next_input(&rx).0.enable {}

        // Releasing Shift: enable false.
        b.key(&page, "keyDown", ARROW_UP, MOD_SHIFT);
        while next_input(&rx).0.linear <= 0.0 {}
        b.key(&page, "keyUp", SHIFT, 0);
        let (input, _) = loop {
            let i = next_input(&rx);
            if !i.0.enable {
                break i;
            }
        };
        assert_eq!((input.linear, input.angular), (0.0, 0.0), "{input:?}");
        b.key(&page, "keyUp", ARROW_UP, 0);

        // Every request stayed on the station's address.
        let urls = b.request_urls();
        for want in ["/", "/station.js", "/station.css"] {
            let url = format!("http://127.0.0.1:{port}{want}");
            assert!(urls.contains(&url), "{url} not requested: {urls:?}");
        }
        assert!(
            urls.contains(&format!("ws://127.0.0.1:{port}/ws")),
            "{urls:?}"
        );
        for url in &urls {
            let here = url.starts_with(&format!("http://127.0.0.1:{port}/"))
                || url.starts_with(&format!("ws://127.0.0.1:{port}/"))
                || url.starts_with("data:")
                || url == "about:blank";
            assert!(here, "a request left the station: {url}");
        }

        // Closing the page: Closed.
        b.close(&page);
        loop {
            match rx.recv_timeout(Duration::from_secs(10)) {
                Ok(PageEvent::Closed { .. }) => break,
                Ok(_) => {}
                Err(_) => panic!("no Closed event after the page closed"),
            }
        }
        key_to_event.sort_by(f64::total_cmp);
        page_to_event.sort_by(f64::total_cmp);
        eprintln!(
            "key press (DevTools dispatch) -> PageEvent::Input: median {:.2} ms, max {:.2} ms; \
             page's read time -> PageEvent::Input: median {:.2} ms, max {:.2} ms ({} presses)",
            percentile(&key_to_event, 0.5),
            percentile(&key_to_event, 1.0),
            percentile(&page_to_event, 0.5),
            percentile(&page_to_event, 1.0),
            key_to_event.len()
        );
    }

    #[test]
    fn a_page_of_another_origin_cannot_open_the_socket() {
        let mut b = Browser::launch();
        let (station, station_rx) =
            PageServer::spawn(SocketAddr::from((Ipv4Addr::LOCALHOST, 0)), hello())
                .expect("a free port");
        // Another site the operator has open: here another server on another port.
        let (_other, _other_rx, page) = start_page(&mut b, hello());
        let script = format!(
            "new Promise((done) => {{ const s = new WebSocket('ws://{}/ws'); \
             s.onopen = () => done('open'); s.onerror = () => done('refused'); }})",
            station.local_addr()
        );
        assert_eq!(b.eval(&page, &script), "refused");
        assert!(
            station_rx.try_recv().is_err(),
            "the station saw a page connect"
        );
        assert_eq!(station.pages(), 0);
    }

    #[test]
    fn a_replay_page_sends_nothing() {
        let mut b = Browser::launch();
        let mut h = hello();
        (h.mode, h.commands) = ("replay".into(), false);
        let (_server, rx, page) = start_page(&mut b, h);
        b.key(&page, "keyDown", SHIFT, MOD_SHIFT);
        b.key(&page, "keyDown", ARROW_UP, MOD_SHIFT);
        // The key handlers have run when dispatchKeyEvent answers; they would have sent.
        assert_eq!(b.eval(&page, "wavegate.inputsSent"), 0);
        assert_eq!(
            b.eval(&page, "document.getElementById('mode').textContent"),
            "REPLAY"
        );
        assert!(
            !rx.try_iter().any(|e| matches!(e, PageEvent::Input { .. })),
            "a replay page sent an input"
        );
    }

    #[test]
    fn a_gamepad_drives_with_rb_held_and_rumbles_with_the_force() {
        let mut b = Browser::launch();
        let (server, rx, page) = start_page(&mut b, hello());
        // A stand-in gamepad: stick pushed fully forward and half left, RB (5) held.
        b.eval(
            &page,
            "window.rumbles = []; const pad = { connected: true, axes: [-0.5, -1, 0, 0], \
             buttons: Array.from({length: 16}, (_, i) => ({pressed: i === 5, value: 0})), \
             vibrationActuator: { playEffect: (kind, p) => { \
               window.rumbles.push([kind, p.strongMagnitude]); return Promise.resolve('ok'); } } }; \
             navigator.getGamepads = () => [pad]; window.pad = pad; true",
        );
        let (input, _) = loop {
            let i = next_input(&rx);
            if i.0.enable {
                break i;
            }
        };
        assert_eq!((input.linear, input.angular), (0.5, 0.5), "{input:?}");
        server.publish_frame(
            state_message(1, unix_ms()),
            frame_message(1, W, H, unix_ms()),
        );
        let rumble = b.wait_for(&page, "window.rumbles.length && window.rumbles[0]");
        assert_eq!(rumble[0], "dual-rumble");
        assert!(
            (rumble[1].as_f64().unwrap_or(0.0) - 0.41).abs() < 1e-6,
            "{rumble}"
        );
        // RB released: stop.
        b.eval(&page, "window.pad.buttons[5].pressed = false");
        while next_input(&rx).0.enable {}
    }

    /// Measures (does not assert) the paint latency: the frame's arrival time in its header
    /// to the page's `painted` time, over 300 CIF frames at 30 fps.
    #[test]
    fn paint_latency_is_measured_over_300_cif_frames() {
        let mut b = Browser::launch();
        let mut h = hello();
        (h.width, h.height) = (352, 288);
        let (server, rx, page) = start_page(&mut b, h);
        let start = Instant::now();
        let mut arrived = Vec::new();
        for n in 0..300u64 {
            let due = Duration::from_secs_f64(n as f64 / 30.0);
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                std::thread::sleep(wait);
            }
            let t = unix_ms();
            arrived.push(t);
            server.publish_frame(state_message(n, t), frame_message(n, 352, 288, t));
        }
        std::thread::sleep(Duration::from_millis(300));
        let mut latency = Vec::new();
        while let Ok(e) = rx.try_recv() {
            if let PageEvent::Painted { frame, t, .. } = e
                && let Some(a) = arrived.get(frame as usize)
            {
                latency.push(t - a);
            }
        }
        let painted = b.eval(&page, "wavegate.framesPainted");
        assert!(
            !latency.is_empty(),
            "no paint reported; console {:?}",
            b.console()
        );
        latency.sort_by(f64::total_cmp);
        eprintln!(
            "paint latency (publish -> painted in Chromium, CIF, 3 layers): median {:.2} ms, \
             p99 {:.2} ms, max {:.2} ms; frames painted {painted} / 300",
            percentile(&latency, 0.5),
            percentile(&latency, 0.99),
            percentile(&latency, 1.0),
        );
    }
}
