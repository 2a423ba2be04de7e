//! One sample of the sliding-mode law (module docs of [`crate::sliding`]).

use super::{ErrorReference, SlidingModeParams, TerminalPower};
use crate::Error;
use crate::controller::{ControlOutput, Controller, Measurement, Reference, check_inputs};
use crate::eso::ExtendedStateObserver;
use crate::math::{Real, Vector3, all_finite, lit, sat, sig, sign};
use crate::rbf::RbfNetwork;
use crate::td::TwoStageDifferentiator;

/// State of a sliding-mode controller: its network weights, its observer, the super-twisting
/// integral and its differentiator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlidingMode<T: Real, const N: usize = 7> {
    params: SlidingModeParams<T, N>,
    terminal: TerminalPower<T>,
    reaching_exponent: T,
    network: Option<RbfNetwork<T, N>>,
    observer: Option<ExtendedStateObserver<T>>,
    /// `v` of the super-twisting term, rad/s² (zero without one).
    twisting: Vector3<T>,
    differentiator: TwoStageDifferentiator<T>,
}

impl<T: Real, const N: usize> SlidingMode<T, N> {
    /// A controller after validating `params`.
    pub fn new(params: SlidingModeParams<T, N>) -> Result<Self, Error> {
        params.validate()?;
        let network = params.network.map(RbfNetwork::new).transpose()?;
        let observer = params
            .observer
            .map(ExtendedStateObserver::new)
            .transpose()?;
        let differentiator = TwoStageDifferentiator::new(params.differentiator)?;
        let rl = &params.reaching;
        Ok(Self {
            params,
            terminal: params.terminal_power()?,
            reaching_exponent: lit(f64::from(rl.n) / f64::from(rl.m)),
            network,
            observer,
            twisting: Vector3::zeros(),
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

    /// The extended state observer, if any.
    pub fn observer(&self) -> Option<&ExtendedStateObserver<T>> {
        self.observer.as_ref()
    }

    /// The super-twisting integral `v`, rad/s² (zero without a super-twisting term).
    pub fn twisting_integral(&self) -> &Vector3<T> {
        &self.twisting
    }
}

impl<T: Real, const N: usize> Controller<T> for SlidingMode<T, N> {
    /// One sample. The network is evaluated with the current weights, then adapted by one
    /// forward-Euler step of eq. (33) (from `Ŵ(0)` = `initial_weights`); the columns of
    /// saturated axes are frozen. The observer is corrected with the sample's angles before the
    /// law reads it and predicted with the torque applied, less the network's part (which the
    /// observer's known model includes, so the two do not compensate the same friction twice).
    /// The super-twisting integral takes one forward-Euler step, held on saturated axes. The
    /// differentiator and the observer are stepped on copies and the weights adapted last (an
    /// adaptation that fails leaves them unchanged), so a failed update changes nothing.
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
        let mut observer = None;
        if let Some(mut o) = self.observer {
            if !o.started() {
                o.start(&measurement.angles, &measurement.rates)?;
            }
            o.correct(&measurement.angles, dt)?;
            observer = Some(o);
        }

        let (sf, rl) = (&p.surface, &p.reaching);
        let e = measurement.angles - angle_d;
        let e_dot = measurement.rates - rate_d;
        let mut surface = Vector3::zeros();
        let mut model_accel = Vector3::zeros();
        let mut reach_accel = Vector3::zeros();
        // A x2 = -G⁻¹ H x2 (eq. 10).
        let h_rates = frame.h * measurement.rates;
        let a_x2 = -frame.solve(&h_rates);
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
            if let Some(st) = &rl.super_twisting {
                reach_accel[i] += self.twisting[i] - st.root[i] * s.abs().sqrt() * sign(s);
            }
        }
        let equivalent = frame.g * model_accel;
        let reaching = frame.g * reach_accel;
        let basis = self
            .network
            .as_ref()
            .map(|net| net.basis(&measurement.rates));
        let learned = match (&self.network, &basis) {
            (Some(net), Some(h)) => net.estimate(h),
            _ => Vector3::zeros(),
        };
        let compensation = match &observer {
            Some(o) => learned - frame.g * o.state().disturbance,
            None => learned,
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
        if let Some(o) = &mut observer {
            o.predict(&frame.solve(&(torque - learned - h_rates)), dt)?;
        }
        let mut twisting = self.twisting;
        if let Some(st) = &rl.super_twisting {
            for i in (0..3).filter(|&i| !saturated[i]) {
                twisting[i] -= st.integral[i] * sign(surface[i]) * dt;
            }
            if !all_finite(&twisting) {
                return Err(Error::NonFinite {
                    name: "super-twisting integral",
                });
            }
        }
        // `adapt` leaves the weights as they were when it fails, and is the last step that can.
        if let (Some(net), Some(h)) = (&mut self.network, &basis) {
            net.adapt(h, &frame.solve_transposed(&surface), dt, saturated)?;
        }
        self.observer = observer;
        self.twisting = twisting;
        self.differentiator = differentiator;
        Ok(output)
    }

    fn reset(&mut self) {
        if let Some(net) = &mut self.network {
            net.reset();
        }
        if let Some(o) = &mut self.observer {
            o.reset();
        }
        self.twisting = Vector3::zeros();
        self.differentiator.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::Measurement;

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

    /// The two steps beyond the paper that can fail after the torque is known leave the
    /// controller as it was: the observer's prediction, when the known acceleration is out of
    /// range (rates of 6e153 rad/s, just within what a controller accepts, make `Ψ s` about
    /// 3e155 rad/s², finite but out of range), and the super-twisting integral, when `k2 dt`
    /// overflows.
    #[test]
    fn a_failed_observer_or_twisting_step_changes_nothing() {
        let mut observed = SlidingMode::<f64, 7>::new(SlidingModeParams::gftsmc_eso()).unwrap();
        let mut twisting = SlidingModeParams::<f64, 7>::stsmc();
        if let Some(st) = &mut twisting.reaching.super_twisting {
            st.integral = Vector3::repeat(f64::MAX);
        }
        let mut twisting = SlidingMode::new(twisting).unwrap();
        let reference = Reference::angles(Vector3::new(0.1, 0.0, -0.1));
        let calm = Measurement {
            angles: Vector3::zeros(),
            rates: Vector3::zeros(),
        };
        for controller in [&mut observed, &mut twisting] {
            controller.update(&calm, &reference, 1e-3).unwrap();
        }
        assert!(observed.observer().is_some_and(|o| o.started()));
        let (before_observed, before_twisting) = (observed, twisting);
        let spinning = Measurement {
            angles: Vector3::zeros(),
            rates: Vector3::repeat(6e153),
        };
        assert!(observed.update(&spinning, &reference, 1e-3).is_err());
        assert_eq!(observed, before_observed);
        assert_eq!(
            twisting.update(&calm, &reference, 1.0),
            Err(Error::NonFinite {
                name: "super-twisting integral"
            })
        );
        assert_eq!(twisting, before_twisting);
        assert_eq!(
            *twisting.twisting_integral(),
            *before_twisting.twisting_integral()
        );
    }
}
