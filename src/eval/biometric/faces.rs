//! Face recognition protocols on real datasets (AT&T, Yale, one folder per person):
//! which images enrol and which probe, scoring every probe against every enrolled person,
//! and the figures (rank-1, EER, FNMR at FMR, identification rate at FPIR, failures to
//! acquire, fit and probe times).
//!
//! The flow: [`scan`] lists the images of a dataset; a describer turns each image into a
//! description (a feature vector for the subspace matcher, a line edge map for the lines
//! matcher; `None` = failure to acquire); [`evaluate`] runs a [`Protocol`] over the
//! descriptions and returns a [`FaceReport`].

use std::collections::BTreeMap;
use std::fmt;
use std::num::NonZero;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Instant;

use serde::Serialize;

use super::{KnownProbe, OperatingPoint, det_curve, eer, fnmr_at_fmr, identification_rate_at_fpir};
use crate::error::{Error, Result};
use crate::matcher::{MatcherIndex, StaffId, Template};
use crate::plane::Plane;
use crate::subspace::{SubspaceModel, SubspaceOptions};

/// How a dataset folder is organised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// AT&T / ORL: `sN/M.pgm`, pre-cropped faces.
    Att,
    /// Yale: `subjectNN.condition[.ext]`, whole frames.
    Yale,
    /// One folder per person, images sorted by file name.
    Dirs,
}

impl FromStr for Layout {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "att" => Ok(Layout::Att),
            "yale" => Ok(Layout::Yale),
            "dirs" => Ok(Layout::Dirs),
            _ => Err(Error::Parameter {
                name: "layout",
                value: s.into(),
                expected: "att, yale or dirs",
            }),
        }
    }
}

/// An evaluation protocol (issue 3, item 6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Protocol {
    /// AT&T: images 1-5 of every subject enrol, 6-10 probe; rank-1, verification over all
    /// (probe, enrolled subject) pairs: EER, FNMR at FMR 1e-2 and 1e-3.
    Att55,
    /// AT&T open set: s1-s20 enrol with images 1-5; probes are images 6-10 of s1-s20 and
    /// every image of s21-s40 (unknown); identification rate at FPIR 1%.
    AttOpen,
    /// Leave-one-out over all images: each image probes a gallery of all the others
    /// (the model refitted without it); rank-1 and failures to acquire.
    Loo,
    /// The first K images of each person enrol, the rest probe; rank-1 and EER.
    Split(NonZero<usize>),
}

impl FromStr for Protocol {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        let bad = || Error::Parameter {
            name: "protocol",
            value: s.into(),
            expected: "att-5-5, att-open, loo or split:K with K >= 1",
        };
        match s {
            "att-5-5" => Ok(Protocol::Att55),
            "att-open" => Ok(Protocol::AttOpen),
            "loo" => Ok(Protocol::Loo),
            _ => {
                let k = s.strip_prefix("split:").ok_or_else(bad)?;
                let k: usize = k.parse().map_err(|_| bad())?;
                NonZero::new(k).map(Protocol::Split).ok_or_else(bad)
            }
        }
    }
}

impl fmt::Display for Protocol {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Protocol::Att55 => write!(f, "att-5-5"),
            Protocol::AttOpen => write!(f, "att-open"),
            Protocol::Loo => write!(f, "loo"),
            Protocol::Split(k) => write!(f, "split:{k}"),
        }
    }
}

/// One image of a dataset.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FaceImage {
    /// The person (folder name, or `subjectNN` for Yale).
    pub subject: String,
    /// The image's number for AT&T (`M` of `M.pgm`); otherwise its 1-based position in
    /// the person's sorted list.
    pub number: usize,
    /// The file.
    pub path: PathBuf,
}

fn read_dir_sorted(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        out.push(entry.path());
    }
    out.sort();
    Ok(out)
}

fn is_image(p: &Path) -> bool {
    p.is_file() && crate::imageio::has_image_extension(p)
}

