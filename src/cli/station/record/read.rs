//! Reading a recording back: the summary, the station's hello, and the messages in
//! log-time order, chunk by chunk from the file (a recording of any length reads in little
//! memory); a file cut short or corrupt is refused with one line.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;
use serde::Deserialize;

use wavegate::plane::Plane;
use wavegate::station::wire::Hello;

use super::Topic;

/// The largest record a reader accepts (a chunk is ~1 MiB; a CIF frame's message 135 kB): a
/// corrupt length field is refused instead of allocated.
const RECORD_LIMIT: usize = 256 << 20;

/// A recording opened for reading: its summary (channels, counts, time span) and the
/// station's hello. Messages are read from the file chunk by chunk, in log-time order, so a
/// recording of any length plays in little memory.
pub struct Recording {
    path: PathBuf,
    file: File,
    summary: mcap::Summary,
    hello: Option<Hello>,
}

impl std::fmt::Debug for Recording {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recording")
            .field("path", &self.path)
            .finish_non_exhaustive()
    }
}

/// One message read back.
#[derive(Clone, Copy, Debug)]
pub struct Recorded<'a> {
    /// Its channel.
    pub topic: Topic,
    /// Its log time, ns since the Unix epoch.
    pub log_time: u64,
    /// Its JSON.
    pub data: &'a [u8],
}

/// Whether to go on reading.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    /// Read the next message.
    Continue,
    /// Stop here.
    Stop,
}

