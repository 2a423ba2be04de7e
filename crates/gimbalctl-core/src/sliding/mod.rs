//! Sliding-mode controllers: SMC, FTSMC, GFTSMC and NNFTSMC, one law with presets, and beyond
//! the paper the same law with an extended state observer (GFTSMC-ESO, NNFTSMC-ESO) and with a
//! super-twisting reaching law (STSMC).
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
//! # Beyond the paper
//! - **Observer** (`observer`): an [`ExtendedStateObserver`](crate::eso) on the nominal model
//!   estimates the total disturbance `z3` of `θ̈ = Ĝ⁻¹ (T_M - Ŵᵀh - Ĥ θ̇) + f`, and `-Ĝ z3` joins
//!   the compensation: `T_M = … + Ŵᵀ h(x2) - Ĝ z3`. The network's torque is part of the
//!   observer's known model, so with both the observer estimates what the network has not
//!   learned. On the exact model with `z3 = f` the reaching law (21) is again exact.
//! - **Super-twisting** (`reaching.super_twisting`; Levant 1993, in the form of Moreno and
//!   Osorio, "Strict Lyapunov functions for the super-twisting algorithm", IEEE TAC 2012): the
//!   reaching law gains `-k1 sig^(1/2)(s) + v`, `v̇ = -k2 sign(s)`, so `ṡ = … - k1 sig^(1/2)(s) + v`
//!   (with `Ψ s` beside it, the linear term of Moreno's generalised form).
//!   Its torque is continuous (the discontinuity is integrated), and for a perturbation of `ṡ`
//!   whose rate is at most `L` it reaches `s = ṡ = 0` in finite time for gains such as
//!   Levant's `k1 = 1.5 √L`, `k2 = 1.1 L`. `v` takes one forward-Euler step a sample and is held
//!   on an axis at the torque limit (conditional integration, against wind-up).
//!
//! # The terminal singularity
//! `d/dt sig^(q/p)(e) = (q/p)|e|^(q/p-1) ė` is unbounded at `e = 0`. Inside `|e| < ε`
//! (`singularity_band`) `sig^(q/p)` is replaced by the quadratic `l1 e + l2 e|e|` with
//! `l1 = (2 - q/p) ε^(q/p-1)`, `l2 = (q/p - 1) ε^(q/p-2)`, which matches value and slope at
//! `|e| = ε` (the usual nonsingular switch to a polynomial). Surface and derivative use the same
//! function, so the reaching law stays exact; at `e = 0` the slope is `l1`, finite.

mod law;
mod terminal;

pub use law::SlidingMode;
pub use terminal::TerminalPower;

use crate::Error;
use crate::controller::TorqueLimit;
use crate::eso::EsoParams;
use crate::math::{Real, Vector3, ensure_non_negative, ensure_positive, lit};
use crate::platform::PlatformParams;
use crate::rbf::RbfParams;
use crate::td::TwoStageParams;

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

/// The reaching law `ṡ = -Ψ s - Φ sig^(n/m)(s) - K sat(s/φ)` (eq. 21 plus a switching term), and
/// beyond the paper the super-twisting term `- k1 sig^(1/2)(s) + v` (module docs).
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
    /// The super-twisting term `-k1 sig^(1/2)(s) + v` (module docs); `None` for the paper's laws.
    pub super_twisting: Option<SuperTwistingParams<T>>,
}

/// The super-twisting term `-k1 sig^(1/2)(s) + v`, `v̇ = -k2 sign(s)` of the reaching law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SuperTwistingParams<T> {
    /// `k1`, (rad/s)^(1/2)/s. Default 45.
    pub root: Vector3<T>,
    /// `k2`, rad/s³. Default 950.
    pub integral: Vector3<T>,
}

impl<T: Real> Default for SuperTwistingParams<T> {
    /// Levant's `k1 = 1.5 √L`, `k2 = 1.1 L` for the paper's plant and disturbance: `d_t =
    /// sin(πt) + 0.1 sin(20πt)` N·m changes at up to 3π N·m/s, over the smallest diagonal entry
    /// of G at the zero pose (JPyy = 1.112e-2 kg·m²) `L ≈ 850` rad/s³: `k1 ≈ 44`, `k2 ≈ 930`,
    /// rounded up.
    fn default() -> Self {
        Self {
            root: Vector3::repeat(lit(45.0)),
            integral: Vector3::repeat(lit(950.0)),
        }
    }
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
    /// Extended state observer whose estimate joins the compensation (module docs); `None`
    /// for the paper's laws.
    pub observer: Option<EsoParams<T>>,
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
                super_twisting: None,
            },
            network: None,
            observer: None,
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

    /// GFTSMC with an extended state observer (module docs) of the default bandwidth.
    pub fn gftsmc_eso() -> Self {
        Self {
            observer: Some(EsoParams::default()),
            ..Self::gftsmc()
        }
    }

    /// NNFTSMC with an extended state observer beside the network.
    pub fn nnftsmc_eso() -> Self {
        Self {
            observer: Some(EsoParams::default()),
            ..Self::nnftsmc()
        }
    }

    /// Super-twisting on GFTSMC's surface (eq. 18 with the paper's α, β): the super-twisting
    /// term with the default gains in place of the paper's power term `Φ sig^(n/m)(s)`, the
    /// paper's linear `Ψ s` kept: `ṡ = -Ψ s - k1 sig^(1/2)(s) + v`, `v̇ = -k2 sign(s)`. Without
    /// `Ψ s` the default gains lose the sine tracking of section 5.2 to gimbal lock on the
    /// stick-slip plant (the integral overshoots while `s` keeps its sign from the start).
    pub fn stsmc() -> Self {
        let base = Self::gftsmc();
        Self {
            reaching: ReachingParams {
                power: Vector3::zeros(),
                super_twisting: Some(SuperTwistingParams::default()),
                ..base.reaching
            },
            ..base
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
        let root = match &r.super_twisting {
            Some(st) => {
                ensure_positive(&st.root, "root_gain")?;
                ensure_non_negative(&st.integral, "integral_gain")?;
                st.root
            }
            None => Vector3::zeros(),
        };
        // With a super-twisting term `root_gain > 0` (checked above) is a reaching law itself.
        if (0..3).any(|i| r.proportional[i] + r.power[i] + r.switching[i] + root[i] <= T::zero()) {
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
        if let Some(observer) = &self.observer {
            observer.validate()?;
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
