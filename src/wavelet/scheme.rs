//! Lifting factorisations as data: each wavelet is a list of predict/update steps plus the
//! scale factors that make its outputs equal PyWavelets' filter-bank coefficients.
//!
//! With even samples `s[n] = x[2n]` and odd samples `d[n] = x[2n + 1]`, a predict step does
//! `d[n] += Σ c·s[n + o]` and an update step `s[n] += Σ c·d[n + o]`; at the end the
//! approximation is `approx_scale · s` and the detail `detail_scale · d`. The offsets are
//! chosen so that, on a periodic signal, `approx[n]` and `detail[n]` are exactly PyWavelets'
//! `'periodization'` coefficients `n` (no circular shift).
//!
//! db2 was factorised here by the Euclidean algorithm on the polyphase components of
//! PyWavelets' `db2.dec_lo` (`cA[o] = Σ_j h[j] x[2o + 2 - j]`), which gives
//! `d += -s[n+1]/√3`, `s += √3/4 d[n-1] + (6 - 3√3)/4 d[n]`, `d += -s[n]/3`, then
//! `approx × (√3 + 1)/√6` and `detail × √6/(√3 + 1)`. CDF 9/7 uses the classic
//! Daubechies-Sweldens constants, CDF 5/3 the JPEG 2000 steps.

use super::Wavelet;

/// Which polyphase component a lifting step changes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepKind {
    /// `d[n] += Σ c·s[n + o]`: the odd samples are predicted from the even ones.
    Predict,
    /// `s[n] += Σ c·d[n + o]`: the even samples are updated from the odd ones.
    Update,
}

/// One lifting step: which component it changes and its taps `(offset, coefficient)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiftingStep {
    /// Predict or update.
    pub kind: StepKind,
    /// `(offset o, coefficient c)` pairs; at most two.
    pub taps: &'static [(isize, f64)],
}

/// A wavelet as lifting steps plus scaling, and the length of PyWavelets' filters for it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiftingScheme {
    /// The steps, applied in order by the forward transform.
    pub steps: &'static [LiftingStep],
    /// Factor applied to the even channel at the end (gives the approximation).
    pub approx_scale: f64,
    /// Factor applied to the odd channel at the end (gives the detail).
    pub detail_scale: f64,
    /// Length of PyWavelets' (zero-padded) filters; sets the `'symmetric'` coefficient
    /// count `(n + F - 1) / 2` and alignment.
    pub filter_len: usize,
}

impl LiftingScheme {
    /// The largest |offset| reached by any step (for boundary margins).
    pub fn reach(&self) -> usize {
        self.steps
            .iter()
            .flat_map(|s| s.taps.iter())
            .map(|&(o, _)| o.unsigned_abs())
            .max()
            .unwrap_or(0)
    }
}

const SQRT2: f64 = std::f64::consts::SQRT_2;
const SQRT3: f64 = 1.732_050_807_568_877_2;
const SQRT6: f64 = 2.449_489_742_783_178;

static LAZY: LiftingScheme = LiftingScheme {
    steps: &[],
    approx_scale: 1.0,
    detail_scale: 1.0,
    filter_len: 2,
};

static HAAR: LiftingScheme = LiftingScheme {
    steps: &[
        LiftingStep {
            kind: StepKind::Predict,
            taps: &[(0, -1.0)],
        },
        LiftingStep {
            kind: StepKind::Update,
            taps: &[(0, 0.5)],
        },
    ],
    approx_scale: SQRT2,
    detail_scale: -1.0 / SQRT2,
    filter_len: 2,
};

static DB2: LiftingScheme = LiftingScheme {
    steps: &[
        LiftingStep {
            kind: StepKind::Predict,
            taps: &[(1, -1.0 / SQRT3)],
        },
        LiftingStep {
            kind: StepKind::Update,
            taps: &[(-1, SQRT3 / 4.0), (0, (6.0 - 3.0 * SQRT3) / 4.0)],
        },
        LiftingStep {
            kind: StepKind::Predict,
            taps: &[(0, -1.0 / 3.0)],
        },
    ],
    approx_scale: (SQRT3 + 1.0) / SQRT6,
    detail_scale: SQRT6 / (SQRT3 + 1.0),
    filter_len: 4,
};

static CDF53: LiftingScheme = LiftingScheme {
    steps: &[
        LiftingStep {
            kind: StepKind::Predict,
            taps: &[(0, -0.5), (1, -0.5)],
        },
        LiftingStep {
            kind: StepKind::Update,
            taps: &[(-1, 0.25), (0, 0.25)],
        },
    ],
    approx_scale: SQRT2,
    detail_scale: -1.0 / SQRT2,
    filter_len: 6,
};

const A97: f64 = -1.586_134_342_059_924;
const B97: f64 = -0.052_980_118_572_961;
const G97: f64 = 0.882_911_075_530_934;
const D97: f64 = 0.443_506_852_043_971;
const K97: f64 = 1.149_604_398_860_241;

static CDF97: LiftingScheme = LiftingScheme {
    steps: &[
        LiftingStep {
            kind: StepKind::Predict,
            taps: &[(0, A97), (1, A97)],
        },
        LiftingStep {
            kind: StepKind::Update,
            taps: &[(-1, B97), (0, B97)],
        },
        LiftingStep {
            kind: StepKind::Predict,
            taps: &[(0, G97), (1, G97)],
        },
        LiftingStep {
            kind: StepKind::Update,
            taps: &[(-1, D97), (0, D97)],
        },
    ],
    approx_scale: K97,
    detail_scale: -1.0 / K97,
    filter_len: 10,
};

/// The lifting scheme of `wavelet`.
pub(crate) fn scheme(wavelet: Wavelet) -> &'static LiftingScheme {
    match wavelet {
        Wavelet::Lazy => &LAZY,
        Wavelet::Haar => &HAAR,
        Wavelet::Db2 => &DB2,
        Wavelet::Cdf53 => &CDF53,
        Wavelet::Cdf97 => &CDF97,
    }
}