impl Recording {
    /// Opens `path` and reads its summary. A file cut short (no footer: the station was
    /// killed before it finished), a corrupt one, or one without a `/wavegate/state` channel
    /// is refused, with a line saying which.
    pub fn open(path: &Path) -> Result<Recording> {
        let shown = path.display();
        let mut file =
            File::open(path).with_context(|| format!("cannot open the recording {shown}"))?;
        let size = file
            .metadata()
            .with_context(|| format!("cannot read the recording {shown}"))?
            .len();
        let mut magic = [0u8; 8];
        let head = file.read_exact(&mut magic);
        if head.is_err() || magic != mcap::MAGIC {
            bail!(
                "{shown} is not an MCAP file (expected a recording of `wavegate station --record`)"
            );
        }
        let summary = read_summary(&mut file, size).map_err(|e| {
            anyhow!(
                "{shown}: not a complete MCAP recording ({e}); expected a file that \
                 `wavegate station --record` finished (one cut short has no summary)"
            )
        })?;
        let Some(summary) = summary else {
            bail!(
                "{shown}: the MCAP file has no summary section (it was cut short or written \
                 without one); expected a recording of `wavegate station --record`"
            );
        };
        if !summary
            .channels
            .values()
            .any(|c| c.topic == Topic::State.name())
        {
            bail!(
                "{shown}: no {} channel; expected a recording of `wavegate station --record`",
                Topic::State.name()
            );
        }
        let mut recording = Recording {
            path: path.to_path_buf(),
            file,
            summary,
            hello: None,
        };
        recording.hello = recording.read_hello()?;
        Ok(recording)
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The station's hello from the `wavegate` metadata, when the file has it.
    pub fn hello(&self) -> Option<&Hello> {
        self.hello.as_ref()
    }

    /// Messages on `topic`, from the summary's statistics (0 when the file has none).
    pub fn count(&self, topic: Topic) -> u64 {
        let Some(stats) = &self.summary.stats else {
            return 0;
        };
        self.summary
            .channels
            .values()
            .filter(|c| c.topic == topic.name())
            .map(|c| {
                stats
                    .channel_message_counts
                    .get(&c.id)
                    .copied()
                    .unwrap_or(0)
            })
            .sum()
    }

    /// The schema name and encoding of `topic`'s channel, and its message encoding, when
    /// the file has that channel.
    #[cfg(test)]
    pub fn channel(&self, topic: Topic) -> Option<ChannelInfo> {
        let c = self
            .summary
            .channels
            .values()
            .find(|c| c.topic == topic.name())?;
        Some(ChannelInfo {
            message_encoding: c.message_encoding.clone(),
            schema_name: c.schema.as_ref().map(|s| s.name.clone()),
            schema_encoding: c.schema.as_ref().map(|s| s.encoding.clone()),
        })
    }

    /// Calls `f` with each message on `topics`, in log-time order (file order for equal
    /// times), until it says stop. A corrupt chunk ends the reading with an error naming the
    /// file.
    pub fn read(
        &mut self,
        topics: &[Topic],
        mut f: impl FnMut(Recorded<'_>) -> Result<Flow>,
    ) -> Result<()> {
        use mcap::sans_io::indexed_reader::{
            IndexedReadEvent, IndexedReader, IndexedReaderOptions,
        };
        let shown = self.path.display().to_string();
        let corrupt = |e: &dyn std::fmt::Display| anyhow!("{shown}: corrupt recording ({e})");
        let options = IndexedReaderOptions::new()
            .include_topics(topics.iter().map(|t| t.name()))
            .with_record_length_limit(RECORD_LIMIT);
        let mut reader =
            IndexedReader::new_with_options(&self.summary, options).map_err(|e| corrupt(&e))?;
        let size = self
            .file
            .metadata()
            .with_context(|| format!("cannot read the recording {shown}"))?
            .len();
        let mut buffer = Vec::new();
        while let Some(event) = reader.next_event() {
            match event.map_err(|e| corrupt(&e))? {
                IndexedReadEvent::ReadChunkRequest { offset, length } => {
                    if offset.saturating_add(length as u64) > size {
                        return Err(corrupt(&"a chunk runs past the end of the file"));
                    }
                    self.file
                        .seek(SeekFrom::Start(offset))
                        .and_then(|_| {
                            buffer.resize(length, 0);
                            self.file.read_exact(&mut buffer)
                        })
                        .with_context(|| format!("cannot read the recording {shown}"))?;
                    reader
                        .insert_chunk_record_data(offset, &buffer)
                        .map_err(|e| corrupt(&e))?;
                }
                IndexedReadEvent::Message { header, data } => {
                    let Some(topic) = self
                        .summary
                        .channels
                        .get(&header.channel_id)
                        .and_then(|c| Topic::from_name(&c.topic))
                    else {
                        continue;
                    };
                    let message = Recorded {
                        topic,
                        log_time: header.log_time,
                        data,
                    };
                    if f(message)? == Flow::Stop {
                        return Ok(());
                    }
                }
            }
        }
        Ok(())
    }

    fn read_hello(&mut self) -> Result<Option<Hello>> {
        let shown = self.path.display().to_string();
        let Some(index) = self
            .summary
            .metadata_indexes
            .iter()
            .find(|m| m.name == "wavegate")
            .cloned()
        else {
            return Ok(None);
        };
        let length = usize::try_from(index.length)
            .ok()
            .filter(|&l| l <= RECORD_LIMIT && l > 9)
            .ok_or_else(|| anyhow!("{shown}: corrupt recording (a metadata record's length)"))?;
        let mut record = vec![0u8; length];
        self.file
            .seek(SeekFrom::Start(index.offset))
            .and_then(|_| self.file.read_exact(&mut record))
            .with_context(|| format!("cannot read the recording {shown}"))?;
        // A record: opcode, u64 length, body.
        let parsed = mcap::parse_record(record[0], &record[9..])
            .map_err(|e| anyhow!("{shown}: corrupt recording ({e})"))?;
        let mcap::records::Record::Metadata(metadata) = parsed else {
            bail!("{shown}: corrupt recording (the metadata index points at another record)");
        };
        let Some(text) = metadata.metadata.get("hello") else {
            return Ok(None);
        };
        let hello = serde_json::from_str(text)
            .map_err(|e| anyhow!("{shown}: corrupt recording (the station's hello: {e})"))?;
        Ok(Some(hello))
    }
}

/// A channel's encodings, as the file declares them.
#[cfg(test)]
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChannelInfo {
    /// `json` for ours.
    pub message_encoding: String,
    /// The schema's name (`foxglove.RawImage`, `wavegate.Force`, ...).
    pub schema_name: Option<String>,
    /// `jsonschema` for ours.
    pub schema_encoding: Option<String>,
}

/// Reads the summary section through the file, seeking (the whole file is never loaded).
fn read_summary(file: &mut File, size: u64) -> mcap::McapResult<Option<mcap::Summary>> {
    use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};
    let options = SummaryReaderOptions::default()
        .with_file_size(size)
        .with_record_length_limit(RECORD_LIMIT);
    let mut reader = SummaryReader::new_with_options(options);
    while let Some(event) = reader.next_event() {
        match event? {
            SummaryReadEvent::ReadRequest(need) => {
                let read = file.read(reader.insert(need))?;
                reader.notify_read(read);
            }
            SummaryReadEvent::SeekRequest(to) => {
                let pos = file.seek(to)?;
                reader.notify_seeked(pos);
            }
        }
    }
    Ok(reader.finish())
}

/// `foxglove.RawImage` read back (mono8 only: what the recorder writes).
#[derive(Deserialize)]
struct RawImageIn {
    width: usize,
    height: usize,
    encoding: String,
    step: usize,
    data: String,
}

/// The grey frame of one `/wavegate/image` message; an image that is not mono8, or whose
/// bytes disagree with its size, is an error.
pub fn decode_image(data: &[u8]) -> Result<Plane<u8>> {
    let image: RawImageIn = serde_json::from_slice(data)
        .map_err(|e| anyhow!("an image message is not foxglove.RawImage JSON ({e})"))?;
    if image.encoding != "mono8" || image.step != image.width {
        bail!(
            "an image is {} with {} bytes a row for {} pixels; expected mono8 with one byte a pixel",
            image.encoding,
            image.step,
            image.width
        );
    }
    let pixels = BASE64
        .decode(image.data.as_bytes())
        .map_err(|e| anyhow!("an image's data is not base64 ({e})"))?;
    Plane::from_vec(image.width, image.height, pixels).map_err(|e| {
        anyhow!(
            "an image's data does not fill {}x{} ({e})",
            image.width,
            image.height
        )
    })
}
