//! Sliding-mode controllers: SMC, FTSMC, GFTSMC and NNFTSMC, one law with presets.
//!
//! With `e = x1 - xd`, `ė = x2 - ẋd` (eq. 17), the surface is (eq. 18)
//! `s = ė + α e + β sig^(q/p)(e)`; `β = 0` gives the linear SMC surface, `α = 0` the fast terminal
//! surface of eq. (11). The torque (eq. 34, signs restored; docs/readings.md) is
//! `T_M = B̂⁻¹ (ẍd - Â x2 - α ė - β d/dt sig^(q/p)(e) - Ψ s - Φ sig^(n/m)(s) - K sat(s/φ)) + Ŵᵀ h(x2)`
//! on the controller's own nominal model (`Â`, `B̂`), so that on the exact model with exact friction
//! compensation `ṡ = -Ψ s - Φ sig^(n/m)(s)` (eq. 21). The `K sat(s/φ)` switching term is the
//! classical SMC reaching term (zero for the paper's GFTSMC/NNFTSMC) and `Ŵᵀh` the RBF
//! compensation of eqs. (30)-(34) (NNFTSMC only).
//!
//! # The terminal singularity
//! `d/dt sig^(q/p)(e) = (q/p)|e|^(q/p-1) ė` is unbounded at `e = 0`. Inside `|e| < ε`
//! (`singularity_band`) `sig^(q/p)` is replaced by the quadratic `l1 e + l2 e|e|` with
//! `l1 = (2 - q/p) ε^(q/p-1)`, `l2 = (q/p - 1) ε^(q/p-2)`, which matches value and slope at
//! `|e| = ε` (the usual nonsingular switch to a polynomial). Surface and derivative use the same
//! function, so the reaching law stays exact; at `e = 0` the slope is `l1`, finite.

use crate::Error;
use crate::controller::{
    ControlOutput, Controller, Measurement, Reference, TorqueLimit, check_inputs,
};
use crate::math::{Real, Vector3, ensure_non_negative, lit, sat, sig, sign};
use crate::platform::PlatformParams;
use crate::rbf::{RbfNetwork, RbfParams};
use crate::td::{TwoStageDifferentiator, TwoStageParams};

/// The sliding surface `s = ė + α e + β sig^(q/p)(e)` (eq. 18).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceParams<T> {
    /// `α = diag(...)`, 1/s. Paper: `diag(1.43, 3.20, 5.48)`.
    pub linear: Vector3<T>,
    /// `β = diag(...)`, rad^(1-q/p)/s. Paper: `diag(1.95, 1.90, 2.02)`.
    pub terminal: Vector3<T>,
    /// Numerator `q` of the terminal exponent (odd, `0 < q < p`). Paper: 5.
    pub q: u32,
    /// Denominator `p` (odd). Paper: 9.
    pub p: u32,
    /// Half-width `ε` of the band around `e = 0` where the terminal term is regularised, rad
    /// (module docs). Default 1e-3.
    pub singularity_band: T,
}

/// The reaching law `ṡ = -Ψ s - Φ sig^(n/m)(s) - K sat(s/φ)` (eq. 21 plus a switching term).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachingParams<T> {
    /// `Ψ = diag(...)`, 1/s. Paper: `diag(45.65, 33.78, 11.81)`.
    pub proportional: Vector3<T>,
    /// `Φ = diag(...)`. Paper: `diag(1.34, 1.36, 2.23)`.
    pub power: Vector3<T>,
    /// Numerator `n` of the reaching exponent (odd, `0 < n < m`). Paper: 1.
    pub n: u32,
    /// Denominator `m` (odd, `m + n` even). Paper: 5.
    pub m: u32,
    /// Switching gain `K`, rad/s². Zero for the paper's law.
    pub switching: Vector3<T>,
    /// Boundary layer `φ` of the switching term, rad/s; 0 uses `sign(s)`. Default 0.
    pub boundary_layer: T,
}

/// Which desired angle the error `e` is formed with (an open reading, docs/readings.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ErrorReference {
    /// `e = x1 - xd`, the reference itself (eq. 17). Default.
    #[default]
    Signal,
    /// `e = x1 - xd1`, the differentiator's tracked angle, consistent in time with its `ẋd`.
    Differentiator,
}

