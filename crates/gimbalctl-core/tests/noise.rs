//! Measurement noise against its distributions: Gaussian with standard deviation `amplitude`,
//! uniform on `[-amplitude, amplitude]`. Fixed seeds make every check deterministic; each
//! tolerance is 4 standard errors of the statistic for n = 20000 samples, so a right
//! distribution passes for almost every seed and a wrong one (a lost factor, the other law)
//! fails by many tolerances.

use gimbalctl_core::{NoiseKind, NoiseSource};

const N: usize = 20_000;

fn moments(kind: NoiseKind, seed: u64) -> (f64, f64, f64, f64) {
    let mut source = NoiseSource::new(kind, seed);
    let samples: Vec<f64> = (0..N).map(|_| source.sample::<f64>()).collect();
    let n = N as f64;
    let mean = samples.iter().sum::<f64>() / n;
    let variance = samples.iter().map(|x| x * x).sum::<f64>() / n;
    let fourth = samples.iter().map(|x| x.powi(4)).sum::<f64>() / n;
    let within_one = samples.iter().filter(|x| x.abs() < 1.0).count() as f64 / n;
    (mean, variance, fourth, within_one)
}

/// Standard normal: mean 0 (s.e. 1/√n = 0.0071), E x² = 1 (s.e. √(2/n) = 0.010), E x⁴ = 3
/// (s.e. √(96/n) = 0.069), P(|x| < 1) = 0.6827 (s.e. √(p(1-p)/n) = 0.0033).
#[test]
fn gaussian_noise_is_standard_normal() {
    for seed in [0, 1, 2021] {
        let (mean, variance, fourth, within_one) = moments(NoiseKind::Gaussian, seed);
        assert!(mean.abs() < 0.028, "seed {seed}: mean {mean}");
        assert!(
            (variance - 1.0).abs() < 0.04,
            "seed {seed}: E x² {variance}"
        );
        assert!((fourth - 3.0).abs() < 0.28, "seed {seed}: E x⁴ {fourth}");
        assert!(
            (within_one - 0.682_689).abs() < 0.013,
            "seed {seed}: P(|x| < 1) {within_one}"
        );
    }
}

/// Uniform on [-1, 1]: mean 0 (s.e. √(1/3n) = 0.0041), E x² = 1/3 (s.e. √(4/45n) = 0.0021),
/// E x⁴ = 1/5 (s.e. √(1/9 - 1/25)/√n = 0.0019), and no sample outside [-1, 1].
#[test]
fn uniform_noise_fills_the_unit_interval() {
    for seed in [0, 1, 2021] {
        let (mean, variance, fourth, within_one) = moments(NoiseKind::Uniform, seed);
        assert!(mean.abs() < 0.017, "seed {seed}: mean {mean}");
        assert!(
            (variance - 1.0 / 3.0).abs() < 0.0085,
            "seed {seed}: E x² {variance}"
        );
        assert!((fourth - 0.2).abs() < 0.0076, "seed {seed}: E x⁴ {fourth}");
        assert!(within_one == 1.0, "seed {seed}: P(|x| < 1) {within_one}");
    }
}

/// `sample3` scales each sample by the amplitude: the same seed with amplitude 0.5 gives half
/// the unit samples, bit for bit.
#[test]
fn amplitude_scales_the_samples() {
    let (mut unit, mut scaled) = (
        NoiseSource::new(NoiseKind::Gaussian, 9),
        NoiseSource::new(NoiseKind::Gaussian, 9),
    );
    for _ in 0..100 {
        let v = scaled.sample3::<f64>(0.5);
        for i in 0..3 {
            assert_eq!(v[i], 0.5 * unit.sample::<f64>());
        }
    }
}
