//! Reading a SeetaFace funnel-structured cascade model file (little-endian `i32` / `f32`
//! records): hierarchies of branches, each a list of LAB boosted or SURF-MLP stages.
//!
//! The layout, as SeetaFace writes it: the number of hierarchies; per hierarchy its number
//! of branches; per branch its number of stages, each stage a kind id (0 LAB boosted,
//! 1 SURF-MLP) followed by its parameters, then the branch's window sources (which
//! branches of the previous hierarchy feed it). Everything read is checked, so a damaged
//! file is an error, never a panic or an out-of-bounds read later.

use crate::error::{Error, Result};

/// The LAB feature's value range: 8 comparison bits, 256 bins.
pub(crate) const LAB_BINS: usize = 256;
/// Largest LAB feature offset inside the 40 px window (a 9 × 9 px feature must fit).
const LAB_MAX_OFFSET: i32 = 31;
/// Weak learners per early-rejection check in a LAB stage.
pub(crate) const LAB_GROUP: usize = 10;

/// A LAB boosted stage: weak learners, each a lookup table over one LAB feature.
#[derive(Clone, Debug)]
pub(crate) struct LabStage {
    /// Feature offsets `(x, y)` inside the window, one per weak learner.
    pub offsets: Vec<(u8, u8)>,
    /// Rejection threshold after each weak learner (checked every [`LAB_GROUP`]).
    pub thresholds: Vec<f32>,
    /// Lookup tables, [`LAB_BINS`] per weak learner.
    pub weights: Vec<f32>,
}

/// One fully connected layer, `output = act(weights · input + bias)`, weights row-major
/// (one row of `input` values per output).
#[derive(Clone, Debug)]
pub(crate) struct Layer {
    /// Input width.
    pub input: usize,
    /// `output × input` weights.
    pub weights: Vec<f32>,
    /// `output` biases.
    pub bias: Vec<f32>,
}

/// A SURF-MLP stage: SURF features of the window fed to a multilayer perceptron (ReLU
/// hidden layers, sigmoid output: score and three box-regression values).
#[derive(Clone, Debug)]
pub(crate) struct SurfStage {
    /// Feature ids (1-based, as stored) into the SURF feature pool.
    pub feature_ids: Vec<usize>,
    /// A window passes when the first output exceeds this.
    pub threshold: f32,
    /// The layers, input first; the last one has the sigmoid.
    pub layers: Vec<Layer>,
}

/// A stage of the cascade.
#[derive(Clone, Debug)]
pub(crate) enum Stage {
    /// Scans every window of a pyramid level.
    Lab(LabStage),
    /// Checks the windows that earlier stages passed.
    Surf(SurfStage),
}

/// A branch of a hierarchy: its stages and the branches of the previous hierarchy whose
/// windows it takes.
#[derive(Clone, Debug)]
pub(crate) struct Branch {
    /// Stages in order.
    pub stages: Vec<Stage>,
    /// Indices into the previous hierarchy's branches.
    pub sources: Vec<usize>,
}

/// A whole model: the first hierarchy scans (one LAB stage per branch), the later ones
/// check the survivors with SURF-MLP stages.
#[derive(Clone, Debug)]
pub(crate) struct Model {
    /// The hierarchies in order.
    pub hierarchies: Vec<Vec<Branch>>,
}

/// A cursor over the model bytes that fails cleanly at the end.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
    name: &'a str,
}

impl Reader<'_> {
    fn corrupt(&self, reason: String) -> Error {
        Error::Corrupt {
            path: self.name.into(),
            reason: format!("{reason} (at byte {})", self.at),
        }
    }

    fn word(&mut self) -> Result<[u8; 4]> {
        match self.bytes.get(self.at..self.at + 4) {
            Some(w) => {
                self.at += 4;
                // A 4-byte slice always converts to a 4-byte array.
                Ok([w[0], w[1], w[2], w[3]])
            }
            None => Err(self.corrupt("the model file ends early".into())),
        }
    }

    fn i32(&mut self) -> Result<i32> {
        Ok(i32::from_le_bytes(self.word()?))
    }

    /// A count in `1..=max`.
    fn count(&mut self, what: &str, max: usize) -> Result<usize> {
        let v = self.i32()?;
        if v < 1 || v as usize > max {
            return Err(self.corrupt(format!("{what} is {v}, expected 1 to {max}")));
        }
        Ok(v as usize)
    }

    fn f32s(&mut self, n: usize) -> Result<Vec<f32>> {
        if self.bytes.len().saturating_sub(self.at) / 4 < n {
            return Err(self.corrupt("the model file ends early".into()));
        }
        (0..n)
            .map(|_| {
                let v = f32::from_le_bytes(self.word()?);
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(self.corrupt(format!("a weight is {v}")))
                }
            })
            .collect()
    }
}