/// Everything that defines one sliding-mode controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlidingModeParams<T, const N: usize = 7> {
    /// Sliding surface.
    pub surface: SurfaceParams<T>,
    /// Reaching law.
    pub reaching: ReachingParams<T>,
    /// RBF friction estimator; `None` for SMC, FTSMC and GFTSMC.
    pub network: Option<RbfParams<T, N>>,
    /// The controller's own nominal platform model (may differ from the plant's).
    pub nominal: PlatformParams<T>,
    /// Differentiator that supplies `ẋd`, `ẍd` when the reference does not.
    pub differentiator: TwoStageParams<T>,
    /// Which angle `e` is formed with.
    pub error_reference: ErrorReference,
    /// Symmetric torque limit. Default none.
    pub torque_limit: TorqueLimit<T>,
}

impl<T: Real, const N: usize> SlidingModeParams<T, N> {
    /// GFTSMC with the paper's gains of section 5 (no network): the ablation of NNFTSMC.
    pub fn gftsmc() -> Self {
        Self {
            surface: SurfaceParams {
                linear: Vector3::new(lit(1.43), lit(3.20), lit(5.48)),
                terminal: Vector3::new(lit(1.95), lit(1.90), lit(2.02)),
                q: 5,
                p: 9,
                singularity_band: lit(1e-3),
            },
            reaching: ReachingParams {
                proportional: Vector3::new(lit(45.65), lit(33.78), lit(11.81)),
                power: Vector3::new(lit(1.34), lit(1.36), lit(2.23)),
                n: 1,
                m: 5,
                switching: Vector3::zeros(),
                boundary_layer: T::zero(),
            },
            network: None,
            nominal: PlatformParams::default(),
            differentiator: TwoStageParams::default(),
            error_reference: ErrorReference::Signal,
            torque_limit: TorqueLimit::none(),
        }
    }

    /// NNFTSMC with the paper's gains and network of section 5.
    pub fn nnftsmc() -> Self {
        Self {
            network: Some(RbfParams::default()),
            ..Self::gftsmc()
        }
    }

    /// Classical SMC: `s = ė + c e`, reaching `ṡ = -K sat(s/φ)` (`φ = 0`: `sign`).
    pub fn smc(c: Vector3<T>, switching: Vector3<T>, boundary_layer: T) -> Self {
        let base = Self::gftsmc();
        Self {
            surface: SurfaceParams {
                linear: c,
                terminal: Vector3::zeros(),
                ..base.surface
            },
            reaching: ReachingParams {
                proportional: Vector3::zeros(),
                power: Vector3::zeros(),
                switching,
                boundary_layer,
                ..base.reaching
            },
            ..base
        }
    }

    /// FTSMC: the fast terminal surface of eq. (11), `s = ė + β sig^(q/p)(e)`, with the same
    /// switching reaching law as [`SlidingModeParams::smc`].
    pub fn ftsmc(beta: Vector3<T>, switching: Vector3<T>, boundary_layer: T) -> Self {
        let smc = Self::smc(Vector3::zeros(), switching, boundary_layer);
        Self {
            surface: SurfaceParams {
                terminal: beta,
                ..smc.surface
            },
            ..smc
        }
    }

    /// Checks the paper's constraints with errors that name the parameter: `p > q > 0` odd,
    /// `m > n > 0` odd with `m + n` even, non-negative gains with a stable surface
    /// (`α_i + β_i > 0`) and a reaching law on every axis, `ε > 0` with finite band constants
    /// `l1`, `l2` (module docs; a tiny `f32` band overflows `l2`), `φ ≥ 0`, and the sub-parts.
    pub fn validate(&self) -> Result<(), Error> {
        let s = &self.surface;
        let r = &self.reaching;
        let odd = |v: u32| v % 2 == 1;
        if !(odd(s.q) && odd(s.p) && s.p > s.q) {
            return Err(Error::invalid("p, q", "odd with p > q > 0"));
        }
        // m + n checked: u32::MAX + 1 would panic in a debug build and wrap in a release one.
        let Some(sum) = r.m.checked_add(r.n) else {
            return Err(Error::invalid("m, n", "m + n <= u32::MAX"));
        };
        if !(odd(r.n) && odd(r.m) && r.m > r.n && sum % 2 == 0) {
            return Err(Error::invalid("m, n", "odd with m > n > 0 and m + n even"));
        }
        ensure_non_negative(&s.linear, "alpha")?;
        ensure_non_negative(&s.terminal, "beta")?;
        ensure_non_negative(&r.proportional, "psi")?;
        ensure_non_negative(&r.power, "phi")?;
        ensure_non_negative(&r.switching, "switching")?;
        if (0..3).any(|i| s.linear[i] + s.terminal[i] <= T::zero()) {
            return Err(Error::invalid(
                "alpha, beta",
                "alpha + beta > 0 on every axis",
            ));
        }
        if (0..3).any(|i| r.proportional[i] + r.power[i] + r.switching[i] <= T::zero()) {
            return Err(Error::invalid(
                "psi, phi, switching",
                "psi + phi + switching > 0 on every axis",
            ));
        }
        if !(s.singularity_band.is_finite() && s.singularity_band > T::zero()) {
            return Err(Error::invalid("singularity_band", "finite and > 0"));
        }
        self.terminal_power()?;
        if !(r.boundary_layer.is_finite() && r.boundary_layer >= T::zero()) {
            return Err(Error::invalid("boundary_layer", "finite and >= 0"));
        }
        if let Some(network) = &self.network {
            network.validate()?;
        }
        self.nominal.validate()?;
        self.differentiator.validate()?;
        self.torque_limit.validate()
    }

