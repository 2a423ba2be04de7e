//! The loop's bounds on its signals: what `LoopParams::validate` refuses because a sample would
//! evaluate or record a value past the magnitude limit, and what it accepts and records finite.

mod common;

use common::{default_plant, invalid, loop_params};
use gimbalctl_core::math::{lit, magnitude_limit};
use gimbalctl_core::{
    AxisSignal, ClosedLoop, Pid, PidParams, Real, ReferenceDerivatives, Signal3, SineTerm, Vector3,
    Waveform,
};

/// A reference whose value, rate or acceleration could exceed the magnitude limit L (6.7e153 at
/// f64) is refused when the loop is validated, before a sample records an infinite rate: the
/// bounds are `|offset| + Σ|A|` for the value and `Σ|A|(2πf)^k` for k = 1, 2, inside or outside
/// a window that is not empty. At 10 Hz, A = 1e150 gives an acceleration of at most
/// 1e150·(20π)² = 3.9e153 (accepted); at 100 Hz, 3.9e155 (refused), with value and rate
/// (6.3e152) still within. Every signal's angular frequency must be within L as well, so that
/// `ω·t` and `ω²` stay finite.
#[test]
fn signals_whose_derivatives_could_overflow_are_refused() {
    let always = |w: Waveform<f64>| Signal3::uniform(AxisSignal::always(w));
    let check = |reference: Signal3<f64>, disturbance: Signal3<f64>| {
        loop_params(reference, disturbance).validate()
    };
    let steep = Waveform::sine(1e150, 100.0);
    assert!(check(always(Waveform::sine(1e150, 10.0)), Signal3::zero()).is_ok());
    // The limit itself is within, as for the controllers' inputs.
    let at_limit = always(Waveform::constant(magnitude_limit::<f64>()));
    assert!(check(at_limit, at_limit).is_ok());
    // An empty window (start after end) holds nothing.
    let empty = Signal3::uniform(AxisSignal::windowed(Waveform::zero(), steep, 2.0, 1.0));
    assert!(check(empty, Signal3::zero()).is_ok());
    let crest = SineTerm {
        amplitude: 5e153,
        frequency: 0.0,
        phase: core::f64::consts::FRAC_PI_2,
    };
    let refused = [
        always(steep),
        always(Waveform::sine(1e153, 10.0)),
        // The value 5e153 + 5e153 at every time.
        always(Waveform::constant(5e153).with_term(0, crest)),
        Signal3::uniform(AxisSignal::windowed(Waveform::zero(), steep, 1.0, 2.0)),
    ];
    for reference in refused {
        assert_eq!(invalid(check(reference, Signal3::zero())), "reference");
    }
    // A term of zero amplitude counts nothing, and does not hide a steep one.
    let silent = Waveform::zero().with_term(1, SineTerm::new(0.0, 1e100));
    assert!(check(always(silent), Signal3::zero()).is_ok());
    let hidden = silent.with_term(0, SineTerm::new(1e150, 100.0));
    assert_eq!(invalid(check(always(hidden), Signal3::zero())), "reference");
    // The disturbance is evaluated, not differentiated: a fast one is fine, a huge one is not.
    assert!(check(Signal3::zero(), always(Waveform::sine(1e150, 1e3))).is_ok());
    let huge = always(Waveform::constant(1e308).with_term(0, SineTerm::new(1e308, 1.0)));
    assert_eq!(invalid(check(Signal3::zero(), huge)), "disturbance");
    // An angular frequency of exactly L is within; the next float above it is not.
    let at_limit = magnitude_limit::<f64>() / core::f64::consts::TAU;
    assert_eq!(at_limit * core::f64::consts::TAU, magnitude_limit::<f64>());
    let silent_at =
        |frequency: f64| always(Waveform::zero().with_term(0, SineTerm::new(0.0, frequency)));
    assert!(check(silent_at(at_limit), silent_at(at_limit)).is_ok());
    let past = silent_at(f64::from_bits(at_limit.to_bits() + 1));
    assert_eq!(invalid(check(past, Signal3::zero())), "reference");
    // An angular frequency past L, even with a tiny amplitude or none, on either signal.
    for fast in [SineTerm::new(1e-200, 1e160), SineTerm::new(0.0, 1e308)] {
        let fast = always(Waveform::zero().with_term(0, fast));
        assert_eq!(invalid(check(fast, Signal3::zero())), "reference");
        assert_eq!(invalid(check(Signal3::zero(), fast)), "disturbance");
    }
}

/// What the checks promise: a reference with a zero-amplitude term at 1e100 Hz, given to the
/// controller with its exact derivatives, is recorded with the sine's own rate and a finite
/// acceleration, at f64 and (1e15 Hz) at f32.
#[test]
fn an_accepted_reference_is_recorded_finite() {
    fn first_sample_is_finite<T: Real>(frequency: f64) {
        let silent = Waveform::sine(T::one(), lit(0.5))
            .with_term(1, SineTerm::new(T::zero(), lit(frequency)));
        let mut params = loop_params(
            Signal3::uniform(AxisSignal::always(silent)),
            Signal3::zero(),
        );
        params.reference_derivatives = ReferenceDerivatives::Exact;
        let pid = Pid::new(PidParams::default()).expect("valid PID");
        let mut closed_loop = ClosedLoop::new(default_plant(), pid, params).expect("valid loop");
        let sample = closed_loop.step().expect("a sample");
        // d/dt sin(πt) at t = 0 is π.
        assert_eq!(sample.reference_rate, Vector3::repeat(T::pi()));
        assert!(
            sample
                .output
                .reference_acceleration
                .iter()
                .all(|v| v.is_finite())
        );
    }
    first_sample_is_finite::<f64>(1e100);
    first_sample_is_finite::<f32>(1e15);
}