/// Number in a name like `s12` / `subject03` after `prefix`, if that is all it is.
fn numbered(name: &str, prefix: &str) -> Option<usize> {
    let digits = name.strip_prefix(prefix)?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// Lists the images of a dataset, sorted by subject (numerically for AT&T and Yale) and
/// then by image. Files that do not fit the layout are skipped; no image at all is an
/// error.
pub fn scan(dir: &Path, layout: Layout) -> Result<Vec<FaceImage>> {
    let mut images = Vec::new();
    match layout {
        Layout::Att => {
            let mut subjects = Vec::new();
            for p in read_dir_sorted(dir)? {
                let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
                if let (Some(n), true) = (numbered(name, "s"), p.is_dir()) {
                    subjects.push((n, name.to_string(), p.clone()));
                }
            }
            subjects.sort();
            for (_, subject, sub) in subjects {
                let mut files = Vec::new();
                for p in read_dir_sorted(&sub)? {
                    let stem = p.file_stem().and_then(|n| n.to_str()).unwrap_or("");
                    if let (Some(m), true) = (numbered(stem, ""), is_image(&p)) {
                        files.push((m, p.clone()));
                    }
                }
                files.sort();
                for (number, path) in files {
                    images.push(FaceImage {
                        subject: subject.clone(),
                        number,
                        path,
                    });
                }
            }
        }
        Layout::Yale => {
            let mut found: BTreeMap<(usize, String), Vec<PathBuf>> = BTreeMap::new();
            for p in read_dir_sorted(dir)? {
                if !p.is_file() {
                    continue;
                }
                let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
                let Some((subject, rest)) = name.split_once('.') else {
                    continue;
                };
                if rest.is_empty() || rest.ends_with(".md") || rest == "txt" {
                    continue;
                }
                if let Some(n) = numbered(subject, "subject") {
                    found
                        .entry((n, subject.to_string()))
                        .or_default()
                        .push(p.clone());
                }
            }
            for ((_, subject), files) in found {
                for (i, path) in files.into_iter().enumerate() {
                    images.push(FaceImage {
                        subject: subject.clone(),
                        number: i + 1,
                        path,
                    });
                }
            }
        }
        Layout::Dirs => {
            for sub in read_dir_sorted(dir)? {
                if !sub.is_dir() {
                    continue;
                }
                let subject = sub
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                let files: Vec<PathBuf> = read_dir_sorted(&sub)?
                    .into_iter()
                    .filter(|p| is_image(p))
                    .collect();
                for (i, path) in files.into_iter().enumerate() {
                    images.push(FaceImage {
                        subject: subject.clone(),
                        number: i + 1,
                        path,
                    });
                }
            }
        }
    }
    if images.is_empty() {
        return Err(Error::Dataset {
            path: dir.to_path_buf(),
            reason: format!("no images found for the {layout:?} layout"),
        });
    }
    Ok(images)
}

/// A description of every image (same order as the images), `None` where no face was
/// acquired, with the time it took.
#[derive(Clone, Debug)]
pub struct Described<T> {
    /// One entry per image; `None` = failure to acquire.
    pub items: Vec<Option<T>>,
    /// Milliseconds spent describing each image (decoding excluded).
    pub ms: Vec<f64>,
    /// Extra descriptions of each image (mirrored or shifted copies) that join it in the
    /// model fit when it is enrolled (they are neither templates nor probes); may be
    /// shorter than `items` (missing = none).
    pub extra: Vec<Vec<T>>,
}

/// How probes are compared with the gallery.
pub enum Descriptions<'a, T> {
    /// Feature vectors: a [`SubspaceModel`] is fitted on the enrolment images, and probes
    /// are matched through a [`MatcherIndex`] of the projected templates.
    Subspace {
        /// The feature vectors.
        described: &'a Described<Vec<f32>>,
        /// How to fit the model.
        options: &'a SubspaceOptions,
    },
    /// Any description with a pairwise similarity (higher = more alike), for example the
    /// line edge map with the line-segment Hausdorff similarity.
    Pairwise {
        /// The descriptions.
        described: &'a Described<T>,
        /// Similarity of a probe (first) to an enrolled description (second).
        similarity: &'a (dyn Fn(&T, &T) -> f32 + Sync),
    },
}

