//! The PID and sliding-mode laws at chosen inputs against values worked out by hand: every term
//! of the output, each branch of the PID's conditional integration, the switching term's
//! boundary layer, the regularised terminal band. (Whole closed-loop runs of the same laws are
//! checked against NumPy in `tests/test_reference_laws.py`.)

use gimbalctl_core::{
    ControlOutput, Controller, DerivativeOn, ErrorReference, Measurement, Pid, PidParams,
    Reference, SlidingMode, SlidingModeParams, TorqueLimit, Vector3,
};

const DT: f64 = 0.01;

fn assert_close(actual: Vector3<f64>, expected: [f64; 3], what: &str) {
    for i in 0..3 {
        assert!(
            (actual[i] - expected[i]).abs() <= 1e-12 * (1.0 + expected[i].abs()),
            "{what}[{i}]: {} vs {}",
            actual[i],
            expected[i]
        );
    }
}

fn at(angle: f64) -> Measurement<f64> {
    Measurement {
        angles: Vector3::repeat(angle),
        rates: Vector3::zeros(),
    }
}

/// Gains (2, 3, 0.5) on roll, twice and three times that on pitch and yaw, filter tf = dt, so
/// that the backward-Euler filter `D_k = (tf D_{k-1} + dt Kd ẏ_k)/(tf + dt)` halves:
/// `D_k = (D_{k-1} + Kd ẏ_k)/2`. Every term is linear in the gains, so pitch and yaw are roll
/// times 2 and 3.
fn scaled_pid(derivative_on: DerivativeOn, limit: TorqueLimit<f64>) -> Pid<f64> {
    let factor = Vector3::new(1.0, 2.0, 3.0);
    Pid::new(PidParams {
        kp: factor * 2.0,
        ki: factor * 3.0,
        kd: factor * 0.5,
        derivative_filter: DT,
        derivative_on,
        torque_limit: limit,
    })
    .expect("valid PID")
}

fn scaled(roll: f64) -> [f64; 3] {
    [roll, 2.0 * roll, 3.0 * roll]
}

fn run(pid: &mut Pid<f64>, steps: &[(f64, f64)]) -> Vec<ControlOutput<f64>> {
    steps
        .iter()
        .map(|&(measured, reference)| {
            pid.update(
                &at(measured),
                &Reference::angles(Vector3::repeat(reference)),
                DT,
            )
            .expect("update")
        })
        .collect()
}

/// x1 = 0, 0.1, 0.3 against xd = 1, 1.2, 1.2, so e = 1, 1.1, 0.9 and I_k = I_{k-1} + 3 e_k dt =
/// 0.03, 0.063, 0.09. Derivative of -x1: ẏ = 0 (first sample), -10, -20, so D = 0, -2.5, -6.25.
/// Derivative of e: ẏ = 0, 10, -20, so D = 0, 2.5, (2.5 - 10)/2 = -3.75.
#[test]
fn pid_terms_match_hand_values() {
    let steps = [(0.0, 1.0), (0.1, 1.2), (0.3, 1.2)];
    for (on, derivative) in [
        (DerivativeOn::Measurement, [0.0, -2.5, -6.25]),
        (DerivativeOn::Error, [0.0, 2.5, -3.75]),
    ] {
        let outputs = run(&mut scaled_pid(on, TorqueLimit::none()), &steps);
        let (proportional, integral) = ([2.0, 2.2, 1.8], [0.03, 0.063, 0.09]);
        for (k, out) in outputs.iter().enumerate() {
            let total = proportional[k] + integral[k] + derivative[k];
            assert_close(out.proportional, scaled(proportional[k]), "proportional");
            assert_close(out.integral, scaled(integral[k]), "integral");
            assert_close(out.derivative, scaled(derivative[k]), "derivative");
            assert_close(out.torque, scaled(total), "torque");
            assert_close(out.surface, [[1.0, 1.1, 0.9][k]; 3], "error");
            assert_eq!(out.saturated, [false; 3]);
        }
    }
}

