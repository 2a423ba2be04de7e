use super::filter::{by_series, first_order, second_order};
use super::*;
use core::f64::consts::TAU;
use nalgebra::{Matrix2, Vector2};

const H: f64 = 1e-3;

fn sensors(angle: ChannelParams<f64>, rate: ChannelParams<f64>) -> Sensors<f64> {
    let params = SensorParams {
        angle,
        rate,
        seed: 7,
    };
    Sensors::new(&params, H).unwrap()
}

/// Runs the angle channel on `input(t_k)` (the rate channel sees zero) and gives `visit` each
/// sample's index and what the channel measured (no allocation: the core's tests build
/// without std).
fn run_encoder(
    channel: ChannelParams<f64>,
    samples: usize,
    input: impl Fn(f64) -> f64,
    mut visit: impl FnMut(usize, f64),
) {
    let mut s = sensors(channel, ChannelParams::default());
    for k in 0..samples {
        let x = input(H * k as f64);
        let reading = s.read(&Vector3::repeat(x), &Vector3::zeros(), H);
        let measured = reading.measured().0;
        s.commit(reading);
        visit(k, measured.x);
    }
}

#[test]
fn a_perfect_sensor_reads_the_input_bit_for_bit() {
    assert!(!SensorParams::<f64>::default().is_on());
    run_encoder(
        ChannelParams::default(),
        50,
        |t| (3.0 * t).sin() + 1e-17,
        |k, y| {
            assert_eq!(y, (3.0 * (H * k as f64)).sin() + 1e-17);
        },
    );
}

#[test]
fn a_delay_of_n_samples_is_the_input_n_samples_late() {
    for delay in [1, 5, MAX_DELAY as u32] {
        let channel = ChannelParams {
            delay,
            ..Default::default()
        };
        let input = |t: f64| 0.2 + (7.0 * t).sin();
        run_encoder(channel, 200, input, |k, y| {
            // Before the first reading, the sensor reads the first reading.
            let late = k.saturating_sub(delay as usize);
            assert_eq!(y, input(H * late as f64), "delay {delay}, sample {k}");
        });
    }
}

#[test]
fn quantization_rounds_to_the_step_within_half_a_step() {
    let q = TAU / 4096.0; // a 12-bit encoder
    let channel = ChannelParams {
        quantization: Vector3::repeat(q),
        ..Default::default()
    };
    let input = |t: f64| 0.3 * (2.0 * t).sin();
    let mut worst: f64 = 0.0;
    run_encoder(channel, 2000, input, |k, y| {
        let error = y - input(H * k as f64);
        assert!(error.abs() <= q / 2.0 * (1.0 + 1e-12), "{k}: {error}");
        assert!(
            ((y / q) - (y / q).round()).abs() < 1e-9,
            "{k}: not a multiple"
        );
        worst = worst.max(error.abs());
    });
    assert!(
        worst > 0.45 * q,
        "the bound is reached, not vacuous: {worst}"
    );
}

/// The steady-state gain of the channel on a sine of `frequency` Hz: the amplitude of the
/// output's component at that frequency over the last ten periods (projection on sine and
/// cosine over whole periods).
fn gain_at(channel: ChannelParams<f64>, frequency: f64) -> f64 {
    let period = (1.0 / frequency / H).round() as usize;
    let samples = 20 * period;
    let (mut sin, mut cos) = (0.0, 0.0);
    run_encoder(
        channel,
        samples,
        |t| (TAU * frequency * t).sin(),
        |k, y| {
            if k >= samples - 10 * period {
                let phase = TAU * frequency * H * k as f64;
                sin += y * phase.sin();
                cos += y * phase.cos();
            }
        },
    );
    2.0 / (10 * period) as f64 * (sin * sin + cos * cos).sqrt()
}