    /// The regularised `sig^(q/p)` of the surface, with its band constants checked finite.
    fn terminal_power(&self) -> Result<TerminalPower<T>, Error> {
        let s = &self.surface;
        let terminal = TerminalPower::new(lit(f64::from(s.q) / f64::from(s.p)), s.singularity_band);
        if terminal.l1.is_finite() && terminal.l2.is_finite() {
            Ok(terminal)
        } else {
            Err(Error::invalid(
                "singularity_band",
                "large enough that l1, l2 of the band are finite",
            ))
        }
    }
}

impl<T: Real, const N: usize> Default for SlidingModeParams<T, N> {
    /// [`SlidingModeParams::nnftsmc`]: the paper's controller.
    fn default() -> Self {
        Self::nnftsmc()
    }
}

/// `sig^r(e)` regularised inside `|e| < ε` (module docs), with its constants computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerminalPower<T> {
    exponent: T,
    band: T,
    l1: T,
    l2: T,
}

impl<T: Real> TerminalPower<T> {
    /// The function for exponent `r = q/p` and band half-width `ε > 0`.
    pub fn new(exponent: T, band: T) -> Self {
        let two: T = lit(2.0);
        Self {
            exponent,
            band,
            l1: (two - exponent) * band.powf(exponent - T::one()),
            l2: (exponent - T::one()) * band.powf(exponent - two),
        }
    }

    /// Value and slope at `e`.
    pub fn eval(&self, e: T) -> (T, T) {
        let magnitude = e.abs();
        if magnitude >= self.band {
            // One power serves both: |e|^(r-1) = |e|^r / |e| (|e| ≥ ε > 0 here).
            let power = magnitude.powf(self.exponent);
            (power * sign(e), self.exponent * power / magnitude)
        } else {
            let two: T = lit(2.0);
            (
                self.l1 * e + self.l2 * e * magnitude,
                self.l1 + two * self.l2 * magnitude,
            )
        }
    }
}

/// State of a sliding-mode controller: its network weights and its differentiator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlidingMode<T: Real, const N: usize = 7> {
    params: SlidingModeParams<T, N>,
    terminal: TerminalPower<T>,
    reaching_exponent: T,
    network: Option<RbfNetwork<T, N>>,
    differentiator: TwoStageDifferentiator<T>,
}