/// Score given to a probe that was not acquired (below any real similarity).
const NO_SCORE: f32 = f32::MIN;

/// The scores of one split: per probe, the best score against each enrolled person.
struct SplitScores {
    /// Dataset subject index of each gallery column.
    gallery: Vec<usize>,
    /// (image index, scores per gallery column; `None` = probe not acquired).
    probes: Vec<(usize, Option<Vec<f32>>)>,
    fit_ms: Option<f64>,
    probe_ms: Vec<f64>,
}

fn score_split<T>(
    desc: &Descriptions<'_, T>,
    subject_of: &[usize],
    enrol: &[usize],
    probes: &[usize],
) -> Result<SplitScores> {
    match desc {
        Descriptions::Subspace { described, options } => {
            // The model is fitted on the enrolled images and their extra copies; the
            // templates are the enrolled images only (as a gallery stores them).
            let mut samples = Vec::new();
            let mut labels = Vec::new();
            let mut original = Vec::new();
            for &i in enrol {
                if let Some(v) = &described.items[i] {
                    samples.push(v.clone());
                    labels.push(subject_of[i]);
                    original.push(true);
                    for e in described.extra.get(i).into_iter().flatten() {
                        samples.push(e.clone());
                        labels.push(subject_of[i]);
                        original.push(false);
                    }
                }
            }
            let t0 = Instant::now();
            let model = SubspaceModel::fit(&samples, &labels, options)?;
            let fit_ms = t0.elapsed().as_secs_f64() * 1e3;
            let mut templates = Vec::with_capacity(samples.len());
            for ((s, &l), _) in samples
                .iter()
                .zip(&labels)
                .zip(&original)
                .filter(|(_, o)| **o)
            {
                templates.push(Template {
                    staff_id: staff_id(l)?,
                    vector: model.project(s)?,
                });
            }
            let index = MatcherIndex::build(templates)?;
            let gallery: Vec<usize> = index.staff().iter().map(subject_index).collect();
            let mut out = Vec::with_capacity(probes.len());
            let mut probe_ms = Vec::with_capacity(probes.len());
            let mut t = Vec::new();
            for &p in probes {
                let Some(v) = &described.items[p] else {
                    out.push((p, None));
                    probe_ms.push(described.ms[p]);
                    continue;
                };
                let t0 = Instant::now();
                model.project_into(v, &mut t)?;
                let top = index.try_identify(&t, 1)?;
                let ms = t0.elapsed().as_secs_f64() * 1e3;
                std::hint::black_box(top);
                probe_ms.push(described.ms[p] + ms);
                out.push((p, Some(index.scores_per_staff(&t)?)));
            }
            Ok(SplitScores {
                gallery,
                probes: out,
                fit_ms: Some(fit_ms),
                probe_ms,
            })
        }
        Descriptions::Pairwise {
            described,
            similarity,
        } => {
            let mut gallery: Vec<usize> = enrol
                .iter()
                .filter(|&&i| described.items[i].is_some())
                .map(|&i| subject_of[i])
                .collect();
            gallery.sort_unstable();
            gallery.dedup();
            let column: BTreeMap<usize, usize> =
                gallery.iter().enumerate().map(|(c, &s)| (s, c)).collect();
            let mut out = Vec::with_capacity(probes.len());
            let mut probe_ms = Vec::with_capacity(probes.len());
            for &p in probes {
                let Some(probe) = &described.items[p] else {
                    out.push((p, None));
                    probe_ms.push(described.ms[p]);
                    continue;
                };
                let t0 = Instant::now();
                let mut best = vec![NO_SCORE; gallery.len()];
                for &e in enrol {
                    if let Some(d) = &described.items[e] {
                        let c = column[&subject_of[e]];
                        best[c] = best[c].max(similarity(probe, d));
                    }
                }
                probe_ms.push(described.ms[p] + t0.elapsed().as_secs_f64() * 1e3);
                out.push((p, Some(best)));
            }
            Ok(SplitScores {
                gallery,
                probes: out,
                fit_ms: None,
                probe_ms,
            })
        }
    }
}