/// Parses a model file's bytes; `name` names it in errors.
pub(crate) fn parse(bytes: &[u8], name: &str) -> Result<Model> {
    let mut r = Reader { bytes, at: 0, name };
    let n_hier = r.count("the number of hierarchies", 16)?;
    let mut hierarchies: Vec<Vec<Branch>> = Vec::with_capacity(n_hier);
    for h in 0..n_hier {
        let n_branch = r.count("a hierarchy's number of branches", 64)?;
        let mut branches = Vec::with_capacity(n_branch);
        for _ in 0..n_branch {
            let n_stage = r.count("a branch's number of stages", 64)?;
            let mut stages = Vec::with_capacity(n_stage);
            for _ in 0..n_stage {
                stages.push(match r.i32()? {
                    0 => Stage::Lab(read_lab(&mut r)?),
                    1 => Stage::Surf(read_surf(&mut r)?),
                    k => return Err(r.corrupt(format!("unknown stage kind {k}"))),
                });
            }
            let n_src = r.i32()?;
            let mut sources = Vec::new();
            for _ in 0..n_src.max(0) {
                let s = r.i32()?;
                let prev = if h == 0 { 0 } else { hierarchies[h - 1].len() };
                if s < 0 || s as usize >= prev {
                    return Err(r.corrupt(format!("window source {s} of {prev} branches")));
                }
                sources.push(s as usize);
            }
            let lab_only = stages.len() == 1 && matches!(stages[0], Stage::Lab(_));
            let surf_only = stages.iter().all(|s| matches!(s, Stage::Surf(_)));
            if (h == 0 && !lab_only) || (h > 0 && (!surf_only || sources.is_empty())) {
                return Err(r.corrupt(
                    "expected one LAB stage per first-hierarchy branch and SURF-MLP stages \
                     with window sources after it"
                        .into(),
                ));
            }
            branches.push(Branch { stages, sources });
        }
        if h > 0 && branches.len() > hierarchies[h - 1].len() {
            return Err(r.corrupt("a hierarchy has more branches than the one before".into()));
        }
        hierarchies.push(branches);
    }
    if r.at != bytes.len() {
        return Err(r.corrupt(format!("{} bytes left over", bytes.len() - r.at)));
    }
    Ok(Model { hierarchies })
}

fn read_lab(r: &mut Reader<'_>) -> Result<LabStage> {
    let n = r.count("a LAB stage's number of weak learners", 4096)?;
    if n % LAB_GROUP != 0 {
        return Err(r.corrupt(format!("{n} LAB weak learners, expected a multiple of 10")));
    }
    let bins = r.i32()?;
    if bins as usize != LAB_BINS - 1 {
        return Err(r.corrupt(format!("LAB bins {bins}, expected 255")));
    }
    let mut offsets = Vec::with_capacity(n);
    for _ in 0..n {
        let (x, y) = (r.i32()?, r.i32()?);
        if !(0..=LAB_MAX_OFFSET).contains(&x) || !(0..=LAB_MAX_OFFSET).contains(&y) {
            return Err(r.corrupt(format!("LAB feature at ({x}, {y}), expected 0 to 31")));
        }
        offsets.push((x as u8, y as u8));
    }
    let thresholds = r.f32s(n)?;
    let weights = r.f32s(n * LAB_BINS)?;
    Ok(LabStage {
        offsets,
        thresholds,
        weights,
    })
}

fn read_surf(r: &mut Reader<'_>) -> Result<SurfStage> {
    let n_layer = r.count("a SURF-MLP stage's number of layers", 16)?;
    if n_layer < 2 {
        return Err(r.corrupt("a SURF-MLP stage needs at least 2 layers".into()));
    }
    let n_feat = r.count("a SURF-MLP stage's number of features", 1024)?;
    let pool = super::surf::pool_size();
    let mut feature_ids = Vec::with_capacity(n_feat);
    for _ in 0..n_feat {
        let id = r.i32()?;
        // Stored 1-based; SeetaFace reads the vector of `id - 1`.
        if id < 1 || id as usize > pool {
            return Err(r.corrupt(format!("SURF feature id {id}, expected 1 to {pool}")));
        }
        feature_ids.push(id as usize);
    }
    let threshold = r.f32s(1)?[0];
    let mut input = r.count("a layer's input width", 1 << 16)?;
    if input != n_feat * super::surf::FEATURE_DIM {
        return Err(r.corrupt(format!(
            "SURF-MLP input width {input}, expected {} for {n_feat} features",
            n_feat * super::surf::FEATURE_DIM
        )));
    }
    let mut layers = Vec::with_capacity(n_layer - 1);
    for _ in 1..n_layer {
        let output = r.count("a layer's output width", 1 << 16)?;
        let weights = r.f32s(input * output)?;
        let bias = r.f32s(output)?;
        layers.push(Layer {
            input,
            weights,
            bias,
        });
        input = output;
    }
    if input != 4 {
        return Err(r.corrupt(format!("SURF-MLP output width {input}, expected 4")));
    }
    Ok(SurfStage {
        feature_ids,
        threshold,
        layers,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_model_has_the_frontal_funnel_shape() {
        let m = parse(super::super::MODEL_BYTES, "bundled").unwrap();
        let shape: Vec<usize> = m.hierarchies.iter().map(Vec::len).collect();
        assert_eq!(shape, [3, 1, 1]);
        let Stage::Surf(last) = &m.hierarchies[2][0].stages[0] else {
            panic!("the last stage is SURF-MLP");
        };
        let widths: Vec<usize> = last.layers.iter().map(|l| l.bias.len()).collect();
        assert_eq!(widths, [256, 128, 64, 4]);
    }

    #[test]
    fn every_truncation_is_an_error() {
        let bytes = super::super::MODEL_BYTES;
        // Cut inside the header, inside the first LAB stage, and one byte short.
        for cut in [0, 3, 4, 13, 2000, 500_000, bytes.len() - 1] {
            assert!(parse(&bytes[..cut], "cut").is_err(), "cut at {cut}");
        }
        let mut longer = bytes.to_vec();
        longer.push(0);
        assert!(parse(&longer, "long").is_err());
    }
}
