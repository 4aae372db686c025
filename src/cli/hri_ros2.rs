//! `wavegate hri --ros2`: the HRI loop as a ROS 2 node. Each camera image is converted to
//! grey (or refused, in one line), stepped as `hri` steps a frame, and answered with a
//! scan, a force and a person message carrying the image's stamp.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use serde::Serialize;
use wavegate::hri::FrameInfo;
use wavegate::plane::Plane;
use wavegate::ros2::convert;
use wavegate::ros2::image::{check, grey_into};
use wavegate::ros2::msg::{Detection2DArray, Header, Image, LaserScan, WrenchStamped};
use wavegate::ros2::node::{NodeSettings, Publisher, Qos, RosNode};
use wavegate::teleop::FrameKind;

use super::hri::Run;
use super::out::{errln, outln};
use super::ros2::{HriTopics, NodePlace, Ros2Args, StampClock};

/// When the node stops (besides Ctrl-C and SIGTERM).
#[derive(Clone, Copy, Debug)]
pub(super) struct Until {
    /// After this many images stepped.
    pub count: Option<u64>,
    /// This long after the last image.
    pub idle: Option<Duration>,
    /// This long without a first image: an error.
    pub wait: Option<Duration>,
    /// The nominal frame rate, for images whose stamps do not move.
    pub fps: f32,
}

#[derive(Serialize)]
struct Endpoint<'a> {
    topic: &'a str,
    #[serde(rename = "type")]
    kind: String,
    qos: &'static str,
}

#[derive(Serialize)]
struct Ready<'a> {
    message: &'static str,
    schema_version: u32,
    #[serde(flatten)]
    place: &'a NodePlace,
    subscribed: Vec<Endpoint<'a>>,
    publishing: Vec<Endpoint<'a>>,
}

#[derive(Serialize)]
struct Summary {
    message: &'static str,
    schema_version: u32,
    node: String,
    /// Images received (stepped, skipped or refused).
    images: u64,
    /// Images stepped and answered.
    stepped: u64,
    /// Images passed over for a newer one while the loop was busy.
    skipped: u64,
    /// Refused images by kind (`encoding`, `step`, `data-length`, `too-large`, `empty`,
    /// `size-change`).
    refused: BTreeMap<&'static str, u64>,
    /// Samples that did not decode as a `sensor_msgs/Image`.
    malformed: u64,
    /// Messages published, by topic.
    published: BTreeMap<String, u64>,
    publish_errors: u64,
    stopped_by: &'static str,
}

/// The node and its publishers. The node comes first: fields drop in order, and the
/// node's drop lingers for the reliable topics while the publishers still exist.
struct Outputs {
    node: RosNode,
    frame_id: String,
    scan: Publisher<LaserScan>,
    force: Publisher<WrenchStamped>,
    person: Publisher<Detection2DArray>,
    annotated: Option<Publisher<Image>>,
    published: BTreeMap<String, u64>,
    errors: u64,
}

impl Outputs {
    fn sent<T: wavegate::ros2::msg::RosMessage>(
        published: &mut BTreeMap<String, u64>,
        errors: &mut u64,
        publisher: &Publisher<T>,
        message: T,
    ) {
        match publisher.publish(message) {
            Ok(()) => *published.entry(publisher.topic().to_string()).or_default() += 1,
            Err(e) => {
                *errors += 1;
                if *errors <= 10 {
                    errln!("wavegate hri: {e}");
                }
            }
        }
    }
}

