//! Foxglove's live WebSocket server (`wavegate station --foxglove ADDR`, cargo feature
//! `foxglove`): the recording's nine channels, with the same topics, schemas and JSON (see
//! [`super::record`]), live, so an operator who uses Foxglove sees what the page shows.
//!
//! Like the recorder, the server is fed on a thread of its own through a bounded queue: a
//! call copies its arguments and returns, a stalled client never reaches the station.
//! The `foxglove` crate runs its own tokio runtime for the sockets.

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::AtomicU64;
use std::sync::mpsc::Receiver;

use anyhow::{Context, Result, anyhow};
use foxglove::{ChannelBuilder, PartialMetadata, RawChannel, Schema, WebSocketServer};
use serde::Serialize;

use super::record::{Encoder, Feed, FeedLog, Item, Topic};

/// What the Foxglove server sent, when stopped.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct FoxgloveSummary {
    /// Messages logged to the channels (sent to each client subscribed to them).
    pub messages: u64,
    /// Calls dropped because the server's thread was behind.
    pub dropped: u64,
}

/// The live Foxglove server: `start` binds now; the calls mirror [`super::record::Recorder`].
pub struct FoxgloveServer {
    addr: SocketAddr,
    feed: Feed<u64>,
    handle: Option<foxglove::WebSocketServerHandle>,
    /// Held for the server's life: the server and the channels keep only weak references, and
    /// a client is advertised the channels through it.
    _context: Arc<foxglove::Context>,
}

impl std::fmt::Debug for FoxgloveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FoxgloveServer")
            .field("addr", &self.addr)
            .finish_non_exhaustive()
    }
}

impl FoxgloveServer {
    /// Binds `addr` now (a taken port is an error now) and advertises the channels.
    pub fn start(addr: SocketAddr) -> Result<FoxgloveServer> {
        // A context of its own: the channels belong to this server only (not the process-wide
        // default context, which a second server or a test would share).
        let context = foxglove::Context::new();
        let mut channels = Vec::with_capacity(Topic::ALL.len());
        for topic in Topic::ALL {
            let schema = serde_json::to_vec(&topic.schema())?;
            let channel = ChannelBuilder::new(topic.name())
                .context(&context)
                .message_encoding("json")
                .schema(Schema::new(topic.schema_name(), "jsonschema", schema))
                .build_raw()
                .map_err(|e| anyhow!("cannot make the Foxglove channel {}: {e}", topic.name()))?;
            channels.push(channel);
        }
        let handle = WebSocketServer::new()
            .name(format!("wavegate station {}", env!("CARGO_PKG_VERSION")))
            .context(&context)
            .bind(addr.ip().to_string(), addr.port())
            .start_blocking()
            .map_err(|e| anyhow!("cannot listen for Foxglove on {addr}: {e}"))?;
        let bound = SocketAddr::new(addr.ip(), handle.port());
        let feed = Feed::spawn("foxglove", move |items, dropped| {
            Ok(feed_channels(&channels, items, dropped))
        })
        .context("the Foxglove server")?;
        Ok(FoxgloveServer {
            addr: bound,
            feed,
            handle: Some(handle),
            _context: context,
        })
    }

    /// The address bound (with the port the system chose for port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Sends what is queued and stops the server (its clients are closed).
    pub fn stop(mut self) -> Result<FoxgloveSummary> {
        self.close()
    }

    fn close(&mut self) -> Result<FoxgloveSummary> {
        let result = self.feed.close().context("the Foxglove server");
        if let Some(handle) = self.handle.take() {
            handle.stop().wait_blocking();
        }
        let (messages, dropped) = result?;
        Ok(FoxgloveSummary { messages, dropped })
    }
}

/// The calls, as the recorder's ([`super::SessionLog`]): the same items, to the channels.
impl FeedLog for FoxgloveServer {
    fn queue(&self, item: Item) {
        self.feed.send(item);
    }
}

impl Drop for FoxgloveServer {
    fn drop(&mut self) {
        if self.feed.is_open() || self.handle.is_some() {
            let _ = self.close();
        }
    }
}

/// The server thread: encodes each item as the recording does and logs it to its channel.
fn feed_channels(channels: &[Arc<RawChannel>], items: Receiver<Item>, _: &AtomicU64) -> u64 {
    let mut encoder = Encoder::default();
    let mut messages = 0u64;
    for item in items {
        // Logging cannot fail (a slow client drops messages in the SDK), nor can the JSON.
        let _ = encoder.encode(&item, &mut |topic, log_time, data| {
            channels[topic.index()].log_with_meta(
                data,
                PartialMetadata {
                    log_time: Some(log_time),
                },
            );
            messages += 1;
            Ok(())
        });
    }
    messages
}

#[cfg(test)]
mod tests {
    use std::net::{Ipv4Addr, TcpStream};
    use std::time::{Duration, UNIX_EPOCH};

    use serde_json::{Value, json};
    use tungstenite::client::IntoClientRequest;
    use tungstenite::{Message, WebSocket};

    use super::super::SessionLog;
    use super::super::record::decode_image;
    use super::super::record::tests::{grey, state};
    use super::*;
    use wavegate::station::command::{CommandDatagram, CommandReason, OperatorInput};
    use wavegate::station::wire::PersonEvent;

