//! The stored forms of a [`SubspaceModel`]: a versioned little-endian binary layout with a
//! SHA-256 trailer, and a serde representation validated on deserialisation.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::{Channel, Fallback, Projection, SubspaceModel, Whitening};
use crate::error::{Error, Result};

const MAGIC: &[u8; 8] = b"wgsubsp\0";
/// Version 2 added the channels (a u64 count after the dimensions, then per channel u64
/// input length, u64 output length, f32 weight); version 1 (one channel) is still read.
const VERSION: u32 = 2;
/// magic, version, 4 flag bytes, two u64 dimensions.
const HEADER: usize = 8 + 4 + 4 + 8 + 8;
/// Bytes of one channel record in version 2.
const CHANNEL_BYTES: usize = 8 + 8 + 4;
/// Most channels accepted.
const MAX_CHANNELS: usize = 64;
const TRAILER: usize = 32;
/// Largest number of stored `f32` values accepted (256 MiB of matrix).
const MAX_VALUES: usize = 1 << 26;

fn corrupt(reason: impl Into<String>) -> Error {
    Error::Corrupt {
        path: PathBuf::from("<subspace model>"),
        reason: reason.into(),
    }
}

/// The fields of a model, as serde sees them.
#[derive(Serialize, Deserialize)]
pub(super) struct ModelRepr {
    version: u32,
    projection: Projection,
    fallback: Option<Fallback>,
    whitening: Whitening,
    input_dim: usize,
    output_dim: usize,
    mean: Vec<f32>,
    matrix: Vec<f32>,
    channels: Vec<Channel>,
}

impl From<SubspaceModel> for ModelRepr {
    fn from(m: SubspaceModel) -> Self {
        ModelRepr {
            version: VERSION,
            projection: m.projection,
            fallback: m.fallback,
            whitening: m.whitening,
            input_dim: m.input_dim,
            output_dim: m.output_dim,
            mean: m.mean,
            matrix: m.matrix,
            channels: m.channels,
        }
    }
}

impl TryFrom<ModelRepr> for SubspaceModel {
    type Error = Error;
    fn try_from(r: ModelRepr) -> Result<Self> {
        if r.version != VERSION {
            return Err(corrupt(format!(
                "unsupported subspace model version {} (expected {VERSION})",
                r.version
            )));
        }
        let m = SubspaceModel {
            projection: r.projection,
            fallback: r.fallback,
            whitening: r.whitening,
            input_dim: r.input_dim,
            output_dim: r.output_dim,
            mean: r.mean,
            matrix: r.matrix,
            channels: r.channels,
        };
        validate(&m)?;
        Ok(m)
    }
}

fn validate(m: &SubspaceModel) -> Result<()> {
    if m.input_dim == 0 || m.output_dim == 0 {
        return Err(corrupt(format!(
            "subspace model has an empty dimension ({} × {})",
            m.input_dim, m.output_dim
        )));
    }
    if m.channels.is_empty() || m.channels.len() > MAX_CHANNELS {
        return Err(corrupt(format!(
            "subspace model has {} channels, expected 1 to {MAX_CHANNELS}",
            m.channels.len()
        )));
    }
    let ins: usize = m.channels.iter().map(|c| c.input_len).sum();
    let outs: usize = m.channels.iter().map(|c| c.output_len).sum();
    if ins != m.input_dim
        || outs != m.output_dim
        || m.channels.iter().any(|c| {
            c.input_len == 0 || c.output_len == 0 || !(c.weight.is_finite() && c.weight > 0.0)
        })
    {
        return Err(corrupt(format!(
            "subspace model channels do not add up to {} × {} or have an empty side or a weight that is not > 0",
            m.input_dim, m.output_dim
        )));
    }
    let values = matrix_values(&m.channels).ok_or_else(|| {
        corrupt(format!(
            "subspace model of {} × {} is over the limit of {MAX_VALUES} values",
            m.input_dim, m.output_dim
        ))
    })?;
    if m.mean.len() != m.input_dim || m.matrix.len() != values {
        return Err(corrupt(format!(
            "subspace model sizes disagree: mean {} (expected {}), matrix {} (expected {values})",
            m.mean.len(),
            m.input_dim,
            m.matrix.len()
        )));
    }
    if m.mean.iter().chain(&m.matrix).any(|v| !v.is_finite()) {
        return Err(corrupt("subspace model holds non-finite values"));
    }
    if m.fallback.is_some() && m.projection != Projection::Pca {
        return Err(corrupt("subspace model says lda fell back but stores lda"));
    }
    Ok(())
}

