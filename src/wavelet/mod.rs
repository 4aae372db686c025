//! Wavelet transforms: lifting (lazy, Haar, db2, CDF 5/3, CDF 9/7) and the filter-bank DWT.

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
