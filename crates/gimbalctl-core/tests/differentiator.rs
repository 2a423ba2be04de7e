//! Han's tracking differentiator (eqs. 26-29): the bound and the formula of `fhan`, and the
//! two-stage cascade of section 5.1 on `sin(πt)` at 500 Hz, without and with noise.

mod common;

use common::{f64_of, largest_abs, proptest_config, rms};
use core::f64::consts::PI;
use gimbalctl_core::math::lit;
use gimbalctl_core::{
    NoiseKind, NoiseSource, Real, TwoStageDifferentiator, TwoStageParams, Vector3, fhan,
};
use proptest::prelude::*;

/// `sign` with `sign(0) = 0`, as Han writes it.
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Han's published branch-free form of `fhan` (Han 2009, "From PID to active disturbance
/// rejection control", eq. 4): every quantity is scaled by `h`, with `d = r h²` and the zone
/// tests written with `fsg(x, d) = (sign(x + d) - sign(x - d)) / 2`. In the paper's notation of
/// eqs. (28)-(29) this `d` is `d0 = r·Δt²` and `a` is `Δt` times the paper's `a`.
fn fhan_han(x1: f64, x2: f64, r: f64, h: f64) -> f64 {
    let fsg = |x: f64, d: f64| (sign(x + d) - sign(x - d)) / 2.0;
    let d = r * h * h;
    let a0 = h * x2;
    let y = x1 + a0;
    let a1 = (d * (d + 8.0 * y.abs())).sqrt();
    let a2 = a0 + sign(y) * (a1 - d) / 2.0;
    let a = (a0 + y - a2) * fsg(y, d) + a2;
    -r * (a / d - sign(a)) * fsg(a, d) - r * sign(a)
}

proptest! {
    #![proptest_config(proptest_config(2048))]

    /// `|fhan| ≤ r` everywhere: tolerance 4 eps relative (the final `r·a/d` rounds twice).
    #[test]
    fn fhan_is_bounded_by_r_f64(
        x1 in -1e6f64..1e6, x2 in -1e6f64..1e6, r in 1e-6f64..1e6, h0 in 1e-6f64..1.0,
    ) {
        let f = fhan(x1, x2, r, h0);
        prop_assert!(f.is_finite() && f.abs() <= r * (1.0 + 4.0 * f64::EPSILON), "fhan = {f:e}, r = {r:e}");
    }

    /// Same at f32 (ranges narrowed so that `d² + 8 r |y|` stays finite in f32).
    #[test]
    fn fhan_is_bounded_by_r_f32(
        x1 in -1e4f32..1e4, x2 in -1e4f32..1e4, r in 1e-3f32..1e4, h0 in 1e-4f32..1.0,
    ) {
        let f = fhan(x1, x2, r, h0);
        prop_assert!(f.is_finite() && f.abs() <= r * (1.0 + 4.0 * f32::EPSILON), "fhan = {f:e}, r = {r:e}");
    }

    /// The crate's `fhan` equals Han's branch-free form to 1e-12 relative to `r` (the two forms
    /// round differently; over 1e6 random arguments in these ranges the largest difference
    /// measured was 1.3e-13·r).
    #[test]
    fn fhan_matches_hans_formula(
        x1 in -10.0f64..10.0, x2 in -10.0f64..10.0, r in 0.1f64..1000.0, h0 in 1e-4f64..0.1,
    ) {
        let (ours, han) = (fhan(x1, x2, r, h0), fhan_han(x1, x2, r, h0));
        let tolerance = 1e-12 * r;
        prop_assert!((ours - han).abs() <= tolerance, "fhan {ours:e} vs Han {han:e} (tolerance {tolerance:e})");
    }
}

/// The formula comparison on a grid that crosses both zone boundaries (|y| = d0 and |a| = d) for
/// the section-5 gains, at a fixed 1e-12 absolute tolerance (values are of order r ≤ 100 and the
/// grid is well conditioned; measured largest difference 7.1e-14). The grid must visit all four
/// zone combinations, checked with the paper's notation of eqs. (28)-(29).
#[test]
fn fhan_matches_hans_formula_on_a_grid() {
    let mut worst = 0.0f64;
    let mut zones = [[0usize; 2]; 2];
    for r in [40.0, 100.0] {
        for h0 in [0.001, 0.002, 0.01] {
            for i in -40..=40 {
                for j in -40..=40 {
                    let (x1, x2) = (f64::from(i) * 2.5e-5, f64::from(j) * 5e-3);
                    let (ours, han) = (fhan(x1, x2, r, h0), fhan_han(x1, x2, r, h0));
                    assert!(
                        (ours - han).abs() <= 1e-12,
                        "x1 {x1}, x2 {x2}, r {r}, h0 {h0}: {ours} vs {han}"
                    );
                    worst = worst.max((ours - han).abs());
                    let (d, y) = (r * h0, x1 + h0 * x2);
                    let far = y.abs() > d * h0;
                    let a = if far {
                        x2 + ((d * d + 8.0 * r * y.abs()).sqrt() - d) / 2.0 * sign(y)
                    } else {
                        x2 + y / h0
                    };
                    zones[usize::from(far)][usize::from(a.abs() > d)] += 1;
                }
            }
        }
    }
    println!("largest |fhan - Han| on the grid: {worst:e}; zone counts {zones:?}");
    assert!(
        zones.iter().flatten().all(|n| *n > 0),
        "grid misses a zone: {zones:?}"
    );
}