fn staff_id(subject: usize) -> Result<StaffId> {
    StaffId::new(format!("p{subject}"))
}

fn subject_index(id: &StaffId) -> usize {
    // ids are made by `staff_id` above, so the number always parses
    id.as_str()[1..].parse().unwrap_or(usize::MAX)
}

/// Rates at the two FMR targets of the report.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FnmrAtFmr {
    /// FNMR at FMR ≤ 1e-2.
    #[serde(rename = "0.01")]
    pub at_1e2: Option<f64>,
    /// FNMR at FMR ≤ 1e-3.
    #[serde(rename = "0.001")]
    pub at_1e3: Option<f64>,
}

/// The figures of one protocol run (the `--json` output of `wavegate eval faces`). Fields
/// the protocol does not define are `None` (JSON null). Rates are fractions in [0, 1].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FaceReport {
    /// The protocol name.
    pub protocol: String,
    /// Number of probe comparisons made (probes of all splits).
    pub probes: usize,
    /// Rank-1 identification rate (probes not acquired count as errors).
    pub rank1: Option<f64>,
    /// Equal error rate of verification over all (probe, enrolled person) pairs.
    pub eer: Option<f64>,
    /// FNMR at FMR = 1e-2 and 1e-3.
    pub fnmr_at_fmr: FnmrAtFmr,
    /// Open-set identification rate at FPIR = 1%.
    #[serde(rename = "ir_at_fpir_0.01")]
    pub ir_at_fpir_001: Option<f64>,
    /// Images where no face was acquired.
    pub failures_to_acquire: usize,
    /// Model fit time in milliseconds (mean over splits; `None` without a model).
    pub fit_ms: Option<f64>,
    /// Median time per probe in milliseconds: describing it (normalisation, features),
    /// projecting and searching; decoding excluded.
    pub probe_ms_median: Option<f64>,
    /// The DET curve of the verification (not in the JSON).
    #[serde(skip)]
    pub det: Vec<OperatingPoint>,
}

/// Progress of [`evaluate`]: `done` of `total` splits.
pub type ProgressFn<'a> = &'a mut dyn FnMut(usize, usize);

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// The protocol's enrolment / probe splits: (enrol image indices, probe image indices).
fn splits(
    protocol: Protocol,
    images: &[FaceImage],
    subject_of: &[usize],
) -> Result<Vec<(Vec<usize>, Vec<usize>)>> {
    let att_number = |i: usize| numbered(&images[i].subject, "s");
    let need_att = |what: &str| -> Result<()> {
        if images.iter().any(|im| numbered(&im.subject, "s").is_none()) {
            return Err(Error::Parameter {
                name: "protocol",
                value: what.to_string(),
                expected: "a dataset in the att layout (subjects s1..s40, images 1..10)",
            });
        }
        Ok(())
    };
    let all: Vec<usize> = (0..images.len()).collect();
    Ok(match protocol {
        Protocol::Att55 => {
            need_att("att-5-5")?;
            let (enrol, probe) = all.iter().partition(|&&i| images[i].number <= 5);
            vec![(enrol, probe)]
        }
        Protocol::AttOpen => {
            need_att("att-open")?;
            let known = |i: usize| att_number(i).is_some_and(|n| n <= 20);
            let enrol = all
                .iter()
                .copied()
                .filter(|&i| known(i) && images[i].number <= 5)
                .collect();
            let probe = all
                .iter()
                .copied()
                .filter(|&i| !known(i) || images[i].number > 5)
                .collect();
            vec![(enrol, probe)]
        }
        Protocol::Loo => all
            .iter()
            .map(|&p| (all.iter().copied().filter(|&i| i != p).collect(), vec![p]))
            .collect(),
        Protocol::Split(k) => {
            let mut seen: BTreeMap<usize, usize> = BTreeMap::new();
            let mut enrol = Vec::new();
            let mut probe = Vec::new();
            for &i in &all {
                let c = seen.entry(subject_of[i]).or_insert(0);
                *c += 1;
                if *c <= k.get() {
                    enrol.push(i);
                } else {
                    probe.push(i);
                }
            }
            vec![(enrol, probe)]
        }
    })
}

