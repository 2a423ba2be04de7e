//! The RBF friction estimator (eqs. 30-34): the basis and one step of the adaptive law against
//! values computed here from the formulas, with leakage, a frozen axis and the projection.

mod common;

use common::{eps, f64_of};
use gimbalctl_core::math::{lit, magnitude_limit};
use gimbalctl_core::nalgebra::SMatrix;
use gimbalctl_core::{RbfNetwork, RbfParams, Real, Vector3};

/// The Gaussian basis of eq. (31), `h_j = exp(-‖x - c_j‖² / (2 b_j²))`, with the default centres
/// `c_j = (-4.5 + 1.5 j)·(1, 1, 1)` and widths 4, at x = (1, -0.5, 2) rad/s, against python3
/// `math`: (0.0629368, 0.228422, 0.543691, 0.848689, 0.868815, 0.583295, 0.256821). Not symmetric
/// in j, so a basis evaluated at -x (or with the centres reversed) fails. Tolerance 16 eps.
fn network_basis_matches_eq_31<T: Real>() {
    let network = gimbalctl_core::RbfNetwork::<T, 7>::new(RbfParams::default()).expect("valid");
    let basis = network.basis(&Vector3::new(lit(1.0), lit(-0.5), lit(2.0)));
    let expected = [
        0.06293675158337987,
        0.2284215394097245,
        0.5436905695130004,
        0.8486889771615039,
        0.8688150562628432,
        0.583294835031178,
        0.25682124007865503,
    ];
    for (j, want) in expected.iter().enumerate() {
        let got = f64_of(basis[j]);
        assert!(
            (got - want).abs() <= 16.0 * eps::<T>(),
            "h_{j} = {got:e}, expected {want:e}"
        );
    }
}

#[test]
fn network_basis_matches_eq_31_f64() {
    network_basis_matches_eq_31::<f64>();
}

#[test]
fn network_basis_matches_eq_31_f32() {
    network_basis_matches_eq_31::<f32>();
}

/// One step of the adaptive law of eq. (34) with leakage, `Ŵ ← Ŵ + dt (-h (Bᵀs ∘ γ)ᵀ - σ Ŵ)`,
/// entry by entry from the formula: Ŵ(0)_jk = 0.1 (j + 1)(k - 1) - 0.05, σ = 0.5, h the basis at
/// x = (1, -0.5, 2), Bᵀs = (0.3, -0.7, 1.1), dt = 0.01, the pitch column frozen (unchanged,
/// bit for bit). Tolerance 8 eps (entries below 1, three roundings each).
fn adapt_matches_eq_34<T: Real>() {
    let initial =
        SMatrix::<T, 7, 3>::from_fn(|j, k| lit(0.1 * (j as f64 + 1.0) * (k as f64 - 1.0) - 0.05));
    let params = RbfParams {
        leakage: lit(0.5),
        initial_weights: initial,
        ..RbfParams::default()
    };
    let mut network = RbfNetwork::<T, 7>::new(params).expect("valid");
    let basis = network.basis(&Vector3::new(lit(1.0), lit(-0.5), lit(2.0)));
    let surface_b = [0.3, -0.7, 1.1];
    let dt = 0.01;
    network
        .adapt(
            &basis,
            &Vector3::new(lit(surface_b[0]), lit(surface_b[1]), lit(surface_b[2])),
            lit(dt),
            [false, true, false],
        )
        .expect("adapt");
    let gain = [0.02, 0.01, 0.02];
    for j in 0..7 {
        for k in 0..3 {
            let (w0, got) = (f64_of(initial[(j, k)]), f64_of(network.weights()[(j, k)]));
            if k == 1 {
                assert_eq!(got, w0, "frozen column, row {j}");
                continue;
            }
            let want = w0 + dt * (-f64_of(basis[j]) * surface_b[k] * gain[k] - 0.5 * w0);
            assert!(
                (got - want).abs() <= 8.0 * eps::<T>(),
                "Ŵ[{j},{k}] = {got:e}, expected {want:e}"
            );
        }
    }
}

#[test]
fn adapt_matches_eq_34_f64() {
    adapt_matches_eq_34::<f64>();
}

#[test]
fn adapt_matches_eq_34_f32() {
    adapt_matches_eq_34::<f32>();
}

/// The projection onto ‖Ŵ‖_F ≤ bound from weights at the magnitude limit, where the squares of
/// the Frobenius norm overflow: after one step (no surface: the weights stay where they are) the
/// norm is the bound, 1 N·m, to 16 eps relative.
fn projection_from_huge_weights<T: Real>() {
    let params = RbfParams {
        weight_bound: T::one(),
        initial_weights: SMatrix::<T, 7, 3>::repeat(magnitude_limit::<T>()),
        ..RbfParams::default()
    };
    assert!(
        !params.initial_weights.norm().is_finite(),
        "the squares should overflow"
    );
    let mut network = RbfNetwork::<T, 7>::new(params).expect("valid");
    let basis = network.basis(&Vector3::zeros());
    network
        .adapt(&basis, &Vector3::zeros(), lit(1e-3), [false; 3])
        .expect("adapt");
    let norm = f64_of(network.weights().norm());
    assert!((norm - 1.0).abs() <= 16.0 * eps::<T>(), "‖Ŵ‖ = {norm:e}");
}

#[test]
fn projection_from_huge_weights_f64() {
    projection_from_huge_weights::<f64>();
}

#[test]
fn projection_from_huge_weights_f32() {
    projection_from_huge_weights::<f32>();
}