/// The section-5.1 run: `v = sin(πt) + noise` sampled at 500 Hz for 5 s through the default cascade
/// (`r = 40`, `r = 100`, `h0 = h`). Returns, over `1 s ≤ t < 5 s`, the errors of the tracked value,
/// the rate and the acceleration, and of the backward difference quotient, against the exact
/// values at `t_k` (the time of the input: the closed loop uses the output as `ẋd(t_k)`).
fn section_5_1<T: Real>(noise: f64) -> [Vec<f64>; 4] {
    let h = 0.002;
    let mut td = TwoStageDifferentiator::<T>::new(TwoStageParams::default()).expect("valid TD");
    let mut source = NoiseSource::new(NoiseKind::Uniform, 2021);
    let mut previous: Option<f64> = None;
    let mut errors: [Vec<f64>; 4] = Default::default();
    for k in 0..2500 {
        let t = f64::from(k) * h;
        let v = (PI * t).sin() + noise * source.sample::<f64>();
        let out = td
            .update(&Vector3::repeat(lit(v)), lit(h))
            .expect("TD update");
        // The same input on every channel gives the same output on every channel, bit for bit:
        // the channels are independent copies of one filter.
        for (name, channel) in [
            ("value", out.value),
            ("rate", out.rate),
            ("acceleration", out.acceleration),
        ] {
            assert!(
                channel.x == channel.y && channel.y == channel.z,
                "{name} differs between channels at sample {k}: {channel:?}"
            );
        }
        let quotient = previous.map(|p| (v - p) / h);
        previous = Some(v);
        if t >= 1.0 {
            errors[0].push(f64_of(out.value.x) - (PI * t).sin());
            errors[1].push(f64_of(out.rate.x) - PI * (PI * t).cos());
            errors[2].push(f64_of(out.acceleration.x) + PI * PI * (PI * t).sin());
            errors[3].push(quotient.expect("after the first sample") - PI * (PI * t).cos());
        }
    }
    errors
}

/// Without noise, after 1 s of settling. Han's TD pushes its own rate `x2` (not the rate error)
/// to zero, so it lags a moving signal: `fhan(x1 - v, x2) ≈ 0` needs `|x1 - v| ≈ x2²/(2r)`, up to
/// π²/80 = 0.123 rad here. Measured (f32 and f64 alike): value error max 0.121 rad, rate error max
/// 0.425 rad/s (of amplitude π), acceleration error max 2.67 rad/s² (of amplitude π²).
/// Tolerances: value within [0.5, 1.1]·π²/(2r) (the lag law, and a TD that does not lag fails
/// it), rate 0.5 rad/s, acceleration 3.2 rad/s² (~20 % margin), and every channel equal (in
/// `section_5_1`). The rounding of f32 is far below these tolerances, so both precisions share them.
fn tracks_a_sine<T: Real>() {
    let errors = section_5_1::<T>(0.0);
    let lag = PI * PI / (2.0 * 40.0);
    let (value, rate, acceleration) = (
        largest_abs(&errors[0]),
        largest_abs(&errors[1]),
        largest_abs(&errors[2]),
    );
    println!(
        "max errors: value {value:e} rad (lag law {lag:e}), rate {rate:e} rad/s, acceleration {acceleration:e} rad/s²"
    );
    assert!(
        (0.5 * lag..=1.1 * lag).contains(&value),
        "value error {value:e} vs lag law {lag:e}"
    );
    assert!(rate < 0.5, "rate error {rate:e} rad/s");
    assert!(
        acceleration < 3.2,
        "acceleration error {acceleration:e} rad/s²"
    );
}

#[test]
fn tracks_a_sine_f64() {
    tracks_a_sine::<f64>();
}

#[test]
fn tracks_a_sine_f32() {
    tracks_a_sine::<f32>();
}