/// Runs `protocol` over described images and computes its figures.
pub fn evaluate<T>(
    protocol: Protocol,
    images: &[FaceImage],
    descriptions: &Descriptions<'_, T>,
    progress: ProgressFn<'_>,
) -> Result<FaceReport> {
    let (items_len, fta) = match descriptions {
        Descriptions::Subspace { described, .. } => (
            described.items.len(),
            described.items.iter().filter(|d| d.is_none()).count(),
        ),
        Descriptions::Pairwise { described, .. } => (
            described.items.len(),
            described.items.iter().filter(|d| d.is_none()).count(),
        ),
    };
    if items_len != images.len() {
        return Err(Error::Shape {
            what: "face descriptions",
            expected: format!("{} (one per image)", images.len()),
            got: items_len.to_string(),
        });
    }
    let mut names: Vec<&str> = images.iter().map(|i| i.subject.as_str()).collect();
    names.dedup();
    let index_of: BTreeMap<&str, usize> = names.iter().enumerate().map(|(i, &n)| (n, i)).collect();
    let subject_of: Vec<usize> = images
        .iter()
        .map(|i| index_of[i.subject.as_str()])
        .collect();

    let plan = splits(protocol, images, &subject_of)?;
    let total = plan.len();
    let mut genuine = Vec::new();
    let mut impostor = Vec::new();
    let mut known = Vec::new();
    let mut unknown = Vec::new();
    let mut probes = 0usize;
    let mut correct = 0usize;
    let mut fit_ms = Vec::new();
    let mut probe_ms = Vec::new();
    for (done, (enrol, probe)) in plan.iter().enumerate() {
        let s = score_split(descriptions, &subject_of, enrol, probe)?;
        fit_ms.extend(s.fit_ms);
        probe_ms.extend(s.probe_ms);
        for (p, scores) in &s.probes {
            probes += 1;
            let truth = subject_of[*p];
            let column = s.gallery.iter().position(|&g| g == truth);
            let Some(scores) = scores else {
                // not acquired: a rank-1 error, a genuine rejection, never a false match
                if column.is_some() {
                    genuine.push(NO_SCORE);
                    known.push(KnownProbe {
                        correct: false,
                        score: NO_SCORE,
                    });
                } else {
                    unknown.push(NO_SCORE);
                }
                impostor.extend(std::iter::repeat_n(
                    NO_SCORE,
                    s.gallery.len() - usize::from(column.is_some()),
                ));
                continue;
            };
            let best = scores
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0)))
                .map(|(c, &v)| (c, v));
            let hit = matches!((best, column), (Some((b, _)), Some(c)) if b == c);
            correct += usize::from(hit);
            let best_score = best.map_or(NO_SCORE, |b| b.1);
            match column {
                Some(_) => known.push(KnownProbe {
                    correct: hit,
                    score: best_score,
                }),
                None => unknown.push(best_score),
            }
            for (c, &v) in scores.iter().enumerate() {
                if Some(c) == column {
                    genuine.push(v);
                } else {
                    impostor.push(v);
                }
            }
        }
        progress(done + 1, total);
    }

    let rank1 = (probes > 0).then(|| correct as f64 / probes as f64);
    let verification = matches!(protocol, Protocol::Att55 | Protocol::Split(_));
    let eer_point = if verification {
        eer(&genuine, &impostor)
    } else {
        None
    };
    let (at_1e2, at_1e3) = if protocol == Protocol::Att55 {
        (
            fnmr_at_fmr(&genuine, &impostor, 1e-2).map(|p| p.fnmr),
            fnmr_at_fmr(&genuine, &impostor, 1e-3).map(|p| p.fnmr),
        )
    } else {
        (None, None)
    };
    let ir = if protocol == Protocol::AttOpen {
        identification_rate_at_fpir(&known, &unknown, 1e-2).map(|p| p.identification_rate)
    } else {
        None
    };
    Ok(FaceReport {
        protocol: protocol.to_string(),
        probes,
        rank1: if protocol == Protocol::AttOpen {
            None
        } else {
            rank1
        },
        eer: eer_point.map(|p| p.mean_error()),
        fnmr_at_fmr: FnmrAtFmr { at_1e2, at_1e3 },
        ir_at_fpir_001: ir,
        failures_to_acquire: fta,
        fit_ms: (!fit_ms.is_empty()).then(|| fit_ms.iter().sum::<f64>() / fit_ms.len() as f64),
        probe_ms_median: median(probe_ms),
        det: if verification {
            det_curve(&genuine, &impostor)
        } else {
            Vec::new()
        },
    })
}