    type Client = WebSocket<TcpStream>;

    fn connect(addr: SocketAddr) -> Client {
        let mut req = format!("ws://{addr}/")
            .into_client_request()
            .expect("a request");
        req.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            "foxglove.sdk.v1".parse().expect("a header"),
        );
        let stream = TcpStream::connect(addr).expect("connect");
        stream
            .set_read_timeout(Some(Duration::from_millis(200)))
            .expect("a timeout");
        let (ws, response) = tungstenite::client(req, stream)
            .map_err(|e| format!("{e}"))
            .expect("a WebSocket");
        assert_eq!(
            response
                .headers()
                .get("Sec-WebSocket-Protocol")
                .and_then(|v| v.to_str().ok()),
            Some("foxglove.sdk.v1")
        );
        ws
    }

    /// The next message; `None` when none came within the read timeout (200 ms).
    fn next(ws: &mut Client) -> Option<Message> {
        match ws.read() {
            Ok(m) => Some(m),
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                None
            }
            Err(e) => panic!("the Foxglove connection failed: {e}"),
        }
    }

    /// The next text message, waiting at most 100 read timeouts (20 s).
    fn text(ws: &mut Client) -> Value {
        for _ in 0..100 {
            if let Some(Message::Text(t)) = next(ws) {
                return serde_json::from_str(t.as_str()).expect("JSON");
            }
        }
        panic!("no text message from the Foxglove server in 20 s");
    }

    #[test]
    fn a_plain_websocket_client_subscribes_and_gets_every_channel() {
        let server = FoxgloveServer::start(SocketAddr::from((Ipv4Addr::LOCALHOST, 0)))
            .expect("a free port on 127.0.0.1");
        let mut ws = connect(server.local_addr());
        // serverInfo, then the channels (one advertise or several).
        let mut advertised = std::collections::BTreeMap::new();
        while advertised.len() < Topic::ALL.len() {
            let m = text(&mut ws);
            if m["op"] == "advertise" {
                for c in m["channels"].as_array().expect("channels") {
                    let topic = c["topic"].as_str().expect("topic").to_string();
                    assert_eq!(c["encoding"], "json");
                    assert_eq!(c["schemaEncoding"], "jsonschema");
                    let schema: Value =
                        serde_json::from_str(c["schema"].as_str().expect("schema text"))
                            .expect("schema JSON");
                    assert_eq!(schema["title"], c["schemaName"]);
                    advertised.insert(
                        topic,
                        (c["id"].as_u64().expect("id"), c["schemaName"].clone()),
                    );
                }
            }
        }
        for topic in Topic::ALL {
            assert_eq!(advertised[topic.name()].1, topic.schema_name());
        }
        let subscriptions: Vec<Value> = Topic::ALL
            .iter()
            .enumerate()
            .map(|(k, t)| json!({"id": k, "channelId": advertised[t.name()].0}))
            .collect();
        ws.send(Message::text(
            json!({"op": "subscribe", "subscriptions": subscriptions}).to_string(),
        ))
        .expect("subscribe");
        // Subscribing is asynchronous on the server: log until every channel got a message.
        let at = UNIX_EPOCH + Duration::from_secs(1_700_000_000);
        let mut got = vec![None::<Value>; Topic::ALL.len()];
        let mut n = 0u64;
        // A read that waits 200 ms ends a round (before the server has taken the
        // subscription, nothing comes).
        while got.iter().any(Option::is_none) {
            assert!(n < 1000, "after {n} rounds, channels still silent: {got:?}");
            server.frame(at, &grey(n, 32, 16), &state(n));
            server.command(
                at,
                &CommandDatagram {
                    schema_version: 1,
                    seq: n,
                    time: 0.0,
                    linear: 0.0,
                    angular: 0.0,
                    stop: true,
                    reason: CommandReason::Released,
                    assist: 1.0,
                    operator_seq: None,
                },
            );
            server.input(
                at,
                &OperatorInput {
                    seq: n,
                    linear: 0.0,
                    angular: 0.0,
                    enable: false,
                    t: 0.0,
                },
            );
            server.event(
                at,
                &PersonEvent {
                    frame: n,
                    time: 0.0,
                    what: "nobody".into(),
                    staff_id: None,
                    name: None,
                    score: None,
                },
            );
            n += 1;
            while let Some(m) = next(&mut ws) {
                if let Message::Binary(b) = m
                    && b.first() == Some(&1)
                    && b.len() >= 13
                {
                    let sub = u32::from_le_bytes(b[1..5].try_into().expect("4 bytes"));
                    let log_time = u64::from_le_bytes(b[5..13].try_into().expect("8 bytes"));
                    assert_eq!(log_time, 1_700_000_000_000_000_000);
                    let v: Value = serde_json::from_slice(&b[13..]).expect("JSON payload");
                    if Topic::ALL[sub as usize] == Topic::Image {
                        let back = decode_image(&b[13..]).expect("mono8");
                        assert!((0..n).any(|k| back == grey(k, 32, 16)));
                    }
                    got[sub as usize] = Some(v);
                }
            }
        }
        let scan = got[1].as_ref().expect("a scan");
        assert_eq!(scan["ranges"][1], Value::Null);
        let summary = server.stop().expect("stop");
        assert!(summary.messages >= 9 * n.min(1));
    }
}