#[test]
fn low_pass_filters_have_their_closed_form_gains() {
    // |1/(1 + jf/fc)| and, for ζ = 1/√2, |1/(1 - (f/fc)² + j√2 f/fc)| = 1/√(1 + (f/fc)⁴).
    let fc = 20.0;
    for (order, gain) in [
        (
            FilterOrder::First,
            (|r: f64| 1.0 / (1.0 + r * r).sqrt()) as fn(f64) -> f64,
        ),
        (FilterOrder::Second, |r: f64| 1.0 / (1.0 + r.powi(4)).sqrt()),
    ] {
        let channel = ChannelParams {
            bandwidth: fc,
            filter_order: order,
            ..Default::default()
        };
        for f in [2.0, 20.0, 50.0] {
            let measured = gain_at(channel, f);
            // The filter is driven by the samples joined by straight lines, whose component at
            // f is the sine's times sinc²(f h) (the triangle hold's response); its images at
            // f ± 1/h, filtered, alias back below 1e-4.
            let hold =
                ((core::f64::consts::PI * f * H).sin() / (core::f64::consts::PI * f * H)).powi(2);
            let expected = gain(f / fc) * hold;
            assert!(
                (measured - expected).abs() < 1e-4 * expected,
                "{order:?} at {f} Hz: {measured} against {expected}"
            );
        }
    }
}

#[test]
fn first_order_lag_follows_a_ramp_exactly() {
    // x = r t from y(0) = x(0) = 0: y = r (t - (1 - e^{-wt})/w), which the first-order hold
    // reproduces to rounding.
    let (fc, r) = (5.0, 0.8);
    let w = TAU * fc;
    let channel = ChannelParams {
        bandwidth: fc,
        ..Default::default()
    };
    run_encoder(
        channel,
        500,
        |t| r * t,
        |k, y| {
            let t = H * k as f64;
            let expected = r * (t - (1.0 - (-w * t).exp()) / w);
            assert!((y - expected).abs() < 1e-14, "{k}: {y} against {expected}");
        },
    );
}