/// Settings of the raw-pixel describer (the baseline without detection or alignment).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RawPixelOptions {
    /// Width the image is shrunk to (area average).
    pub width: usize,
    /// Height the image is shrunk to.
    pub height: usize,
}

/// Raw pixels: the whole image shrunk to `width × height` by area averaging, then
/// standardised to zero mean and unit variance (so global brightness and contrast drop
/// out). `None` for an image smaller than the target.
pub fn raw_pixels(image: &Plane<u8>, options: &RawPixelOptions) -> Option<Vec<f32>> {
    let (w, h) = image.dims();
    let (tw, th) = (options.width, options.height);
    if tw == 0 || th == 0 || w < tw || h < th {
        return None;
    }
    let mut out = Vec::with_capacity(tw * th);
    for ty in 0..th {
        let (y0, y1) = (ty * h / th, ((ty + 1) * h / th).max(ty * h / th + 1));
        for tx in 0..tw {
            let (x0, x1) = (tx * w / tw, ((tx + 1) * w / tw).max(tx * w / tw + 1));
            let mut sum = 0u32;
            for y in y0..y1 {
                sum += image.row(y)[x0..x1].iter().map(|&v| v as u32).sum::<u32>();
            }
            out.push(sum as f32 / ((y1 - y0) * (x1 - x0)) as f32);
        }
    }
    let n = out.len() as f32;
    let mean = out.iter().sum::<f32>() / n;
    let var = out.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / n;
    let sd = var.sqrt().max(1e-6);
    for v in &mut out {
        *v = (*v - mean) / sd;
    }
    Some(out)
}

/// Decodes and describes every image with `describe` (`Ok(None)` = failure to acquire),
/// timing each description (decoding excluded). `progress` gets (done, total).
pub fn describe_all<T>(
    images: &[FaceImage],
    limits: &crate::imageio::Limits,
    mut describe: impl FnMut(&Plane<u8>) -> Result<Option<T>>,
    progress: ProgressFn<'_>,
) -> Result<Described<T>> {
    let mut items = Vec::with_capacity(images.len());
    let mut ms = Vec::with_capacity(images.len());
    for (k, im) in images.iter().enumerate() {
        let plane = crate::imageio::read_grey(&im.path, limits)?;
        let t0 = Instant::now();
        items.push(describe(&plane)?);
        ms.push(t0.elapsed().as_secs_f64() * 1e3);
        progress(k + 1, images.len());
    }
    Ok(Described {
        items,
        ms,
        extra: Vec::new(),
    })
}