/// Limit 1 N·m, roll gains on every axis, xd = 1, x1 = 0, 0.1, 0.3 (e = 1, 0.9, 0.7; D = 0,
/// -2.5, -6.25 as above; P = 2, 1.8, 1.4):
/// - k = 0: P + I + D with I = 0.03 is 2.03, past +1 with e > 0: the integral is held at 0; T = 1.
/// - k = 1: I = 0.027, 1.8 + 0.027 - 2.5 = -0.673 within the limit: T = -0.673.
/// - k = 2: I = 0.048, 1.4 + 0.048 - 6.25 = -4.802, past -1 but e > 0 pulls back: the integral
///   advances to 0.048; T = -1.
#[test]
fn pid_conditional_integration_matches_hand_values() {
    let mut pid = Pid::new(PidParams {
        kp: Vector3::repeat(2.0),
        ki: Vector3::repeat(3.0),
        kd: Vector3::repeat(0.5),
        derivative_filter: DT,
        derivative_on: DerivativeOn::Measurement,
        torque_limit: TorqueLimit::uniform(1.0),
    })
    .expect("valid PID");
    let outputs = run(&mut pid, &[(0.0, 1.0), (0.1, 1.0), (0.3, 1.0)]);
    for (k, (integral, torque, saturated)) in [
        (0.0, 1.0, true),
        (0.027, -0.673, false),
        (0.048, -1.0, true),
    ]
    .into_iter()
    .enumerate()
    {
        assert_close(outputs[k].integral, [integral; 3], "integral");
        assert_close(outputs[k].torque, [torque; 3], "torque");
        assert_eq!(outputs[k].saturated, [saturated; 3], "sample {k}");
    }
}

/// The integral term is kept within the limit: Kp = 0, Ki = 200, Kd = 1, limit 1, xd = 1,
/// x1 = 0, 0.1. k = 0: I would be 2 with e > 0 past the limit: held at 0, T = 0. k = 1: D =
/// (0 + 1·(-10))/2 = -5, I = 200·0.9·0.01 = 1.8 and P + I + D = -3.2: not held, but clamped to
/// 1; T = clamp(1 - 5) = -1.
#[test]
fn pid_integral_is_kept_within_the_limit() {
    let mut pid = Pid::new(PidParams {
        kp: Vector3::zeros(),
        ki: Vector3::repeat(200.0),
        kd: Vector3::repeat(1.0),
        derivative_filter: DT,
        derivative_on: DerivativeOn::Measurement,
        torque_limit: TorqueLimit::uniform(1.0),
    })
    .expect("valid PID");
    let outputs = run(&mut pid, &[(0.0, 1.0), (0.1, 1.0)]);
    assert_close(outputs[0].integral, [0.0; 3], "integral");
    assert_close(outputs[0].torque, [0.0; 3], "torque");
    assert_close(outputs[1].integral, [1.0; 3], "integral");
    assert_close(outputs[1].derivative, [-5.0; 3], "derivative");
    assert_close(outputs[1].torque, [-1.0; 3], "torque");
}

/// J s³ + Kd s² + Kp s + Ki = J (s + ω)³ at ω = 20 rad/s on Table 1's JRxx = 1.579e-2,
/// JPyy = 1.112e-2, JYzz = 4.297e-2: Kp = 3 J ω² = 1200 J, Ki = J ω³ = 8000 J, Kd = 3 J ω = 60 J,
/// filter 1/(10 ω) = 5 ms.
#[test]
fn default_pid_is_the_pole_placement_of_table_1() {
    let p = PidParams::<f64>::default();
    assert_close(p.kp, [18.948, 13.344, 51.564], "kp");
    assert_close(p.ki, [126.32, 88.96, 343.76], "ki");
    assert_close(p.kd, [0.9474, 0.6672, 2.5782], "kd");
    assert!((p.derivative_filter - 0.005).abs() < 1e-15);
    assert_eq!(p.derivative_on, DerivativeOn::Measurement);
    assert_eq!(p.torque_limit, TorqueLimit::none());
    let pid = Pid::new(p).expect("valid");
    assert_eq!(pid.params(), &p);
}

