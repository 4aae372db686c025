//! Robust M-estimator losses and their IRLS weights (ψ(r)/r), for the motion fit.
//!
//! With the scale σ: Geman–McClure ρ(r) = r² / (σ² + r²), weight 2σ² / (σ² + r²)²; Lorentzian
//! ρ(r) = ln(1 + r² / (2σ²)), weight 2 / (2σ² + r²). Both are redescending: a residual far
//! beyond σ (an occlusion, a specular highlight, a new object) barely moves the fit.
//! Weights are scaled so that w(0) = 1.

/// The robust loss of the motion fit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub enum RobustLoss {
    /// Geman–McClure: ρ(r) = r² / (σ² + r²) (bounded, rejects outliers hard).
    GemanMcClure,
    /// Lorentzian (Cauchy): ρ(r) = ln(1 + r² / (2σ²)) (unbounded but slowly growing).
    #[default]
    Lorentzian,
}

impl RobustLoss {
    /// The IRLS weight ψ(r)/r of residual `r` at scale `sigma`, normalised to 1 at r = 0.
    #[inline]
    pub fn weight(self, r: f32, sigma: f32) -> f32 {
        let s2 = sigma * sigma;
        match self {
            RobustLoss::GemanMcClure => {
                let d = s2 + r * r;
                (s2 * s2) / (d * d)
            }
            RobustLoss::Lorentzian => (2.0 * s2) / (2.0 * s2 + r * r),
        }
    }

    /// The loss ρ(r) at scale `sigma`.
    pub fn rho(self, r: f32, sigma: f32) -> f32 {
        let s2 = sigma * sigma;
        match self {
            RobustLoss::GemanMcClure => r * r / (s2 + r * r),
            RobustLoss::Lorentzian => (1.0 + r * r / (2.0 * s2)).ln(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ψ(r)/r by a central difference of ρ, relative to its value at r = 1.
    fn weight_numeric(loss: RobustLoss, r: f32, sigma: f32) -> f32 {
        let h = 1e-2f32;
        let psi = |r: f32| (loss.rho(r + h, sigma) - loss.rho(r - h, sigma)) / (2.0 * h);
        let psi_over_r = |r: f32| psi(r) / r;
        psi_over_r(r) / psi_over_r(1.0)
    }

    #[test]
    fn weights_are_psi_over_r_of_the_losses() {
        for loss in [RobustLoss::GemanMcClure, RobustLoss::Lorentzian] {
            for r in [0.5f32, 2.0, 5.0, 20.0] {
                let w = loss.weight(r, 4.0) / loss.weight(1.0, 4.0);
                let n = weight_numeric(loss, r, 4.0);
                assert!((w - n).abs() < 2e-3, "{loss:?} r={r}: {w} vs {n}");
            }
            assert_eq!(loss.weight(0.0, 4.0), 1.0);
            assert!(loss.weight(100.0, 4.0) < 0.01);
        }
    }
}