impl<T: Real, const N: usize> SlidingMode<T, N> {
    /// A controller after validating `params`.
    pub fn new(params: SlidingModeParams<T, N>) -> Result<Self, Error> {
        params.validate()?;
        let network = params.network.map(RbfNetwork::new).transpose()?;
        let differentiator = TwoStageDifferentiator::new(params.differentiator)?;
        let rl = &params.reaching;
        Ok(Self {
            params,
            terminal: params.terminal_power()?,
            reaching_exponent: lit(f64::from(rl.n) / f64::from(rl.m)),
            network,
            differentiator,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &SlidingModeParams<T, N> {
        &self.params
    }

    /// The network, if any.
    pub fn network(&self) -> Option<&RbfNetwork<T, N>> {
        self.network.as_ref()
    }
}

impl<T: Real, const N: usize> Controller<T> for SlidingMode<T, N> {
    /// One sample. The network is evaluated with the current weights, then adapted by one
    /// forward-Euler step of eq. (33) (from `Ŵ(0)` = `initial_weights`); the columns of
    /// saturated axes are frozen. The differentiator is stepped on a copy and the weights adapted
    /// last (an adaptation that fails leaves them unchanged), so a failed update changes nothing.
    fn update(
        &mut self,
        measurement: &Measurement<T>,
        reference: &Reference<T>,
        dt: T,
    ) -> Result<ControlOutput<T>, Error> {
        check_inputs(measurement, reference, dt)?;
        let p = &self.params;
        let frame = p.nominal.frame(&measurement.angles, &measurement.rates)?;
        let mut differentiator = self.differentiator;
        let used = differentiator.complete(reference, dt)?;
        let (derived, rate_d, accel_d) = (used.derived, used.rate, used.acceleration);
        let angle_d = match (p.error_reference, derived) {
            (ErrorReference::Differentiator, Some(d)) => d.value,
            _ => reference.angles,
        };

        let (sf, rl) = (&p.surface, &p.reaching);
        let e = measurement.angles - angle_d;
        let e_dot = measurement.rates - rate_d;
        let mut surface = Vector3::zeros();
        let mut model_accel = Vector3::zeros();
        let mut reach_accel = Vector3::zeros();
        // A x2 = -G⁻¹ H x2 (eq. 10).
        let a_x2 = -frame.solve(&(frame.h * measurement.rates));
        for i in 0..3 {
            let (power, slope) = self.terminal.eval(e[i]);
            let s = e_dot[i] + sf.linear[i] * e[i] + sf.terminal[i] * power;
            surface[i] = s;
            model_accel[i] =
                accel_d[i] - a_x2[i] - sf.linear[i] * e_dot[i] - sf.terminal[i] * slope * e_dot[i];
            let switch = if rl.boundary_layer > T::zero() {
                sat(s / rl.boundary_layer)
            } else {
                sign(s)
            };
            reach_accel[i] = -rl.proportional[i] * s
                - rl.power[i] * sig(s, self.reaching_exponent)
                - rl.switching[i] * switch;
        }
        let equivalent = frame.g * model_accel;
        let reaching = frame.g * reach_accel;
        let basis = self
            .network
            .as_ref()
            .map(|net| net.basis(&measurement.rates));
        let compensation = match (&self.network, &basis) {
            (Some(net), Some(h)) => net.estimate(h),
            _ => Vector3::zeros(),
        };
        let (torque, saturated) = p.torque_limit.apply(equivalent + reaching + compensation);
        let output = ControlOutput {
            torque,
            surface,
            equivalent,
            reaching,
            compensation,
            reference_rate: rate_d,
            reference_acceleration: accel_d,
            saturated,
            ..ControlOutput::zero()
        };
        output.check()?;
        // `adapt` leaves the weights as they were when it fails, and is the last step that can.
        if let (Some(net), Some(h)) = (&mut self.network, &basis) {
            net.adapt(h, &frame.solve_transposed(&surface), dt, saturated)?;
        }
        self.differentiator = differentiator;
        Ok(output)
    }

    fn reset(&mut self) {
        if let Some(net) = &mut self.network {
            net.reset();
        }
        self.differentiator.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regularised_terminal_power_is_c1_at_the_band_edge() {
        let (r, eps) = (5.0f64 / 9.0, 1e-3);
        let terminal = TerminalPower::new(r, eps);
        for sign in [1.0, -1.0] {
            let edge = sign * eps;
            let (outside, outside_slope) = terminal.eval(edge);
            let (inside, inside_slope) = terminal.eval(edge * (1.0 - 1e-12));
            // sig^r(ε) = ε^r = 0.02154...; slope r ε^(r-1) = 12.0 (both matched from inside).
            assert!((outside - sign * eps.powf(r)).abs() < 1e-15);
            assert!((outside_slope - r * eps.powf(r - 1.0)).abs() < 1e-9);
            assert!((inside - outside).abs() < 1e-12);
            assert!((inside_slope - outside_slope).abs() < 1e-6);
        }
        // At e = 0 the slope is l1 = (2 - r) ε^(r-1) = (13/9)·21.54 = 31.1, finite.
        let (value, slope) = terminal.eval(0.0);
        assert_eq!(value, 0.0);
        assert!((slope - (2.0 - r) * eps.powf(r - 1.0)).abs() < 1e-9);
    }

    #[test]
    fn torque_is_finite_at_zero_error_with_nonzero_rate() {
        let mut controller = SlidingMode::<f64, 7>::new(SlidingModeParams::nnftsmc()).unwrap();
        let measured = Measurement {
            angles: Vector3::zeros(),
            rates: Vector3::new(1.0, -1.0, 0.5),
        };
        let reference =
            Reference::with_derivatives(Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        let out = controller.update(&measured, &reference, 1e-3).unwrap();
        assert!(out.torque.iter().all(|t| t.is_finite()));
        // e = 0 exactly: s = ė.
        assert_eq!(out.surface, measured.rates);
    }
}