#[test]
fn pid_validation_bounds() {
    let base = PidParams::<f64>::default();
    // Zero gains and an unfiltered derivative are allowed; negative or NaN ones are not.
    let zero = PidParams {
        kp: Vector3::zeros(),
        ki: Vector3::zeros(),
        kd: Vector3::zeros(),
        derivative_filter: 0.0,
        ..base
    };
    assert!(zero.validate().is_ok());
    assert_eq!(Pid::new(zero).expect("valid").params(), &zero);
    for bad in [
        PidParams {
            kd: Vector3::new(1.0, -1e-9, 1.0),
            ..base
        },
        PidParams {
            derivative_filter: -1e-9,
            ..base
        },
        PidParams {
            derivative_filter: f64::NAN,
            ..base
        },
        PidParams {
            derivative_filter: f64::INFINITY,
            ..base
        },
        PidParams {
            torque_limit: TorqueLimit::uniform(0.0),
            ..base
        },
    ] {
        assert!(bad.validate().is_err(), "{bad:?}");
        assert!(Pid::new(bad).is_err());
    }
}

/// The state of the sliding-mode checks: x1 = 0, x2 = (0, 0, 0.4). At θR = θP = 0, G =
/// diag(JRxx, JPyy, JYzz) and every entry of H multiplies θ̇R or θ̇P or vanishes (h11, h33 carry
/// sin θP, sin θR), so H x2 = 0 and the torque is J_i times the wanted ṡ-terms, axis by axis.
/// xd = (0.2, -0.1, 5e-4), ẋd = (0.5, 0.3, -0.2), ẍd = (1, -2, 0.5): e = (-0.2, 0.1, -5e-4),
/// ė = (-0.5, -0.3, 0.6).
fn sliding_case() -> (Measurement<f64>, Reference<f64>) {
    (
        Measurement {
            angles: Vector3::zeros(),
            rates: Vector3::new(0.0, 0.0, 0.4),
        },
        Reference::with_derivatives(
            Vector3::new(0.2, -0.1, 5e-4),
            Vector3::new(0.5, 0.3, -0.2),
            Vector3::new(1.0, -2.0, 0.5),
        ),
    )
}

const INERTIA: [f64; 3] = [1.579e-2, 1.112e-2, 4.297e-2];

/// GFTSMC with the section-5 gains. r = q/p = 5/9, ε = 1e-3:
/// - roll: sig^r(-0.2) = -0.2^(5/9) = -0.408962, slope r 0.2^(r-1) = 1.136007;
/// - pitch: 0.1^(5/9) = 0.278256, slope 1.545866;
/// - yaw, |e| = 5e-4 inside the band: l1 = (13/9) ε^(-4/9) = 31.1196, l2 = (-4/9) ε^(-13/9)
///   = -9575.27; value l1 e + l2 e|e| = -0.0131660, slope l1 + 2 l2 |e| = 21.5443.
///
/// s = ė + α e + β sig: (-1.583477, 0.548686, 0.570665). Equivalent term J(ẍd - α ė - β slope ė),
/// reaching term J(-Ψ s - Φ sig^(1/5)(s)). Evaluated in f64 from these formulas, outside the
/// crate.
#[test]
fn gftsmc_terms_match_hand_values() {
    let (measured, reference) = sliding_case();
    let mut law = SlidingMode::<f64, 7>::new(SlidingModeParams::gftsmc()).expect("valid");
    let out = law.update(&measured, &reference, 1e-3).expect("update");
    assert_close(
        out.surface,
        [-1.5834765883947686, 0.5486862864193536, 0.5706647006597176],
        "s",
    );
    assert_close(
        out.equivalent,
        [
            0.044568954626046375,
            -0.001766480825027979,
            -1.2418221906037208,
        ],
        "equivalent",
    );
    assert_close(
        out.reaching,
        [1.164587096626658, -0.21951746741627312, -0.3752522257472476],
        "reaching",
    );
    assert_close(
        out.torque,
        [
            1.2091560512527042,
            -0.22128394824130107,
            -1.6170744163509685,
        ],
        "torque",
    );
    assert_close(out.compensation, [0.0; 3], "compensation");
    assert_close(out.reference_rate, [0.5, 0.3, -0.2], "reference rate");
    assert_close(
        out.reference_acceleration,
        [1.0, -2.0, 0.5],
        "reference acceleration",
    );
    // The defaults are the paper's NNFTSMC: the same law with the network.
    let nnftsmc = SlidingModeParams::<f64, 7>::default();
    assert_eq!(nnftsmc, SlidingModeParams::nnftsmc());
    assert!(nnftsmc.network.is_some());
    assert_eq!(law.params(), &SlidingModeParams::gftsmc());
}

