//! Linear discriminant analysis (the Fisherfaces step): the generalised symmetric
//! eigenproblem `S_b w = λ S_w w` of between- and within-class scatter, solved by faer with
//! a Cholesky whitening of `S_w` followed by a symmetric eigendecomposition.

use faer::{Mat, Side};

use crate::error::{Error, Result};

/// Discriminant directions in the input space of the LDA.
#[derive(Clone, Debug)]
pub struct Lda {
    /// k × r matrix whose columns are the directions `w`, by decreasing `λ`, scaled so that
    /// `wᵀ S_w w = 1` (within-class whitened).
    pub directions: Mat<f64>,
    /// The generalised eigenvalues `λ` (ratio of between- to within-class scatter).
    pub eigenvalues: Vec<f64>,
}

/// Within- and between-class scatter of `samples` (rows) with class `labels` in `0..classes`.
#[derive(Clone, Debug)]
pub struct Scatter {
    /// `S_w = Σ_c Σ_{i∈c} (x_i − μ_c)(x_i − μ_c)ᵀ`.
    pub within: Mat<f64>,
    /// `S_b = Σ_c n_c (μ_c − μ)(μ_c − μ)ᵀ`.
    pub between: Mat<f64>,
}

/// Scatter matrices of row samples with dense class indices `labels[i] < classes`.
pub fn scatter(samples: &Mat<f64>, labels: &[usize], classes: usize) -> Scatter {
    let (n, k) = (samples.nrows(), samples.ncols());
    let mut means = Mat::<f64>::zeros(classes, k);
    let mut counts = vec![0usize; classes];
    let mut total = vec![0.0f64; k];
    for (i, &c) in labels.iter().enumerate().take(n) {
        counts[c] += 1;
        for j in 0..k {
            means[(c, j)] += samples[(i, j)];
            total[j] += samples[(i, j)];
        }
    }
    for (c, &count) in counts.iter().enumerate() {
        for j in 0..k {
            means[(c, j)] /= count.max(1) as f64;
        }
    }
    for t in &mut total {
        *t /= n as f64;
    }
    let within_dev = Mat::from_fn(n, k, |i, j| samples[(i, j)] - means[(labels[i], j)]);
    let between_dev = Mat::from_fn(classes, k, |c, j| {
        (counts[c] as f64).sqrt() * (means[(c, j)] - total[j])
    });
    Scatter {
        within: within_dev.transpose() * &within_dev,
        between: between_dev.transpose() * &between_dev,
    }
}

