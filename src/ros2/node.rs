//! A ROS 2 node on DDS (RustDDS through `ros2-client`): a domain, publishers and
//! subscriptions of the [`super::msg`] types, with the two QoS profiles ROS uses for them.
//!
//! DDS discovery multicasts on every interface the participant uses; `localhost_only`
//! keeps it (and the data) on 127.0.0.1, as `ROS_LOCALHOST_ONLY=1` does for `rclcpp`.

use std::marker::PhantomData;
use std::net::{IpAddr, Ipv4Addr};
use std::time::Duration;

use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::error::ReadError;
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{Context, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile};

use super::msg::RosMessage;

/// Why the node or one of its endpoints could not be made, or a message not sent.
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    /// A node or topic name ROS does not allow.
    #[error("{what} {name:?}: {reason}")]
    Name {
        /// `node name` or `topic`.
        what: &'static str,
        /// The name given.
        name: String,
        /// What ROS's naming rules say.
        reason: String,
    },
    /// The domain participant, topic, publisher or subscription could not be created.
    #[error("ROS 2 {what}: {reason}")]
    Create {
        /// What was being created.
        what: String,
        /// What DDS said.
        reason: String,
    },
    /// A message could not be written.
    #[error("ROS 2 publish on {topic}: {reason}")]
    Publish {
        /// The topic.
        topic: String,
        /// What DDS said.
        reason: String,
    },
}

/// Where the node lives on the DDS network.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NodeSettings {
    /// The node's name (`wavegate_hri`), in the root namespace.
    pub name: String,
    /// The DDS domain (`ROS_DOMAIN_ID`), 0 to 232.
    pub domain_id: u16,
    /// Use only the loopback interface for discovery and data.
    pub localhost_only: bool,
}

/// The two QoS profiles a topic gets, as ROS's own presets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Qos {
    /// `rclcpp::SensorDataQoS`: best effort, keep last 5, volatile: a late camera frame or
    /// scan is worth less than the next one.
    SensorData,
    /// ROS's default: reliable, keep last 10, volatile: a person event or a command is not
    /// to be lost.
    Reliable,
}

impl Qos {
    fn profile(self) -> QosProfile {
        match self {
            Qos::SensorData => QosProfile::subscription_default()
                .reliability_best_effort()
                .durability(Durability::Volatile)
                .history(History::KeepLast { depth: 5 }),
            Qos::Reliable => QosProfile::publisher_default()
                .reliability_reliable(WhenFull::DEFAULT)
                .durability(Durability::Volatile)
                .history(History::KeepLast { depth: 10 }),
        }
    }

    /// `sensor-data` or `reliable`, as the ready line names it.
    pub fn name(self) -> &'static str {
        match self {
            Qos::SensorData => "sensor-data",
            Qos::Reliable => "reliable",
        }
    }
}

/// One ROS 2 node and the DDS participant under it (dropped together).
pub struct RosNode {
    node: Node,
}

impl std::fmt::Debug for RosNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RosNode")
            .field("name", &self.node.fully_qualified_name())
            .field("domain_id", &self.node.domain_id())
            .finish()
    }
}

fn create(what: impl Into<String>) -> impl FnOnce(String) -> Ros2Error {
    let what = what.into();
    move |reason| Ros2Error::Create { what, reason }
}

impl RosNode {
    /// Joins the domain and creates the node (no parameter services, no `/rosout`: the
    /// node publishes its own topics and nothing else).
    pub fn new(settings: &NodeSettings) -> Result<RosNode, Ros2Error> {
        let name = NodeName::new("/", &settings.name).map_err(|e| Ros2Error::Name {
            what: "node name",
            name: settings.name.clone(),
            reason: format!("{e:?}"),
        })?;
        let mut participant = DomainParticipantBuilder::new(settings.domain_id);
        if settings.localhost_only {
            participant = participant.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
        }
        let participant = participant
            .build()
            .map_err(|e| create(format!("domain {}", settings.domain_id))(e.to_string()))?;
        let context = Context::from_domain_participant(participant)
            .map_err(|e| create("context")(format!("{e:?}")))?;
        let options = NodeOptions::new()
            .enable_rosout(false)
            .start_parameter_services(false);
        let node = context
            .new_node(name, options)
            .map_err(|e| create(format!("node {}", settings.name))(format!("{e:?}")))?;
        Ok(RosNode { node })
    }

    /// The node's full name, `/wavegate_hri`.
    pub fn name(&self) -> String {
        self.node.fully_qualified_name()
    }

    /// The DDS domain joined.
    pub fn domain_id(&self) -> u16 {
        self.node.domain_id()
    }

    fn topic<T: RosMessage>(
        &mut self,
        topic: &str,
        qos: Qos,
    ) -> Result<ros2_client::dds::rustdds::Topic, Ros2Error> {
        let name = topic_name(topic)?;
        self.node
            .create_topic(
                &name,
                MessageTypeName::new(T::PACKAGE, T::NAME),
                &qos.profile(),
            )
            .map_err(|e| create(format!("topic {topic}"))(format!("{e:?}")))
    }

    /// A publisher of `T` on `topic` (`/wavegate/scan`; a name without the leading slash
    /// is taken from the root namespace too).
    pub fn publisher<T: RosMessage>(
        &mut self,
        topic: &str,
        qos: Qos,
    ) -> Result<Publisher<T>, Ros2Error> {
        let t = self.topic::<T>(topic, qos)?;
        let inner = self
            .node
            .create_publisher::<T>(&t, Some(qos.profile()))
            .map_err(|e| create(format!("publisher on {topic}"))(format!("{e:?}")))?;
        Ok(Publisher {
            inner,
            topic: absolute(topic),
        })
    }

