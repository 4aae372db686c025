//! Wavelet transforms: lifting (lazy, Haar, db2, CDF 5/3, CDF 9/7) and the filter-bank DWT.
//!
//! * [`lwt`] / [`ilwt`] and [`lwt2`] / [`ilwt2`] run the lifting engine: a wavelet is data
//!   (a list of predict/update steps plus two scale factors, see [`LiftingScheme`]) and one
//!   engine runs them all. [`lwt53_int`] / [`lwt2_53_int`] are the integer reversible
//!   CDF 5/3 of JPEG 2000 on `i32`.
//! * [`dwt`] / [`idwt`] and [`dwt2`] / [`idwt2`] are the filter-bank transforms (direct
//!   convolution with the analysis/synthesis filters, as PyWavelets computes them).
//! * [`wavedec`], [`wavedec2`], [`waverec`], [`waverec2`] are the multi-level versions and
//!   [`mosaic`] draws a 2-D decomposition as the classic picture.
//!
//! Both engines give PyWavelets' numbers (`pywt.dwt`, `pywt.dwt2`, `pywt.wavedec2`) for the
//! modes [`Boundary::Symmetric`] (`'symmetric'`) and [`Boundary::Periodization`]
//! (`'periodization'`): the same coefficient counts, the same values, the same signs. The
//! wavelets correspond to PyWavelets' `haar`, `db2`, `bior2.2` (CDF 5/3) and `bior4.4`
//! (CDF 9/7); the lazy wavelet is even samples as approximation, odd samples as detail.

mod atrous;
mod filterbank;
mod haar2d;
mod haar_swt;
mod integer53;
mod lift2d;
mod lifting;
mod mosaic;
mod multilevel;
mod scheme;
mod timing;

pub use filterbank::{Filters, dwt, dwt2, dwt2_into, idwt, idwt2};
pub use integer53::{ilwt2_53_int, ilwt53_int, lwt2_53_int, lwt53_int};
pub use lift2d::{Level2d, ilwt2, lwt2, lwt2_into};
pub use lifting::{Level1d, ilwt, lwt};
pub use mosaic::{MosaicOptions, mosaic};
pub use multilevel::{Decomposition, Decomposition2d, wavedec, wavedec2, waverec, waverec2};
pub use scheme::{LiftingScheme, LiftingStep, StepKind};

use crate::error::{Error, Result};

/// The wavelets the lifting engine runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Wavelet {
    /// The lazy wavelet: split into even and odd samples, nothing else.
    Lazy,
    /// Haar.
    Haar,
    /// Daubechies with two vanishing moments (four taps).
    Db2,
    /// Cohen-Daubechies-Feauveau 5/3 (LeGall), bior2.2 in PyWavelets.
    Cdf53,
    /// Cohen-Daubechies-Feauveau 9/7, bior4.4 in PyWavelets.
    Cdf97,
}

impl Wavelet {
    /// All wavelets, in the order reports list them.
    pub const ALL: [Wavelet; 5] = [
        Wavelet::Lazy,
        Wavelet::Haar,
        Wavelet::Db2,
        Wavelet::Cdf53,
        Wavelet::Cdf97,
    ];

    /// The lower-case name used on the command line and in JSON (`lazy`, `haar`, `db2`,
    /// `cdf53`, `cdf97`).
    pub fn name(self) -> &'static str {
        match self {
            Wavelet::Lazy => "lazy",
            Wavelet::Haar => "haar",
            Wavelet::Db2 => "db2",
            Wavelet::Cdf53 => "cdf53",
            Wavelet::Cdf97 => "cdf97",
        }
    }

    /// The PyWavelets name of the same filter bank (`lazy` has none; `"lazy"` is returned).
    pub fn pywt_name(self) -> &'static str {
        match self {
            Wavelet::Lazy => "lazy",
            Wavelet::Haar => "haar",
            Wavelet::Db2 => "db2",
            Wavelet::Cdf53 => "bior2.2",
            Wavelet::Cdf97 => "bior4.4",
        }
    }

    /// The lifting factorisation of this wavelet.
    pub fn scheme(self) -> &'static LiftingScheme {
        scheme::scheme(self)
    }
}

impl std::fmt::Display for Wavelet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Wavelet {
    type Err = Error;

    /// Parses `lazy`, `haar`, `db2`, `cdf53` or `cdf97` (ASCII case ignored).
    fn from_str(s: &str) -> Result<Self> {
        Wavelet::ALL
            .into_iter()
            .find(|w| w.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| Error::Parameter {
                name: "wavelet",
                value: s.to_string(),
                expected: "one of lazy, haar, db2, cdf53, cdf97",
            })
    }
}

/// How a transform treats the samples beyond the ends of the signal, as PyWavelets' modes.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Boundary {
    /// PyWavelets `'symmetric'`: half-sample mirror (`… x1 x0 | x0 x1 …`); a signal of
    /// length `n` gives `(n + F - 1) / 2` coefficients per band for a filter of length `F`
    /// (slightly redundant for filters longer than two taps).
    #[default]
    Symmetric,
    /// PyWavelets `'periodization'`: the signal is periodic (an odd length is first padded
    /// by repeating its last sample); `ceil(n / 2)` coefficients per band.
    Periodization,
}

impl Boundary {
    /// The PyWavelets mode name.
    pub fn name(self) -> &'static str {
        match self {
            Boundary::Symmetric => "symmetric",
            Boundary::Periodization => "periodization",
        }
    }
}

impl std::str::FromStr for Boundary {
    type Err = Error;

    /// Parses `symmetric` or `periodization` (ASCII case ignored).
    fn from_str(s: &str) -> Result<Self> {
        [Boundary::Symmetric, Boundary::Periodization]
            .into_iter()
            .find(|b| b.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| Error::Parameter {
                name: "boundary",
                value: s.to_string(),
                expected: "symmetric or periodization",
            })
    }
}

/// The number of coefficients per band for a signal of `n` samples (PyWavelets'
/// `dwt_coeff_len`). `n` must be at least 1.
pub fn coeff_len(n: usize, wavelet: Wavelet, boundary: Boundary) -> usize {
    match boundary {
        Boundary::Periodization => n.div_ceil(2),
        Boundary::Symmetric => (n + wavelet.scheme().filter_len - 1) / 2,
    }
}

/// Undecimated (à trous) edge filters and correlation helpers for the edge detector.
pub(crate) mod edge_support {
    pub(crate) use super::atrous::{correlate_column, correlate_row, edge_filters};
    pub(crate) use super::haar_swt::IntegralImage;
    pub(crate) use super::lifting::mirror;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for w in Wavelet::ALL {
            assert_eq!(w.name().parse::<Wavelet>().unwrap(), w);
        }
        assert!("db3".parse::<Wavelet>().is_err());
        assert_eq!(
            "Periodization".parse::<Boundary>().unwrap(),
            Boundary::Periodization
        );
    }

    #[test]
    fn coefficient_counts_follow_pywt() {
        // pywt.dwt_coeff_len(7, 'db2', 'symmetric') == 5, 'periodization' == 4.
        assert_eq!(coeff_len(7, Wavelet::Db2, Boundary::Symmetric), 5);
        assert_eq!(coeff_len(7, Wavelet::Db2, Boundary::Periodization), 4);
        assert_eq!(coeff_len(8, Wavelet::Cdf97, Boundary::Symmetric), 8);
        assert_eq!(coeff_len(5, Wavelet::Haar, Boundary::Symmetric), 3);
    }
}