pub(super) fn encode(m: &SubspaceModel) -> Vec<u8> {
    let mut b = Vec::with_capacity(HEADER + 4 * (m.mean.len() + m.matrix.len()) + TRAILER);
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    b.push(match m.projection {
        Projection::Pca => 0,
        Projection::PcaLda => 1,
    });
    b.push(match m.fallback {
        None => 0,
        Some(Fallback::SingleClass) => 1,
        Some(Fallback::NoWithinClassSamples) => 2,
    });
    b.push(match m.whitening {
        Whitening::None => 0,
        Whitening::Whiten => 1,
    });
    b.push(0);
    b.extend_from_slice(&(m.input_dim as u64).to_le_bytes());
    b.extend_from_slice(&(m.output_dim as u64).to_le_bytes());
    b.extend_from_slice(&(m.channels.len() as u64).to_le_bytes());
    for c in &m.channels {
        b.extend_from_slice(&(c.input_len as u64).to_le_bytes());
        b.extend_from_slice(&(c.output_len as u64).to_le_bytes());
        b.extend_from_slice(&c.weight.to_le_bytes());
    }
    for v in m.mean.iter().chain(&m.matrix) {
        b.extend_from_slice(&v.to_le_bytes());
    }
    let digest = Sha256::digest(&b);
    b.extend_from_slice(&digest);
    b
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(a)
}

pub(super) fn decode(b: &[u8]) -> Result<SubspaceModel> {
    if b.len() < HEADER + TRAILER {
        return Err(corrupt(format!(
            "subspace model is truncated: {} bytes, header and checksum need {}",
            b.len(),
            HEADER + TRAILER
        )));
    }
    if &b[..8] != MAGIC {
        return Err(corrupt("not a wavegate subspace model (bad magic bytes)"));
    }
    let (body, tag) = b.split_at(b.len() - TRAILER);
    if Sha256::digest(body).as_slice() != tag {
        return Err(corrupt("subspace model checksum mismatch (damaged bytes)"));
    }
    let version = u32::from_le_bytes([b[8], b[9], b[10], b[11]]);
    if version != VERSION && version != 1 {
        return Err(corrupt(format!(
            "unsupported subspace model version {version} (expected 1 or {VERSION})"
        )));
    }
    let projection = match b[12] {
        0 => Projection::Pca,
        1 => Projection::PcaLda,
        x => return Err(corrupt(format!("unknown projection code {x}"))),
    };
    let fallback = match b[13] {
        0 => None,
        1 => Some(Fallback::SingleClass),
        2 => Some(Fallback::NoWithinClassSamples),
        x => return Err(corrupt(format!("unknown fallback code {x}"))),
    };
    let whitening = match b[14] {
        0 => Whitening::None,
        1 => Whitening::Whiten,
        x => return Err(corrupt(format!("unknown whitening code {x}"))),
    };
    if b[15] != 0 {
        return Err(corrupt("reserved header byte is not zero"));
    }
    let input_dim = usize::try_from(u64_at(b, 16)).map_err(|_| corrupt("input dim too large"))?;
    let output_dim = usize::try_from(u64_at(b, 24)).map_err(|_| corrupt("output dim too large"))?;
    let mut at = HEADER;
    let channels = if version == 1 {
        vec![Channel {
            input_len: input_dim,
            output_len: output_dim,
            weight: 1.0,
        }]
    } else {
        if body.len() < at + 8 {
            return Err(corrupt(
                "subspace model is truncated before its channel count",
            ));
        }
        let count = usize::try_from(u64_at(b, at))
            .ok()
            .filter(|&c| (1..=MAX_CHANNELS).contains(&c))
            .ok_or_else(|| corrupt(format!("channel count is not 1 to {MAX_CHANNELS}")))?;
        at += 8;
        if body.len() < at + count * CHANNEL_BYTES {
            return Err(corrupt(
                "subspace model is truncated in its channel records",
            ));
        }
        let mut channels = Vec::with_capacity(count);
        for _ in 0..count {
            let len = |v: u64| usize::try_from(v).map_err(|_| corrupt("channel length too large"));
            channels.push(Channel {
                input_len: len(u64_at(b, at))?,
                output_len: len(u64_at(b, at + 8))?,
                weight: f32::from_le_bytes([b[at + 16], b[at + 17], b[at + 18], b[at + 19]]),
            });
            at += CHANNEL_BYTES;
        }
        channels
    };
    let matrix_values = matrix_values(&channels).ok_or_else(|| {
        corrupt(format!(
            "dimensions {input_dim} × {output_dim} are too large"
        ))
    })?;
    let values = matrix_values.checked_add(input_dim).ok_or_else(|| {
        corrupt(format!(
            "dimensions {input_dim} × {output_dim} are too large"
        ))
    })?;
    let data = &body[at..];
    if data.len() != values * 4 {
        return Err(corrupt(format!(
            "subspace model data is {} bytes, dimensions {input_dim} × {output_dim} need {}",
            data.len(),
            values * 4
        )));
    }
    let mut floats = data
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]));
    let mean: Vec<f32> = floats.by_ref().take(input_dim).collect();
    let matrix: Vec<f32> = floats.collect();
    let m = SubspaceModel {
        projection,
        fallback,
        whitening,
        input_dim,
        output_dim,
        mean,
        matrix,
        channels,
    };
    validate(&m)?;
    Ok(m)
}

/// Values of the channels' projection blocks together (`Σ input × output`), or `None` when
/// the sum overflows or is over [`MAX_VALUES`].
fn matrix_values(channels: &[Channel]) -> Option<usize> {
    channels
        .iter()
        .try_fold(0usize, |acc, c| {
            c.input_len
                .checked_mul(c.output_len)
                .and_then(|v| v.checked_add(acc))
        })
        .filter(|&v| v <= MAX_VALUES)
}
