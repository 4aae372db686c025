//! Principal component analysis of centred samples by faer: the thin SVD of the data matrix,
//! or the Gram trick (eigendecomposition of the n × n inner-product matrix) when there are
//! fewer samples than dimensions.

use faer::{Mat, Side};

use crate::error::{Error, Result};

/// How the principal directions are computed (both give the same subspace).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PcaMethod {
    /// Gram trick when samples < dimension, thin SVD otherwise.
    Auto,
    /// Thin SVD of the n × d centred data matrix.
    ThinSvd,
    /// Symmetric eigendecomposition of the n × n Gram matrix `Xc Xcᵀ`.
    Gram,
}

/// Principal directions of a centred data matrix.
#[derive(Clone, Debug)]
pub struct Pca {
    /// d × r matrix whose columns are orthonormal principal directions, by decreasing variance.
    pub components: Mat<f64>,
    /// Sample variance along each direction (`σ² / (n − 1)`), non-increasing.
    pub variances: Vec<f64>,
}

/// Relative size under which a singular value counts as zero (times the largest one), for
/// the SVD path; rounding errors in singular values are about `ε · σ_max`.
const SVD_RANK_TOLERANCE: f64 = 1e-9;
/// The same for the Gram path: eigenvalues of `Xc Xcᵀ` carry errors of `ε · σ_max²`, so
/// singular values under about `√ε · σ_max` are noise.
const GRAM_RANK_TOLERANCE: f64 = 1e-6;

/// PCA of `centred` (n samples as rows, d columns, column means already removed).
///
/// Keeps only the directions with non-negligible variance (the numerical rank), at most
/// `max_components` of them.
pub fn fit(centred: &Mat<f64>, max_components: usize, method: PcaMethod) -> Result<Pca> {
    let n = centred.nrows();
    let d = centred.ncols();
    if n < 2 || d == 0 {
        return Err(Error::Shape {
            what: "pca data matrix",
            expected: "at least 2 samples and 1 dimension".into(),
            got: format!("{n} × {d}"),
        });
    }
    let use_gram = match method {
        PcaMethod::Auto => n < d,
        PcaMethod::ThinSvd => false,
        PcaMethod::Gram => true,
    };
    // (direction matrix d × m, singular values non-increasing)
    let (directions, sigma): (Mat<f64>, Vec<f64>) = if use_gram {
        let gram = centred * centred.transpose();
        let evd = gram
            .self_adjoint_eigen(Side::Lower)
            .map_err(|e| Error::Numerical(format!("gram eigendecomposition: {e:?}")))?;
        let vals = evd.S().column_vector();
        let u = evd.U();
        // eigenvalues come in non-decreasing order: walk them backwards
        let order: Vec<usize> = (0..n).rev().collect();
        let sigma: Vec<f64> = order.iter().map(|&i| vals[i].max(0.0).sqrt()).collect();
        let u_sorted = Mat::from_fn(n, n, |i, j| u[(i, order[j])]);
        // v_j = Xcᵀ u_j / σ_j (only meaningful for σ_j > 0; zero columns are cut below)
        let mut v = centred.transpose() * &u_sorted;
        for (j, &s) in sigma.iter().enumerate() {
            let scale = if s > 0.0 { 1.0 / s } else { 0.0 };
            for x in v.col_mut(j).iter_mut() {
                *x *= scale;
            }
        }
        (v, sigma)
    } else {
        let svd = centred
            .thin_svd()
            .map_err(|e| Error::Numerical(format!("thin svd: {e:?}")))?;
        let s = svd.S().column_vector();
        let sigma: Vec<f64> = (0..s.nrows()).map(|i| s[i]).collect();
        (svd.V().to_owned(), sigma)
    };
    let largest = sigma.first().copied().unwrap_or(0.0);
    if largest.is_nan() || largest <= 0.0 || !largest.is_finite() {
        return Err(Error::Degenerate {
            what: "pca samples".into(),
            reason: "all samples are identical (no variance to model)".into(),
        });
    }
    let tolerance = if use_gram {
        GRAM_RANK_TOLERANCE
    } else {
        SVD_RANK_TOLERANCE
    };
    let rank = sigma
        .iter()
        .take_while(|&&s| s > largest * tolerance)
        .count();
    let r = rank.min(max_components).max(1);
    let components = Mat::from_fn(d, r, |i, j| directions[(i, j)]);
    let variances = sigma[..r]
        .iter()
        .map(|s| s * s / (n as f64 - 1.0))
        .collect();
    Ok(Pca {
        components,
        variances,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_centred(n: usize, d: usize, seed: u64) -> Mat<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // correlated data: random mixing of a few latent factors plus noise
        let latent = Mat::from_fn(n, 4, |_, _| rng.random_range(-1.0..1.0));
        let mix = Mat::from_fn(4, d, |i, _| rng.random_range(-1.0..1.0) * (4 - i) as f64);
        let mut x = &latent * &mix;
        for j in 0..d {
            for i in 0..n {
                x[(i, j)] += rng.random_range(-0.05..0.05);
            }
        }
        for j in 0..d {
            let m = (0..n).map(|i| x[(i, j)]).sum::<f64>() / n as f64;
            for i in 0..n {
                x[(i, j)] -= m;
            }
        }
        x
    }

    #[test]
    fn all_components_rebuild_the_training_data() {
        for (n, d) in [(12, 30), (30, 8)] {
            let x = random_centred(n, d, 7);
            let pca = fit(&x, usize::MAX, PcaMethod::Auto).unwrap();
            let v = &pca.components;
            let rebuilt = (&x * v) * v.transpose();
            let err = (&rebuilt - &x).norm_max();
            assert!(err < 1e-9, "n={n} d={d}: reconstruction error {err}");
            // orthonormal columns
            let gram = v.transpose() * v;
            let eye = Mat::<f64>::identity(v.ncols(), v.ncols());
            let orth = (&gram - &eye).norm_max();
            assert!(orth < 1e-9, "n={n} d={d}: orthonormality error {orth}");
        }
    }

    #[test]
    fn gram_and_svd_agree_with_nalgebra_covariance_eigen() {
        let (n, d) = (10, 25);
        let x = random_centred(n, d, 11);
        let gram = fit(&x, 5, PcaMethod::Gram).unwrap();
        let svd = fit(&x, 5, PcaMethod::ThinSvd).unwrap();
        // the slow obvious version: eigenvectors of the d × d covariance matrix
        let xn = nalgebra::DMatrix::from_fn(n, d, |i, j| x[(i, j)]);
        let cov = xn.transpose() * &xn / (n as f64 - 1.0);
        let eig = nalgebra::SymmetricEigen::new(cov);
        let mut order: Vec<usize> = (0..d).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        for (j, &oj) in order.iter().enumerate().take(5) {
            let want = eig.eigenvalues[oj];
            for p in [&gram, &svd] {
                assert!((p.variances[j] - want).abs() < 1e-9 * want.max(1.0));
                // same direction up to sign
                let dot: f64 = (0..d)
                    .map(|i| p.components[(i, j)] * eig.eigenvectors[(i, oj)])
                    .sum();
                assert!(
                    (dot.abs() - 1.0).abs() < 1e-7,
                    "component {j}: |dot| = {dot}"
                );
            }
        }
    }

    #[test]
    fn identical_samples_are_an_error() {
        let x = Mat::<f64>::zeros(5, 3);
        assert!(fit(&x, 3, PcaMethod::Auto).is_err());
    }
}