/// Runs the node until `until` or a signal; `run` steps the frames as `hri` does.
pub(super) fn run_node(
    ros: &Ros2Args,
    topics: &HriTopics,
    run: &mut Run,
    until: Until,
    json: bool,
) -> anyhow::Result<()> {
    let place = ros.place("wavegate_hri")?;
    let mut node = RosNode::new(&NodeSettings {
        name: place.name.clone(),
        domain_id: place.domain_id,
        localhost_only: place.localhost_only,
    })?;
    let mut images = node.subscription::<Image>(&topics.image_topic, Qos::SensorData)?;
    let sensor = topics.scan_qos();
    let scan = node.publisher(&topics.scan_topic, sensor)?;
    let force = node.publisher(&ros.force_topic, Qos::Reliable)?;
    let person = node.publisher(&topics.person_topic, Qos::Reliable)?;
    let annotated = match &topics.annotated_topic {
        Some(t) => Some(node.publisher(t, sensor)?),
        None => None,
    };
    let mut out = Outputs {
        node,
        frame_id: ros.frame_id.clone(),
        scan,
        force,
        person,
        annotated,
        published: BTreeMap::new(),
        errors: 0,
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed))
            .context("cannot catch Ctrl-C and SIGTERM")?;
    }
    let endpoint = |topic, kind: &str, qos: Qos| Endpoint {
        topic,
        kind: kind.to_string(),
        qos: qos.name(),
    };
    let ready = Ready {
        message: "ready",
        schema_version: wavegate::SCHEMA_VERSION,
        place: &place,
        subscribed: vec![endpoint(
            images.topic(),
            "sensor_msgs/Image",
            Qos::SensorData,
        )],
        publishing: [
            Some(endpoint(out.scan.topic(), "sensor_msgs/LaserScan", sensor)),
            Some(endpoint(
                out.force.topic(),
                "geometry_msgs/WrenchStamped",
                Qos::Reliable,
            )),
            Some(endpoint(
                out.person.topic(),
                "vision_msgs/Detection2DArray",
                Qos::Reliable,
            )),
            out.annotated
                .as_ref()
                .map(|p| endpoint(p.topic(), "sensor_msgs/Image", sensor)),
        ]
        .into_iter()
        .flatten()
        .collect(),
    };
    if json {
        outln!("{}", serde_json::to_string(&ready)?);
    } else {
        errln!(
            "wavegate hri: ROS 2 node {} on domain {}{}, reading {}",
            out.node.name(),
            place.domain_id,
            if place.localhost_only {
                " (loopback only)"
            } else {
                ""
            },
            images.topic()
        );
    }

    let mut clock = StampClock::new(until.fps);
    let mut grey = Plane::new(0, 0);
    let mut size: Option<(usize, usize)> = None;
    let (mut received, mut stepped, mut malformed, mut skipped) = (0u64, 0u64, 0u64, 0u64);
    let mut refused: BTreeMap<&'static str, u64> = BTreeMap::new();
    let started = Instant::now();
    let mut last_image: Option<Instant> = None;
    let stopped_by = loop {
        if stop.load(Ordering::Relaxed) {
            break "signal";
        }
        if until.count.is_some_and(|n| stepped >= n) {
            break "count";
        }
        let drained = images.drain(Duration::from_millis(100));
        for reason in &drained.malformed {
            errln!(
                "wavegate hri: a sample on {} did not decode: {reason}",
                images.topic()
            );
        }
        malformed += drained.malformed.len() as u64;
        if drained.messages.is_empty() {
            let now = Instant::now();
            match last_image {
                Some(at) if until.idle.is_some_and(|d| now - at >= d) => break "idle",
                None if until.wait.is_some_and(|d| now - started >= d) => break "wait",
                _ => continue,
            }
        }
        last_image = Some(Instant::now());
        // Every image is checked (a refusal is reported however busy the loop is); only the
        // newest good one is answered, the older good ones are skipped.
        let mut newest = None;
        for image in drained.messages {
            received += 1;
            let fits = check(&image)
                .map_err(|r| (r.kind(), r.to_string()))
                .and_then(|()| match size {
                    Some((w, h)) if (w as u32, h as u32) != (image.width, image.height) => Err((
                        "size-change",
                        format!(
                            "a {}x{} image after {w}x{h} ones: expected one size a stream",
                            image.width, image.height
                        ),
                    )),
                    _ => Ok(()),
                });
            match fits {
                Ok(()) => skipped += u64::from(newest.replace(image).is_some()),
                Err((kind, why)) => {
                    *refused.entry(kind).or_default() += 1;
                    errln!(
                        "wavegate hri: image {} on {} refused: {why}",
                        received - 1,
                        images.topic()
                    );
                }
            }
        }
        let Some(image) = newest else { continue };
        if let Err(r) = grey_into(&image, &mut grey) {
            bail!("internal: an image that passed its check was refused: {r}");
        }
        size = Some(grey.dims());
        let info = FrameInfo {
            index: stepped,
            kind: FrameKind::Real,
            time: clock.time(image.header.stamp.to_duration()),
        };
        let frame = run.step(&grey, info)?;
        stepped += 1;
        publish(&mut out, run, &image.header, &frame, &grey, until.fps);
        if !run.print(&frame)? {
            break "stdout-closed";
        }
    };
    if stopped_by == "wait" {
        bail!(
            "no image came on {} within {} ms",
            images.topic(),
            until.wait.unwrap_or_default().as_millis()
        );
    }
    let summary = Summary {
        message: "summary",
        schema_version: wavegate::SCHEMA_VERSION,
        node: place.name.clone(),
        images: received,
        stepped,
        skipped,
        refused,
        malformed,
        published: out.published,
        publish_errors: out.errors,
        stopped_by,
    };
    if json {
        outln!("{}", serde_json::to_string(&summary)?);
    } else {
        errln!(
            "wavegate hri: {} images, {} answered, {} skipped, {} refused, {} malformed; stopped by {}",
            summary.images,
            summary.stepped,
            summary.skipped,
            summary.refused.values().sum::<u64>(),
            summary.malformed,
            summary.stopped_by
        );
    }
    Ok(())
}

/// The answers to one image, stamped as it was.
fn publish(
    out: &mut Outputs,
    run: &Run,
    image: &Header,
    frame: &wavegate::hri::HriFrame,
    grey: &Plane<u8>,
    fps: f32,
) {
    let base = Header {
        stamp: image.stamp,
        frame_id: out.frame_id.clone(),
    };
    let (published, errors) = (&mut out.published, &mut out.errors);
    if let Some(scan) = run.scan() {
        let scan = convert::laser_scan(scan, base.clone(), 1.0 / fps);
        Outputs::sent(published, errors, &out.scan, scan);
    }
    Outputs::sent(
        published,
        errors,
        &out.force,
        convert::wrench(&frame.force, base),
    );
    Outputs::sent(
        published,
        errors,
        &out.person,
        convert::person(frame, image.clone()),
    );
    if let Some(annotated) = &out.annotated
        && let Some(rgb) = run.annotated(grey, frame)
    {
        let (w, h) = rgb.dimensions();
        let message = Image {
            header: image.clone(),
            height: h,
            width: w,
            encoding: "rgb8".into(),
            is_bigendian: 0,
            step: w * 3,
            data: rgb.into_raw(),
        };
        Outputs::sent(published, errors, annotated, message);
    }
}