/// SMC, s = ė + c e with c = (2, 4, 4), K = (5, 6, 7): s = (-0.9, 0.1, 0.598).
/// Equivalent J(ẍd - c ė) = (0.03158, -0.008896, -0.081643). With φ = 0.5, sat(s/φ) =
/// (-1, 0.2, 1) (pitch inside the layer), reaching -J K sat = (0.07895, -0.013344, -0.30079);
/// with φ = 0, sign(s) = (-1, 1, 1): pitch -J K = -0.06672.
#[test]
fn smc_switching_term_matches_hand_values() {
    let (measured, reference) = sliding_case();
    let (c, k) = (Vector3::new(2.0, 4.0, 4.0), Vector3::new(5.0, 6.0, 7.0));
    for (layer, pitch) in [(0.5, -0.013344), (0.0, -0.06672)] {
        let mut law =
            SlidingMode::<f64, 7>::new(SlidingModeParams::smc(c, k, layer)).expect("valid");
        let out = law.update(&measured, &reference, 1e-3).expect("update");
        assert_close(out.surface, [-0.9, 0.1, 0.598], "s");
        assert_close(
            out.equivalent,
            [0.03158, -0.008896, -0.081643],
            "equivalent",
        );
        assert_close(out.reaching, [0.07895, pitch, -0.30079], "reaching");
        let torque = [0.03158 + 0.07895, -0.008896 + pitch, -0.081643 - 0.30079];
        assert_close(out.torque, torque, "torque");
    }
    // The inertia the expected values use is the nominal model's.
    assert_eq!(
        SlidingModeParams::<f64, 7>::gftsmc().nominal.axis_inertia(),
        Vector3::from(INERTIA)
    );
}

/// FTSMC is the fast terminal surface of eq. (11), s = ė + β sig^(5/9)(e) (α = 0), with the
/// switching reaching law only. At the state above with β = (1, 1, 1): s = ė + sig^(5/9)(e) =
/// (-0.5 - 0.408962, -0.3 + 0.278256, 0.6 - 0.0131660), the powers as in the GFTSMC check.
#[test]
fn ftsmc_is_the_fast_terminal_surface() {
    let (beta, k) = (Vector3::repeat(1.0), Vector3::new(5.0, 6.0, 7.0));
    let p = SlidingModeParams::<f64, 7>::ftsmc(beta, k, 0.25);
    assert_eq!(p.surface.linear, Vector3::zeros());
    assert_eq!(p.surface.terminal, beta);
    assert_eq!((p.surface.q, p.surface.p), (5, 9));
    assert_eq!(p.reaching.proportional, Vector3::zeros());
    assert_eq!(p.reaching.power, Vector3::zeros());
    assert_eq!(p.reaching.switching, k);
    assert_eq!(p.reaching.boundary_layer, 0.25);
    assert!(p.network.is_none());
    let (measured, reference) = sliding_case();
    let out = SlidingMode::new(p)
        .expect("valid")
        .update(&measured, &reference, 1e-3)
        .expect("update");
    assert_close(
        out.surface,
        [-0.9089623530229582, -0.0217440597792876, 0.586834010227583],
        "s",
    );
}

