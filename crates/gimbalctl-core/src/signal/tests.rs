//! Tests of the signals that reach inside the module (uniformity, the derivative bound).

use super::*;
use core::f64::consts::{FRAC_PI_2, PI};

/// A signal is uniform only when all three axes agree; one odd axis out of three makes it
/// per-axis, and the prepared signal then gives each axis its own closed form
/// `ω^k sin(ωt + kπ/2)` (ω = π on the common axes, 4π on the odd one).
#[test]
fn one_odd_axis_makes_a_signal_per_axis() {
    let slow = AxisSignal::always(Waveform::sine(1.0_f64, 0.5));
    let fast = AxisSignal::always(Waveform::sine(1.0, 2.0));
    assert!(Signal3::uniform(slow).is_uniform());
    let t = 0.3;
    for odd in 0..3 {
        let mut axes = [slow; 3];
        axes[odd] = fast;
        let signal = Signal3 { axes };
        assert!(!signal.is_uniform(), "axis {odd} differs");
        let prepared = PreparedSignal::new(signal);
        for order in 0..3 {
            let expected = Vector3::from_fn(|i, _| {
                let w = if i == odd { 4.0 * PI } else { PI };
                w.powi(order as i32) * (w * t + FRAC_PI_2 * f64::from(order)).sin()
            });
            let got = prepared.derivative(t, order);
            assert!(
                (got - expected).amax() < 1e-12,
                "axis {odd}, order {order}: {got}"
            );
        }
    }
}

/// `derivative_bound` bounds every derivative at every time, and a single term reaches it:
/// `A ω^k` at the crest of its k-th derivative, `|offset| + A` for the value at the crest.
#[test]
fn derivative_bound_holds_everywhere_and_is_reached() {
    let inside = Waveform::constant(-0.3)
        .with_term(0, SineTerm::new(0.7, 1.5))
        .with_term(
            2,
            SineTerm {
                amplitude: -0.2,
                frequency: -4.0,
                phase: 1.0,
            },
        );
    let signal = Signal3 {
        axes: [
            AxisSignal::windowed(Waveform::sine(0.5, 0.5), inside, 0.2, 0.6),
            AxisSignal::always(Waveform::constant(0.1)),
            AxisSignal::always(Waveform::sine(1.0, 2.0)),
        ],
    };
    for order in 0..4 {
        let bound = signal.derivative_bound(order);
        // The larger of the window's waveform, 0.7 (3π)^k + 0.2 (8π)^k (+ 0.3 for the
        // value), and the yaw sine's (4π)^k.
        let k = order as i32;
        let window = 0.7 * (3.0 * PI).powi(k)
            + 0.2 * (8.0 * PI).powi(k)
            + if order == 0 { 0.3 } else { 0.0 };
        let expected = window.max((4.0 * PI).powi(k));
        assert!(
            (bound - expected).abs() <= 1e-12 * expected,
            "order {order}"
        );
        for sample in 0..2000 {
            let t = 1e-3 * f64::from(sample);
            assert!(
                signal.derivative(t, order).amax() <= bound,
                "order {order} at {t}"
            );
        }
    }
    let crest = AxisSignal::always(Waveform::constant(0.25).with_term(0, SineTerm::new(2.0, 0.5)));
    let single = Signal3::uniform(crest);
    assert_eq!(single.derivative_bound(0), single.value(0.5).x);
    assert_eq!(single.derivative_bound(1), single.derivative(0.0, 1).x);
}

/// The burst window of attitude locking, `[3.0, 3.2]`: the edges lie in the samples that
/// end at 3.0 and start at 3.2, and in no other; a signal without a window has none.
#[test]
fn window_edges_are_found_in_the_samples_that_hold_them() {
    let burst = AxisSignal::windowed(
        Waveform::sine(0.5, 0.5),
        Waveform::sine(1.0, 2.5),
        3.0_f64,
        3.2,
    );
    let signal = Signal3 {
        axes: [burst, AxisSignal::always(Waveform::sine(0.5, 0.5)), burst],
    };
    assert!(signal.has_edge_in(2.999, 3.0));
    assert!(signal.has_edge_in(3.2, 3.201));
    assert!(!signal.has_edge_in(3.0005, 3.1995));
    assert!(!signal.has_edge_in(3.2005, 3.3));
    assert!(!Signal3::uniform(AxisSignal::always(Waveform::sine(1.0, 0.5))).has_edge_in(0.0, 1e9));
    assert!(PreparedSignal::new(signal).has_edge_in(3.1995, 3.2005));
}