    /// A subscription to `T` on `topic`.
    pub fn subscription<T: RosMessage + 'static>(
        &mut self,
        topic: &str,
        qos: Qos,
    ) -> Result<Subscription<T>, Ros2Error> {
        let t = self.topic::<T>(topic, qos)?;
        let mut inner = self
            .node
            .create_subscription::<T>(&t, Some(qos.profile()))
            .map_err(|e| create(format!("subscription to {topic}"))(format!("{e:?}")))?;
        let poll = Poll::new().map_err(|e| create("poll")(e.to_string()))?;
        poll.registry()
            .register(&mut inner, Token(0), Interest::READABLE)
            .map_err(|e| create("poll")(e.to_string()))?;
        Ok(Subscription {
            inner,
            poll,
            events: Events::with_capacity(4),
            topic: absolute(topic),
            _message: PhantomData,
        })
    }
}

impl Drop for RosNode {
    /// Lingers [`LINGER`] before leaving the domain: the last message on a reliable topic
    /// (a stop on `cmd_vel`, the last force) is resent until acknowledged only while its
    /// writer exists, and `ros2-client` has no call that waits for the acknowledgements.
    fn drop(&mut self) {
        std::thread::sleep(LINGER);
    }
}

/// How long a node stays after its last message (see [`RosNode`]'s `Drop`): a reliable
/// writer resends an unacknowledged sample after its heartbeat period; 200 ms lost the
/// last force in 1 of 8 test runs.
pub const LINGER: Duration = Duration::from_millis(500);

fn absolute(topic: &str) -> String {
    if topic.starts_with('/') {
        topic.to_string()
    } else {
        format!("/{topic}")
    }
}

fn topic_name(topic: &str) -> Result<Name, Ros2Error> {
    Name::parse(&absolute(topic)).map_err(|e| Ros2Error::Name {
        what: "topic",
        name: topic.to_string(),
        reason: format!("{e:?}"),
    })
}

/// Sends `T` on one topic.
pub struct Publisher<T: RosMessage> {
    inner: ros2_client::Publisher<T>,
    topic: String,
}

impl<T: RosMessage> std::fmt::Debug for Publisher<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Publisher({} {})", T::NAME, self.topic)
    }
}

impl<T: RosMessage> Publisher<T> {
    /// Writes one message (a reliable topic waits up to 100 ms when its window is full,
    /// then fails).
    pub fn publish(&self, message: T) -> Result<(), Ros2Error> {
        self.inner.publish(message).map_err(|e| Ros2Error::Publish {
            topic: self.topic.clone(),
            reason: e.to_string(),
        })
    }

    /// The topic's absolute name.
    pub fn topic(&self) -> &str {
        &self.topic
    }
}

/// What [`Subscription::next`] found.
#[derive(Debug)]
pub enum Received<T> {
    /// A message.
    Message(T),
    /// A sample that did not decode as `T` (its reason), counted by the caller.
    Malformed(String),
    /// Nothing within the wait.
    TimedOut,
}

/// What [`Subscription::drain`] found.
#[derive(Debug)]
pub struct Drained<T> {
    /// The messages, oldest first.
    pub messages: Vec<T>,
    /// Why each sample that did not decode was refused.
    pub malformed: Vec<String>,
}

/// Receives `T` from one topic.
pub struct Subscription<T> {
    inner: ros2_client::Subscription<T>,
    poll: Poll,
    events: Events,
    topic: String,
    _message: PhantomData<T>,
}

impl<T> std::fmt::Debug for Subscription<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Subscription({})", self.topic)
    }
}

impl<T: RosMessage + 'static> Subscription<T> {
    /// The next message, waiting at most `wait` for one.
    pub fn next(&mut self, wait: Duration) -> Received<T> {
        let deadline = std::time::Instant::now() + wait;
        loop {
            match self.inner.take() {
                Ok(Some((message, _info))) => return Received::Message(message),
                Ok(None) => {}
                Err(ReadError::Deserialization { reason }) => return Received::Malformed(reason),
                Err(other) => return Received::Malformed(other.to_string()),
            }
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                return Received::TimedOut;
            }
            // Edge-triggered: a wake-up means "take again"; a spurious one costs a loop.
            if self.poll.poll(&mut self.events, Some(left)).is_err() {
                std::thread::sleep(left.min(Duration::from_millis(5)));
            }
        }
    }

    /// The newest message, waiting at most `wait` for one, and how many older ones it
    /// passed over: a loop slower than its camera answers the latest frame rather than
    /// falling further behind (as the RTP receiver hands over its newest frame).
    pub fn newest(&mut self, wait: Duration) -> (Received<T>, u64) {
        let mut got = self.next(wait);
        let mut skipped = 0;
        while let Received::Message(_) = got {
            match self.next(Duration::ZERO) {
                Received::TimedOut => break,
                newer => {
                    skipped += 1;
                    got = newer;
                }
            }
        }
        (got, skipped)
    }

    /// Everything that has arrived, oldest first, waiting at most `wait` for the first
    /// sample, and the samples that did not decode: a loop slower than its camera can check
    /// them all and answer only the newest.
    pub fn drain(&mut self, wait: Duration) -> Drained<T> {
        let mut drained = Drained {
            messages: Vec::new(),
            malformed: Vec::new(),
        };
        let mut wait = wait;
        loop {
            match self.next(wait) {
                Received::Message(m) => drained.messages.push(m),
                Received::Malformed(reason) => drained.malformed.push(reason),
                Received::TimedOut => return drained,
            }
            wait = Duration::ZERO;
        }
    }

    /// The topic's absolute name.
    pub fn topic(&self) -> &str {
        &self.topic
    }
}