/// Like [`describe_all`] in two steps: `acquire` finds and normalises the face (`Ok(None)`
/// = failure to acquire), `describe` gives its description and `augment` its extra
/// enrolment copies ([`Described::extra`]). Only `acquire` and `describe` are timed (the
/// copies are made at enrolment, not per probe).
pub fn describe_all_augmented<N, T>(
    images: &[FaceImage],
    limits: &crate::imageio::Limits,
    mut acquire: impl FnMut(&Plane<u8>) -> Result<Option<N>>,
    describe: impl Fn(&N) -> T,
    augment: impl Fn(&N) -> Vec<T>,
    progress: ProgressFn<'_>,
) -> Result<Described<T>> {
    let mut items = Vec::with_capacity(images.len());
    let mut ms = Vec::with_capacity(images.len());
    let mut extra = Vec::with_capacity(images.len());
    for (k, im) in images.iter().enumerate() {
        let plane = crate::imageio::read_grey(&im.path, limits)?;
        let t0 = Instant::now();
        let acquired = acquire(&plane)?;
        let item = acquired.as_ref().map(&describe);
        ms.push(t0.elapsed().as_secs_f64() * 1e3);
        extra.push(acquired.as_ref().map(&augment).unwrap_or_default());
        items.push(item);
        progress(k + 1, images.len());
    }
    Ok(Described { items, ms, extra })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn protocol_names_round_trip() {
        for s in ["att-5-5", "att-open", "loo", "split:3"] {
            assert_eq!(s.parse::<Protocol>().unwrap().to_string(), s);
        }
        for s in ["", "split:0", "split:", "split:x", "att", "loo2"] {
            assert!(s.parse::<Protocol>().is_err(), "{s}");
        }
    }

    fn synthetic(subjects: usize, per: usize) -> (Vec<FaceImage>, Vec<usize>) {
        let mut images = Vec::new();
        let mut subj = Vec::new();
        for s in 0..subjects {
            for m in 1..=per {
                images.push(FaceImage {
                    subject: format!("s{}", s + 1),
                    number: m,
                    path: PathBuf::new(),
                });
                subj.push(s);
            }
        }
        (images, subj)
    }

    #[test]
    fn splits_follow_the_protocols() {
        let (images, subj) = synthetic(40, 10);
        let s = splits(Protocol::Att55, &images, &subj).unwrap();
        assert_eq!((s[0].0.len(), s[0].1.len()), (200, 200));
        let s = splits(Protocol::AttOpen, &images, &subj).unwrap();
        assert_eq!((s[0].0.len(), s[0].1.len()), (100, 300));
        assert!(
            s[0].0
                .iter()
                .all(|&i| subj[i] < 20 && images[i].number <= 5)
        );
        let s = splits(Protocol::Loo, &images[..30], &subj[..30]).unwrap();
        assert_eq!(s.len(), 30);
        assert!(
            s.iter()
                .enumerate()
                .all(|(p, (e, q))| q == &vec![p] && e.len() == 29 && !e.contains(&p))
        );
        let s = splits(Protocol::Split(NonZero::new(3).unwrap()), &images, &subj).unwrap();
        assert_eq!((s[0].0.len(), s[0].1.len()), (120, 280));
    }

    /// A pairwise matcher on exact labels: perfect scores, so every figure is known.
    #[test]
    fn perfect_matcher_gives_perfect_figures() {
        let (images, subj) = synthetic(40, 10);
        let described = Described {
            items: subj.iter().map(|&s| Some(s)).collect(),
            ms: vec![0.5; subj.len()],
            extra: Vec::new(),
        };
        let sim = |a: &usize, b: &usize| if a == b { 1.0 } else { 0.0 };
        let d = Descriptions::Pairwise {
            described: &described,
            similarity: &sim,
        };
        let r = evaluate(Protocol::Att55, &images, &d, &mut |_, _| {}).unwrap();
        assert_eq!(r.probes, 200);
        assert_eq!(r.rank1, Some(1.0));
        assert_eq!(r.eer, Some(0.0));
        assert_eq!(r.fnmr_at_fmr.at_1e3, Some(0.0));
        assert_eq!(r.ir_at_fpir_001, None);
        let r = evaluate(Protocol::AttOpen, &images, &d, &mut |_, _| {}).unwrap();
        assert_eq!(r.ir_at_fpir_001, Some(1.0));
        assert_eq!(r.rank1, None);
    }

    #[test]
    fn failures_to_acquire_count_as_errors() {
        let (images, subj) = synthetic(4, 6);
        let mut items: Vec<Option<usize>> = subj.iter().map(|&s| Some(s)).collect();
        items[0] = None;
        items[7] = None;
        let described = Described {
            items,
            ms: vec![1.0; subj.len()],
            extra: Vec::new(),
        };
        let sim = |a: &usize, b: &usize| if a == b { 1.0 } else { 0.0 };
        let d = Descriptions::Pairwise {
            described: &described,
            similarity: &sim,
        };
        let r = evaluate(Protocol::Loo, &images, &d, &mut |_, _| {}).unwrap();
        assert_eq!(r.failures_to_acquire, 2);
        assert_eq!(r.probes, 24);
        assert_eq!(r.rank1, Some(22.0 / 24.0));
    }

    #[test]
    fn subspace_on_separable_vectors() {
        let (images, subj) = synthetic(10, 6);
        // each subject a direction in 20-D with small per-image wobble
        let items = subj
            .iter()
            .enumerate()
            .map(|(i, &s)| {
                Some(
                    (0..20)
                        .map(|j| {
                            if j == s {
                                5.0
                            } else {
                                ((i * 7 + j * 3) % 11) as f32 * 0.05
                            }
                        })
                        .collect(),
                )
            })
            .collect();
        let described = Described {
            items,
            ms: vec![0.0; subj.len()],
            extra: Vec::new(),
        };
        let opts = SubspaceOptions::default();
        let d: Descriptions<'_, ()> = Descriptions::Subspace {
            described: &described,
            options: &opts,
        };
        let r = evaluate(
            Protocol::Split(NonZero::new(3).unwrap()),
            &images,
            &d,
            &mut |_, _| {},
        )
        .unwrap();
        assert_eq!(r.rank1, Some(1.0));
        assert_eq!(r.eer, Some(0.0));
        assert!(r.fit_ms.is_some());
        let r = evaluate(Protocol::Loo, &images, &d, &mut |_, _| {}).unwrap();
        assert_eq!(r.rank1, Some(1.0));
    }

    #[test]
    fn raw_pixels_shrink_and_standardise() {
        let p = Plane::from_fn(8, 6, |x, y| (x * 10 + y) as u8);
        let v = raw_pixels(
            &p,
            &RawPixelOptions {
                width: 4,
                height: 3,
            },
        )
        .unwrap();
        assert_eq!(v.len(), 12);
        // slow version: block means of 2 × 2
        let blocks: Vec<f32> = (0..3)
            .flat_map(|by| (0..4).map(move |bx| (bx, by)))
            .map(|(bx, by)| {
                let mut s = 0.0;
                for y in 2 * by..2 * by + 2 {
                    for x in 2 * bx..2 * bx + 2 {
                        s += (x * 10 + y) as f32;
                    }
                }
                s / 4.0
            })
            .collect();
        let m = blocks.iter().sum::<f32>() / 12.0;
        let sd = (blocks.iter().map(|b| (b - m) * (b - m)).sum::<f32>() / 12.0).sqrt();
        for (a, b) in v.iter().zip(&blocks) {
            assert!((a - (b - m) / sd).abs() < 1e-5);
        }
        assert!(
            raw_pixels(
                &p,
                &RawPixelOptions {
                    width: 9,
                    height: 3
                }
            )
            .is_none()
        );
    }
}
