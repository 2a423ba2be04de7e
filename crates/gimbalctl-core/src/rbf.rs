//! RBF neural-network friction estimator, eqs. (30)-(34).
//!
//! `h_j(x) = exp(-‖x - c_j‖² / (2 b_j²))` (eq. 31) on the platform rates `x = x2`; the estimate is
//! `δ̂ = Ŵᵀ h(x)` (eq. 32) with `Ŵ` of size `N × 3`. The adaptive law (eq. 33) is
//! `Ŵ̇ = -h(x) sᵀ B Γ`: with `W̃ = Ŵ - W*` and `L = ½ sᵀs + ½ tr(W̃ Γ⁻¹ W̃ᵀ)` (eq. 35), the term
//! `sᵀ B W̃ᵀ h = tr(h sᵀ B W̃ᵀ)` of L̇ (eq. 37) cancels only with this minus sign; the printed law
//! (no sign, one was lost in extraction) makes the closed loop diverge (docs/readings.md).

use nalgebra::{SMatrix, SVector};

use crate::Error;
use crate::math::{
    Real, Vector3, all_finite, ensure_positive, has_finite_reciprocal, lit, magnitude_limit,
    saturate,
};

/// Parameters of the network and its adaptation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RbfParams<T, const N: usize> {
    /// Centres `c_j`, one column per neuron over the three rate inputs (rad/s). Default: the
    /// paper's `c_j = -4.5 : 1.5 : 4.5` on each input for N = 7, evenly spread over the same
    /// span for other N.
    pub centres: SMatrix<T, 3, N>,
    /// Widths `b_j` (rad/s). Default 4 (section 5).
    pub widths: SVector<T, N>,
    /// Adaptation gain `Γ = diag(...)`. Default `diag(0.02, 0.01, 0.02)` (section 5).
    pub gain: Vector3<T>,
    /// σ-modification leakage (1/s): adds `-σ Ŵ` to the adaptive law against weight drift.
    /// Default 0 (off, the paper's law).
    pub leakage: T,
    /// Projection bound on the Frobenius norm of `Ŵ` (N·m); 0 disables it. Default 0 (off).
    pub weight_bound: T,
    /// `Ŵ(0)`, N·m (the paper does not say). Default zero: no friction assumed before learning.
    pub initial_weights: SMatrix<T, N, 3>,
}

impl<T: Real, const N: usize> Default for RbfParams<T, N> {
    fn default() -> Self {
        let span = lit::<T>(4.5);
        let centres = SMatrix::from_fn(|_, j| {
            if N == 1 {
                T::zero()
            } else {
                -span + span * lit(2.0 * j as f64 / (N - 1) as f64)
            }
        });
        Self {
            centres,
            widths: SVector::repeat(lit(4.0)),
            gain: Vector3::new(lit(0.02), lit(0.01), lit(0.02)),
            leakage: T::zero(),
            weight_bound: T::zero(),
            initial_weights: SMatrix::zeros(),
        }
    }
}

impl<T: Real, const N: usize> RbfParams<T, N> {
    /// Checks finite centres, positive widths and gains, and non-negative leakage and bound, and
    /// that the constants derived from them are finite: `2 b_j²` and its reciprocal (the basis
    /// divides by it; a tiny `f32` width would make it 0 and `h_j` NaN at `x = c_j`), initial
    /// weights and leakage within [`magnitude_limit`] (the weights saturate there, and `σ Ŵ` of
    /// saturated weights must stay finite).
    pub fn validate(&self) -> Result<(), Error> {
        if N == 0 {
            return Err(Error::invalid("neurons", ">= 1"));
        }
        if !self.centres.iter().all(|c| c.is_finite()) {
            return Err(Error::invalid("centres", "finite"));
        }
        let limit = magnitude_limit::<T>();
        if !self.initial_weights.iter().all(|w| w.abs() <= limit) {
            return Err(Error::invalid(
                "initial_weights",
                "finite and within the magnitude limit",
            ));
        }
        ensure_positive(&self.widths, "widths")?;
        if !self
            .widths
            .iter()
            .all(|b| has_finite_reciprocal(lit::<T>(2.0) * *b * *b))
        {
            return Err(Error::invalid(
                "widths",
                "> 0 with 2 widths² and its reciprocal finite",
            ));
        }
        ensure_positive(&self.gain, "gain")?;
        for (value, name) in [
            (self.leakage, "leakage"),
            (self.weight_bound, "weight_bound"),
        ] {
            if !(value.is_finite() && value >= T::zero()) {
                return Err(Error::invalid(name, "finite and >= 0"));
            }
        }
        if self.leakage > limit {
            return Err(Error::invalid("leakage", "within the magnitude limit"));
        }
        Ok(())
    }
}