/// With uniform noise of amplitude 0.01 the difference quotient's rate error RMS is ~0.01·√(2/3)/h
/// = 4.1 rad/s, the TD's stays near its noise-free lag error. Measured (seed 2021; seeds 0-3 give
/// ratios 14.3-14.9): TD RMS 0.281 rad/s, quotient RMS 4.03 rad/s. Asserted: TD RMS < quotient RMS / 5
/// (3× margin), and the noise adds at most 25 % to the TD's noise-free RMS 0.263 rad/s.
fn filters_noise_better_than_the_difference_quotient<T: Real>() {
    let noisy = section_5_1::<T>(0.01);
    let clean = section_5_1::<T>(0.0);
    let (td, quotient, td_clean) = (
        rms(noisy[1].iter().copied()),
        rms(noisy[3].iter().copied()),
        rms(clean[1].iter().copied()),
    );
    println!("rate error RMS: TD {td:e}, quotient {quotient:e}, TD without noise {td_clean:e}");
    assert!(
        td < quotient / 5.0,
        "TD RMS {td:e} vs quotient RMS {quotient:e}"
    );
    assert!(
        td < 1.25 * td_clean,
        "noise raised the TD RMS from {td_clean:e} to {td:e}"
    );
}

#[test]
fn filters_noise_better_than_the_difference_quotient_f64() {
    filters_noise_better_than_the_difference_quotient::<f64>();
}

#[test]
fn filters_noise_better_than_the_difference_quotient_f32() {
    filters_noise_better_than_the_difference_quotient::<f32>();
}

/// One value in the zone where `y` is far (`|y| > d0`) but `a` is linear (`|a| ≤ d`): r = 40,
/// h0 = 0.002, so d = r h0 = 0.08, d0 = h0 d = 1.6e-4; x1 = 0.01, x2 = -0.85: y = x1 + h0 x2 =
/// 0.0083 > d0, a0 = √(d² + 8 r |y|) = √2.6624 = 1.6316862, a = x2 + (a0 - d)/2 = -0.0741569,
/// |a| ≤ d, fhan = -r a/d = 37.078439.
#[test]
fn fhan_far_zone_with_linear_output() {
    let f = fhan(0.01f64, -0.85, 40.0, 0.002);
    assert!((f - 37.07843891257717).abs() < 1e-10, "fhan = {f}");
}

/// A speed so large that `r·a` overflows although `|a| ≤ d` (r = 1e200, h0 = 1e-3, d = 1e197,
/// which [`TdParams::validate`] admits): x1 = 0, x2 = 1e150 gives y = h0 x2 = 1e147 ≤ d0 = 1e194,
/// a = x2 + y/h0 = 2e150 ≤ d, and fhan = -r a/d = -a/h0 = -2e153, finite; `r·a` = 2e350 is not.
#[test]
fn fhan_linear_zone_without_overflow_at_huge_speed() {
    let f = fhan(0.0f64, 1e150, 1e200, 1e-3);
    assert!((f / -2e153 - 1.0).abs() < 1e-12, "fhan = {f:e}");
    assert!(
        gimbalctl_core::TdParams {
            speed: 1e200,
            filter_factor: 1.0
        }
        .validate()
        .is_ok()
    );
}

/// A stage starts at its first input, at rest: after one update the value is the input and the
/// rate zero (fhan(0, 0) = 0), whatever the input. `start_at` sets both instead: one update then
/// moves the value by h·rate, and the rate by h·fhan(x1 - v, x2, r, h): with v = x1 = 1, x2 = 2,
/// r = 40, h = h0 = 0.01: y = 0.02 > d0 = 0.004, a0 = √(0.16 + 6.4) = 2.561250, a = 2 + 1.080625,
/// |a| > d = 0.4, fhan = -40: rate 2 - 0.4 = 1.6, value 1 + 0.02 = 1.02.
#[test]
fn stage_starts_at_its_first_input_or_where_told() {
    let input = Vector3::new(1.0, -2.0, 0.5);
    let mut stage =
        gimbalctl_core::TrackingDifferentiator::new(gimbalctl_core::TdParams::new(40.0f64))
            .expect("valid");
    let (value, rate) = stage.update(&input, 1e-3).expect("update");
    assert_eq!(value, input);
    assert_eq!(rate, Vector3::zeros());
    stage.start_at(Vector3::repeat(1.0), Vector3::repeat(2.0));
    let (value, rate) = stage.update(&Vector3::repeat(1.0), 0.01).expect("update");
    assert!((value - Vector3::repeat(1.02)).amax() < 1e-15, "{value:?}");
    assert!((rate - Vector3::repeat(1.6)).amax() < 1e-12, "{rate:?}");
    // The cascade likewise: its second stage starts at the first stage's first rate, zero.
    let mut cascade = TwoStageDifferentiator::new(TwoStageParams::default()).expect("valid");
    let out = cascade.update(&input, 1e-3).expect("update");
    assert_eq!(out.value, input);
    assert_eq!(out.rate, Vector3::zeros());
    assert_eq!(out.acceleration, Vector3::zeros());
}