/// GFTSMC at rest at 0, xd = 0 then 0.1, derivatives from the differentiator. Stage I starts at
/// its first input (0) at rest, so at the second sample its angle xd1 = 0 + h·0 is still 0: with
/// `error_reference = Differentiator` the error is exactly 0 and s = ė = -ẋd; with the signal,
/// e = -0.1 and s is lower by α·0.1 + β·0.1^(5/9) (0.1^(5/9) = 0.278256), the same ẋd in both.
#[test]
fn error_from_the_differentiator_lags_the_signal() {
    let at_rest = Measurement {
        angles: Vector3::zeros(),
        rates: Vector3::zeros(),
    };
    let second = |reading| {
        let params = SlidingModeParams::<f64, 7> {
            error_reference: reading,
            ..SlidingModeParams::gftsmc()
        };
        let mut law = SlidingMode::new(params).expect("valid");
        for xd in [0.0, 0.1] {
            let out = law
                .update(&at_rest, &Reference::angles(Vector3::repeat(xd)), 1e-3)
                .expect("update");
            if xd > 0.0 {
                return out;
            }
        }
        unreachable!()
    };
    let from_td = second(ErrorReference::Differentiator);
    let from_signal = second(ErrorReference::Signal);
    assert_eq!(from_td.reference_rate, from_signal.reference_rate);
    assert_eq!(from_td.surface, -from_td.reference_rate);
    assert_close(
        from_td.surface - from_signal.surface,
        [0.6855990834303892, 0.8486862864193536, 1.1100769992458392],
        "s difference",
    );
}

/// With the derivatives given there is no tracked angle: the differentiator does not run and
/// the reading `Differentiator` forms e with xd, as `Signal` does, bit for bit.
#[test]
fn given_derivatives_bypass_the_differentiator() {
    let run = |reading| {
        let params = SlidingModeParams::<f64, 7> {
            error_reference: reading,
            ..SlidingModeParams::gftsmc()
        };
        let mut law = SlidingMode::new(params).expect("valid");
        [0.0, 0.1, 0.3].map(|xd| {
            let (measured, mut reference) = sliding_case();
            reference.angles = Vector3::repeat(xd);
            law.update(&measured, &reference, 1e-3).expect("update")
        })
    };
    let (from_td, from_signal) = (
        run(ErrorReference::Differentiator),
        run(ErrorReference::Signal),
    );
    assert_eq!(from_td, from_signal);
    // e = x1 - xd at the third sample: s = ė + α e + β sig(e) with e = -0.3 on roll.
    let roll = -0.5 + 1.43 * -0.3 - 1.95 * 0.3f64.powf(5.0 / 9.0);
    assert!((from_td[2].surface.x - roll).abs() < 1e-12);
}

/// NNFTSMC with Ŵ(0) = 0.1 everywhere, at zero rates: h_j = exp(-|0 - c_j|²/(2·4²)) with
/// |c_j|² = 3 c_j², c_j = -4.5 … 4.5 step 1.5, so h = (0.149803, 0.430095, 0.809825, 1, …
/// symmetric) and Ŵᵀh = 0.1 Σ h_j = 0.377944 N·m on every axis, added to the torque.
#[test]
fn network_compensation_adds_its_estimate() {
    let mut params = SlidingModeParams::<f64, 7>::nnftsmc();
    let network = params.network.as_mut().expect("NNFTSMC has a network");
    network.initial_weights = gimbalctl_core::nalgebra::SMatrix::repeat(0.1);
    let (_, reference) = sliding_case();
    let at_rest = Measurement {
        angles: Vector3::zeros(),
        rates: Vector3::zeros(),
    };
    let out = SlidingMode::new(params)
        .expect("valid")
        .update(&at_rest, &reference, 1e-3)
        .expect("update");
    assert_close(out.compensation, [0.37794436456926467; 3], "compensation");
    assert_close(
        out.torque,
        (out.equivalent + out.reaching)
            .add_scalar(0.37794436456926467)
            .into(),
        "torque",
    );
}