/// The network: parameters and adapted weights `Ŵ` (N × 3, starting at `initial_weights`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RbfNetwork<T, const N: usize> {
    params: RbfParams<T, N>,
    weights: SMatrix<T, N, 3>,
}

impl<T: Real, const N: usize> RbfNetwork<T, N> {
    /// A network at `initial_weights` after validating `params`.
    pub fn new(params: RbfParams<T, N>) -> Result<Self, Error> {
        params.validate()?;
        Ok(Self {
            params,
            weights: params.initial_weights,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &RbfParams<T, N> {
        &self.params
    }

    /// The current weights `Ŵ`.
    pub fn weights(&self) -> &SMatrix<T, N, 3> {
        &self.weights
    }

    /// Back to `initial_weights`.
    pub fn reset(&mut self) {
        self.weights = self.params.initial_weights;
    }

    /// Gaussian basis `h(x)` of eq. (31).
    pub fn basis(&self, input: &Vector3<T>) -> SVector<T, N> {
        SVector::from_fn(|j, _| {
            let distance2 = (input - self.params.centres.column(j)).norm_squared();
            let b = self.params.widths[j];
            (-distance2 / (lit::<T>(2.0) * b * b)).exp()
        })
    }

    /// Estimate `δ̂ = Ŵᵀ h` of eq. (32), N·m.
    pub fn estimate(&self, basis: &SVector<T, N>) -> Vector3<T> {
        self.weights.tr_mul(basis)
    }

    /// One forward-Euler step of the adaptive law over `dt`:
    /// `Ŵ ← Ŵ + dt (-h sᵀ B Γ - σ Ŵ)`, then projection onto `‖Ŵ‖_F ≤ weight_bound` if set.
    /// `surface_b` is `Bᵀ s` (the transpose of the row `sᵀ B`). Columns of axes with `frozen[k]`
    /// (torque saturated) do not adapt, so they cannot wind up.
    ///
    /// Each weight saturates at `±`[`magnitude_limit`] (reached only after absurd inputs), so the
    /// weights stay finite. A step or a result that is not finite returns
    /// [`Error::NonFinite`] (`"weights"`) and leaves the weights unchanged.
    pub fn adapt(
        &mut self,
        basis: &SVector<T, N>,
        surface_b: &Vector3<T>,
        dt: T,
        frozen: [bool; 3],
    ) -> Result<(), Error> {
        let row = surface_b.component_mul(&self.params.gain).transpose();
        let step = -(basis * row) - self.weights * self.params.leakage;
        let mut weights = self.weights;
        for k in 0..3 {
            if !frozen[k] {
                let updated = weights.column(k) + step.column(k) * dt;
                weights.set_column(k, &updated);
            }
        }
        if !(all_finite(&step) && all_finite(&weights)) {
            return Err(Error::NonFinite { name: "weights" });
        }
        let mut weights = saturate(weights);
        let bound = self.params.weight_bound;
        if bound > T::zero() {
            let mut norm = weights.norm();
            if !norm.is_finite() {
                // The squares overflowed (weights near the magnitude limit): the same norm scaled.
                let scale = weights.amax();
                norm = (weights / scale).norm() * scale;
            }
            if norm > bound {
                weights *= bound / norm;
            }
        }
        self.weights = weights;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_hand_value_and_initial_weights() {
        let params = RbfParams::<f64, 7> {
            initial_weights: SMatrix::repeat(0.5),
            ..Default::default()
        };
        let mut net = RbfNetwork::new(params).unwrap();
        // At zero rates: h_j = exp(-3 c_j² / 32), e.g. h_4 = 1 (c = 0), h_1 = exp(-60.75/32).
        let h = net.basis(&Vector3::zeros());
        assert!((h[3] - 1.0).abs() < 1e-15);
        assert!((h[0] - (-60.75f64 / 32.0).exp()).abs() < 1e-15);
        let start = net.estimate(&h);
        assert!((start.x - 0.5 * h.sum()).abs() < 1e-12);
        net.adapt(&h, &Vector3::new(1.0, 0.0, 0.0), 1e-3, [false; 3])
            .unwrap();
        assert!(
            net.estimate(&h).x < start.x,
            "s > 0 lowers the estimate (eq. 33)"
        );
        net.reset();
        assert_eq!(net.estimate(&h), start);
    }
}