#[test]
fn second_order_filter_is_exact_for_every_damping() {
    // Under-, critically and over-damped (the three branches of Sylvester's formula): the step
    // response settles at 1 with the closed-form overshoot e^{-πζ/√(1-ζ²)} (none for ζ ≥ 1),
    // and det Φ = e^{tr A·h} (Jacobi's formula), which no branch is built from.
    for zeta in [0.3, 1.0, 2.5] {
        let channel = ChannelParams::<f64> {
            bandwidth: 10.0,
            filter_order: FilterOrder::Second,
            damping: zeta,
            ..Default::default()
        };
        let d = Discretized::low_pass(&channel, H, "bandwidth")
            .unwrap()
            .unwrap();
        let w = TAU * 10.0;
        // From rest on a unit input held from t = 0 (γ1 multiplies a zero increment).
        let (mut y, mut v) = (0.0_f64, 0.0_f64);
        let mut peak: f64 = 0.0;
        for _ in 0..5000 {
            let (y1, v1) = (
                d.phi[(0, 0)] * y + d.phi[(0, 1)] * v + d.gamma0[0],
                d.phi[(1, 0)] * y + d.phi[(1, 1)] * v + d.gamma0[1],
            );
            (y, v) = (y1, v1);
            peak = peak.max(y);
        }
        assert!(
            (y - 1.0).abs() < 1e-9 && v.abs() < 1e-7,
            "ζ {zeta}: settles"
        );
        let overshoot = if zeta < 1.0 {
            (-core::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp()
        } else {
            0.0
        };
        assert!(
            (peak - 1.0 - overshoot).abs() < 2e-3,
            "ζ {zeta}: peak {peak}, overshoot {overshoot}"
        );
        // Φ = e^{Ah} has det e^{tr A h} (Jacobi's formula), independent of the formula used.
        let det = d.phi.determinant();
        assert!(
            (det - (-2.0 * zeta * w * H).exp()).abs() < 1e-14,
            "ζ {zeta}"
        );
    }
}

#[test]
fn noise_and_bias_walk_have_their_stated_standard_deviations() {
    // White noise σ_w/√h per sample; a random walk σ_b √(k h) after k samples (over many
    // independent axes and seeds, within the sampling error of the estimates).
    let (density, walk) = (0.01, 0.002);
    let channel = ChannelParams {
        noise_density: Vector3::repeat(density),
        bias_walk: Vector3::repeat(walk),
        ..Default::default()
    };
    let samples = 1000;
    let (mut white_sq, mut end_sq, mut count) = (0.0, 0.0, 0.0);
    for seed in 0..200 {
        let params = SensorParams {
            angle: ChannelParams::default(),
            rate: channel,
            seed,
        };
        let mut s = Sensors::new(&params, H).unwrap();
        let mut last = Vector3::zeros();
        for k in 0..samples {
            let reading = s.read(&Vector3::zeros(), &Vector3::zeros(), H);
            let rates = reading.measured().1;
            s.commit(reading);
            if k == 0 {
                // The first sample carries no walk yet: white noise alone.
                white_sq += rates.norm_squared();
                count += 3.0;
            }
            last = rates;
        }
        end_sq += last.norm_squared();
    }
    let white = (white_sq / count).sqrt();
    let expected_white = density / H.sqrt();
    assert!((white / expected_white - 1.0).abs() < 0.1, "{white}");
    // At the last sample: walk over k - 1 = 999 steps plus the white noise.
    let end = (end_sq / count).sqrt();
    let expected_end = (walk * walk * H * (samples - 1) as f64 + expected_white.powi(2)).sqrt();
    assert!(
        (end / expected_end - 1.0).abs() < 0.1,
        "{end} against {expected_end}"
    );
}

#[test]
fn a_constant_bias_is_added() {
    let channel = ChannelParams {
        bias: Vector3::new(0.01, -0.02, 0.0),
        ..Default::default()
    };
    let mut s = sensors(ChannelParams::default(), channel);
    for _ in 0..3 {
        let reading = s.read(&Vector3::zeros(), &Vector3::repeat(1.0), H);
        assert_eq!(reading.measured().1, Vector3::new(1.01, 0.98, 1.0));
        s.commit(reading);
    }
}

#[test]
fn reset_and_uncommitted_reads_leave_the_sensors_as_they_were() {
    let channel = ChannelParams {
        delay: 3,
        bandwidth: 30.0,
        noise_density: Vector3::repeat(1e-3),
        bias_walk: Vector3::repeat(1e-3),
        ..Default::default()
    };
    let mut s = sensors(channel, channel);
    let run = |s: &mut Sensors<f64>| {
        let mut out = [(Vector3::zeros(), Vector3::zeros()); 20];
        for (k, slot) in out.iter_mut().enumerate() {
            let x = Vector3::repeat(0.01 * k as f64);
            // A read that is never committed changes nothing.
            let _ = s.read(&(x * 3.0), &x, H);
            let reading = s.read(&x, &x, H);
            *slot = reading.measured();
            s.commit(reading);
        }
        out
    };
    let first = run(&mut s);
    s.reset();
    assert_eq!(run(&mut s), first);
}

#[test]
fn invalid_parameters_are_named() {
    let bad = |channel: ChannelParams<f64>| {
        Sensors::new(
            &SensorParams {
                angle: ChannelParams::default(),
                rate: channel,
                seed: 0,
            },
            H,
        )
        .err()
    };
    let too_long = ChannelParams {
        delay: MAX_DELAY as u32 + 1,
        ..Default::default()
    };
    assert_eq!(
        bad(too_long),
        Some(Error::invalid(
            "sensors.rate.delay",
            "at most MAX_DELAY (32) samples"
        ))
    );
    let negative = ChannelParams {
        quantization: Vector3::new(0.0, -1.0, 0.0),
        ..Default::default()
    };
    assert_eq!(
        bad(negative),
        Some(Error::invalid(
            "sensors.rate.quantization",
            "finite and >= 0"
        ))
    );
    let huge = ChannelParams {
        bandwidth: 1e300,
        filter_order: FilterOrder::Second,
        ..Default::default()
    };
    assert!(
        matches!(
            bad(huge),
            Some(Error::InvalidParameter {
                name: "sensors.rate.bandwidth",
                ..
            })
        ),
        "coefficients that overflow are refused"
    );
}

#[test]
fn f32_sensors_follow_f64() {
    let channel64 = ChannelParams::<f64> {
        delay: 2,
        bandwidth: 40.0,
        filter_order: FilterOrder::Second,
        ..Default::default()
    };
    let channel32 = ChannelParams::<f32> {
        delay: 2,
        bandwidth: 40.0,
        filter_order: FilterOrder::Second,
        ..Default::default()
    };
    let p32 = SensorParams {
        angle: channel32,
        rate: ChannelParams::default(),
        seed: 7,
    };
    let mut s = Sensors::<f32>::new(&p32, 1e-3).unwrap();
    run_encoder(
        channel64,
        300,
        |t| (20.0 * t).sin(),
        |k, y64| {
            let x = (20.0 * (H * k as f64)).sin() as f32;
            let reading = s.read(&Vector3::repeat(x), &Vector3::zeros(), 1e-3);
            let y32 = reading.measured().0.x;
            s.commit(reading);
            assert!(
                (f64::from(y32) - y64).abs() < 1e-5,
                "{k}: {y32} against {y64}"
            );
        },
    );
}

#[test]
fn low_bandwidths_take_the_series_and_agree_with_the_closed_form() {
    // Where both apply (‖A h‖ near 1/2) the series and the closed form agree, to the closed
    // form's cancellation there (γ1 loses about (w h)⁻² ulps: 1e-12 relative at w h = 0.02);
    // far below, the series gives γ1 its leading term (w h)²/6, where the closed form would
    // be noise.
    let h = 1e-3;
    for (order, zeta) in [(FilterOrder::First, 0.7), (FilterOrder::Second, 0.7)] {
        let w = match order {
            FilterOrder::First => 0.49 / h,
            FilterOrder::Second => 20.0,
        };
        let (a, b) = match order {
            FilterOrder::First => (Matrix2::new(-w, 0.0, 0.0, 0.0), Vector2::new(w, 0.0)),
            FilterOrder::Second => (
                Matrix2::new(0.0, 1.0, -w * w, -2.0 * zeta * w),
                Vector2::new(0.0, w * w),
            ),
        };
        let series = by_series(a, b, h);
        let closed = match order {
            FilterOrder::First => first_order(w, h),
            FilterOrder::Second => second_order(w, zeta, h).unwrap(),
        };
        // A first-order filter's second state is unused (its row of Φ is never read).
        let rows = if order == FilterOrder::First { 1 } else { 2 };
        let near = |x: f64, y: f64| (x - y).abs() <= 1e-9 * y.abs().max(1e-300);
        for r in 0..rows {
            for c in 0..2 {
                assert!(near(series.0[(r, c)], closed.0[(r, c)]), "{order:?} Φ");
            }
            assert!(near(series.1[r], closed.1[r]), "{order:?} γ0");
            assert!(near(series.2[r], closed.2[r]), "{order:?} γ1");
        }
    }
    // The second-order case against scipy's expm of the augmented matrix
    // [[A h, b h, 0], [0, 0, 1], [0, 0, 0]], whose last two columns are γ0 and γ1.
    let (a, b) = (
        Matrix2::new(0.0, 1.0, -400.0, -28.0),
        Vector2::new(0.0, 400.0),
    );
    let (phi, gamma0, gamma1) = by_series(a, b, h);
    let scipy = [
        0.9998018602652653,
        0.0009860640172883338,
        -0.3944256069153336,
        0.9721920677811919,
    ];
    for (k, v) in scipy.iter().enumerate() {
        assert!((phi[(k / 2, k % 2)] - v).abs() < 1e-15, "Φ {k}");
    }
    assert!((gamma0 - Vector2::new(0.00019813973473471882, 0.3944256069153336)).amax() < 1e-15);
    assert!((gamma1[0] / 6.620128023574718e-05 - 1.0).abs() < 1e-14);
    assert!((gamma1[1] / 0.1981397347347189 - 1.0).abs() < 1e-14);
    for bandwidth in [1e-3, 1e-6, 1e-200] {
        let channel = ChannelParams::<f64> {
            bandwidth,
            filter_order: FilterOrder::Second,
            ..Default::default()
        };
        let d = Discretized::low_pass(&channel, h, "bandwidth")
            .unwrap()
            .unwrap();
        let w = TAU * bandwidth;
        // γ1[0] = (w h)²/6 (1 - ζ w h/2) + O((w h)⁴), from the series' first two terms.
        let zeta = core::f64::consts::FRAC_1_SQRT_2;
        let expected = (w * h).powi(2) / 6.0 * (1.0 - zeta * w * h / 2.0);
        assert!(
            (d.gamma1[0] - expected).abs() <= 1e-9 * expected,
            "{bandwidth}: {} against {expected}",
            d.gamma1[0]
        );
    }
}
