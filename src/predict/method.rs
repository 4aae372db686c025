//! The predictors by name, for command lines and configuration: [`Method`].

use super::{
    BlockMatch, BlockOptions, BlockSearch, BlockSize, Linear, Predictor, Repeat, WaveletOptions,
    WaveletPredictor,
};
use crate::{Error, Result};

/// A predictor with its default settings, chosen by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// [`Repeat`]: frame t−1.
    Repeat,
    /// [`Linear`]: 2·f[t−1] − f[t−2].
    Linear,
    /// [`BlockMatch`], 16 × 16 blocks, full search ±16 px.
    Block,
    /// [`BlockMatch`], 8 × 8 blocks, full search ±16 px.
    Block8,
    /// [`BlockMatch`], 16 × 16 blocks, diamond search.
    BlockDiamond,
    /// [`WaveletPredictor`] with its defaults.
    Wavelet,
}

impl Method {
    /// Every method, in the order reports list them.
    pub const ALL: [Method; 6] = [
        Method::Repeat,
        Method::Linear,
        Method::Block,
        Method::Block8,
        Method::BlockDiamond,
        Method::Wavelet,
    ];

    /// The name used on the command line and in JSON (the predictor's
    /// [`Predictor::name`]).
    pub fn name(self) -> &'static str {
        match self {
            Method::Repeat => "repeat",
            Method::Linear => "linear",
            Method::Block => "block",
            Method::Block8 => "block8",
            Method::BlockDiamond => "block-diamond",
            Method::Wavelet => "wavelet",
        }
    }

    /// A new predictor of this kind with its default settings and an empty workspace.
    pub fn predictor(self) -> Box<dyn Predictor + Send> {
        let block = |size, search| {
            let options = BlockOptions {
                size,
                search,
                ..BlockOptions::default()
            };
            // The default range (16) is inside BlockMatch::new's accepted 1..=512.
            Box::new(BlockMatch::new(options).expect("default block options are valid"))
        };
        match self {
            Method::Repeat => Box::new(Repeat),
            Method::Linear => Box::new(Linear),
            Method::Block => block(BlockSize::B16, BlockSearch::Full),
            Method::Block8 => block(BlockSize::B8, BlockSearch::Full),
            Method::BlockDiamond => block(BlockSize::B16, BlockSearch::Diamond),
            Method::Wavelet => Box::new(
                // The defaults are inside every range WaveletPredictor::new checks.
                WaveletPredictor::new(WaveletOptions::default())
                    .expect("default wavelet options are valid"),
            ),
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = Error;

    /// Parses a method name (ASCII case ignored).
    fn from_str(s: &str) -> Result<Self> {
        Method::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| Error::Parameter {
                name: "prediction method",
                value: s.to_string(),
                expected: "one of repeat, linear, block, block8, block-diamond, wavelet",
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_match_the_predictors() {
        for m in Method::ALL {
            assert_eq!(m.name().parse::<Method>().unwrap(), m);
            assert_eq!(m.predictor().name(), m.name());
        }
        assert!("farneback".parse::<Method>().is_err());
    }
}