/// Solves `S_b w = λ S_w w` for the `max_directions` largest `λ`.
///
/// `regularisation` ≥ 0 adds `regularisation · trace(S_w)/k · I` to `S_w` before solving
/// (0 gives plain Fisher LDA; a small value keeps a near-singular `S_w` solvable).
pub fn fit(scatter: &Scatter, max_directions: usize, regularisation: f64) -> Result<Lda> {
    let k = scatter.within.nrows();
    let mut sw = scatter.within.clone();
    let trace: f64 = (0..k).map(|i| sw[(i, i)]).sum();
    let ridge = regularisation * trace / k.max(1) as f64;
    for i in 0..k {
        sw[(i, i)] += ridge;
    }
    let llt = sw.llt(Side::Lower).map_err(|e| {
        Error::Numerical(format!(
            "lda: within-class scatter is not positive definite ({e:?}); \
             use fewer pca components or some regularisation"
        ))
    })?;
    let l = llt.L().to_owned();
    // M = L⁻¹ S_b L⁻ᵀ : solve L A = S_b, then L Mᵀ = Aᵀ (M is symmetric)
    let mut a = scatter.between.clone();
    l.solve_lower_triangular_in_place(&mut a);
    let mut m = a.transpose().to_owned();
    l.solve_lower_triangular_in_place(&mut m);
    // symmetrise against rounding
    let m = Mat::from_fn(k, k, |i, j| 0.5 * (m[(i, j)] + m[(j, i)]));
    let evd = m
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| Error::Numerical(format!("lda eigendecomposition: {e:?}")))?;
    let vals = evd.S().column_vector();
    let r = max_directions.min(k).max(1);
    let order: Vec<usize> = (0..k).rev().take(r).collect();
    let eigenvalues = order.iter().map(|&i| vals[i]).collect();
    let y = Mat::from_fn(k, r, |i, j| evd.U()[(i, order[j])]);
    // w = L⁻ᵀ y : solve Lᵀ w = y
    let mut w = y;
    l.transpose().solve_upper_triangular_in_place(&mut w);
    Ok(Lda {
        directions: w,
        eigenvalues,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn clustered(classes: usize, per_class: usize, k: usize, seed: u64) -> (Mat<f64>, Vec<usize>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let centres: Vec<Vec<f64>> = (0..classes)
            .map(|_| (0..k).map(|_| rng.random_range(-3.0..3.0)).collect())
            .collect();
        let n = classes * per_class;
        let labels: Vec<usize> = (0..n).map(|i| i / per_class).collect();
        let x = Mat::from_fn(n, k, |i, j| {
            centres[labels[i]][j] + rng.random_range(-1.0..1.0) * (1.0 + j as f64)
        });
        (x, labels)
    }

    #[test]
    fn directions_solve_the_generalised_eigenproblem() {
        let (x, labels) = clustered(5, 6, 7, 3);
        let s = scatter(&x, &labels, 5);
        let lda = fit(&s, 4, 0.0).unwrap();
        for j in 0..4 {
            let w = lda.directions.col(j);
            let lhs = &s.between * w;
            let rhs = (&s.within * w) * lda.eigenvalues[j];
            let err = (&lhs - &rhs).norm_max();
            assert!(err < 1e-8 * lhs.norm_max().max(1.0), "direction {j}: {err}");
            // within-class whitened: wᵀ S_w w = 1
            let q = w.transpose() * (&s.within * w);
            assert!((q - 1.0).abs() < 1e-9);
        }
        assert!(lda.eigenvalues.windows(2).all(|p| p[0] >= p[1]));
    }

    #[test]
    fn eigenvalues_match_nalgebra_on_sw_inverse_sb() {
        // slow obvious version: eigenvalues of the non-symmetric S_w⁻¹ S_b by real Schur
        let (x, labels) = clustered(4, 8, 5, 9);
        let s = scatter(&x, &labels, 4);
        let lda = fit(&s, 3, 0.0).unwrap();
        let sw = nalgebra::DMatrix::from_fn(5, 5, |i, j| s.within[(i, j)]);
        let sb = nalgebra::DMatrix::from_fn(5, 5, |i, j| s.between[(i, j)]);
        let m = sw.try_inverse().unwrap() * sb;
        let mut want: Vec<f64> = m.complex_eigenvalues().iter().map(|c| c.re).collect();
        want.sort_by(|a, b| b.total_cmp(a));
        for j in 0..3 {
            assert!(
                (lda.eigenvalues[j] - want[j]).abs() < 1e-8 * want[0],
                "λ{j}: {} vs {}",
                lda.eigenvalues[j],
                want[j]
            );
        }
        // rank of S_b is classes − 1 = 3, so the 4th eigenvalue is 0
        assert!(want[3].abs() < 1e-8 * want[0]);
    }

    #[test]
    fn top_direction_matches_power_iteration() {
        let (x, labels) = clustered(3, 10, 4, 21);
        let s = scatter(&x, &labels, 3);
        let lda = fit(&s, 1, 0.0).unwrap();
        let sw = nalgebra::DMatrix::from_fn(4, 4, |i, j| s.within[(i, j)]);
        let sb = nalgebra::DMatrix::from_fn(4, 4, |i, j| s.between[(i, j)]);
        let m = sw.try_inverse().unwrap() * sb;
        let mut v = nalgebra::DVector::from_element(4, 1.0);
        for _ in 0..500 {
            v = &m * &v;
            v /= v.norm();
        }
        let w = lda.directions.col(0);
        let wn: f64 = w.norm_l2();
        let dot: f64 = (0..4).map(|i| w[i] * v[i]).sum::<f64>() / wn;
        assert!((dot.abs() - 1.0).abs() < 1e-8, "dot {dot}");
    }

    #[test]
    fn singular_within_scatter_is_an_error_not_a_panic() {
        // two points per class in 3-D: S_w has rank ≤ 2 (one per class) < 3
        let x = Mat::from_fn(4, 3, |i, j| ((i * 7 + j * j * 3) % 5) as f64);
        let s = scatter(&x, &[0, 0, 1, 1], 2);
        assert!(fit(&s, 1, 0.0).is_err());
        // regularised, it solves
        assert!(fit(&s, 1, 1e-3).is_ok());
    }
}
