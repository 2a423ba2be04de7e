//! The paper's experiments bit for bit: every sample of the section-5 runs of the five
//! controllers (sine tracking, attitude locking, and sine tracking with measurement noise), at
//! `f64` and `f32`, hashed and compared with the hashes of the release before the sensors and
//! the actuator existed. Any change to what a default run computes changes a hash; a change that
//! is meant to change them must say so and update the table.

mod common;

use common::{all_controllers, attitude_locking, default_plant, run, sine_tracking};
use gimbalctl_core::{ClosedLoop, LoopParams, NoiseKind, NoiseParams, Real, Sample};

/// FNV-1a over the bits of every logged value of every sample.
fn fingerprint<T: Real>(samples: &[Sample<T>]) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |value: T| {
        let bits: f64 = value.to_subset().unwrap_or(f64::NAN);
        for byte in bits.to_bits().to_le_bytes() {
            hash ^= u64::from(byte);
            hash = hash.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for s in samples {
        for v in [
            &s.state.angles,
            &s.state.rates,
            &s.measurement.angles,
            &s.measurement.rates,
            &s.output.torque,
            &s.friction,
            &s.disturbance,
            &s.reference,
        ] {
            v.iter().for_each(|x| eat(*x));
        }
    }
    hash
}

fn experiments<T: Real>() -> [(&'static str, LoopParams<T>); 3] {
    let mut noisy = sine_tracking::<T>();
    noisy.noise = NoiseParams {
        angle_amplitude: T::from_subset(&1e-3),
        rate_amplitude: T::from_subset(&1e-2),
        kind: NoiseKind::Gaussian,
        seed: 11,
    };
    [
        ("sine_tracking", sine_tracking()),
        ("attitude_locking", attitude_locking()),
        ("noisy_sine_tracking", noisy),
    ]
}

fn fingerprints<T: Real>() -> Vec<(String, u64)> {
    let mut out = Vec::new();
    for (experiment, params) in experiments::<T>() {
        for (name, controller) in all_controllers::<T>() {
            let mut closed = ClosedLoop::new(default_plant(), controller, params).unwrap();
            let samples = run(&mut closed, 5000);
            out.push((format!("{experiment}/{name}"), fingerprint(&samples)));
        }
    }
    out
}

/// The hashes of the release before the sensors and the actuator (commit 4067b98).
const RELEASED: &[(&str, u64)] = &[
    ("f64 sine_tracking/PID", 0xfe62557c7a2548bf),
    ("f64 sine_tracking/SMC", 0xb42691e5cae69b7f),
    ("f64 sine_tracking/FTSMC", 0x0d0fb0376f04c249),
    ("f64 sine_tracking/GFTSMC", 0xb87cb2668923773b),
    ("f64 sine_tracking/NNFTSMC", 0x1663b97743873d29),
    ("f64 attitude_locking/PID", 0xba0ac7646cb1865b),
    ("f64 attitude_locking/SMC", 0x011c46248f6926b4),
    ("f64 attitude_locking/FTSMC", 0xb7ab25b9662786f0),
    ("f64 attitude_locking/GFTSMC", 0xe8561554f3a701b5),
    ("f64 attitude_locking/NNFTSMC", 0x0c7f5a898ce59b59),
    ("f64 noisy_sine_tracking/PID", 0x17791774fcb58250),
    ("f64 noisy_sine_tracking/SMC", 0xc418c0ba6c7e3226),
    ("f64 noisy_sine_tracking/FTSMC", 0x285c9627fe17bcdf),
    ("f64 noisy_sine_tracking/GFTSMC", 0x65df233595c24f5c),
    ("f64 noisy_sine_tracking/NNFTSMC", 0x6484b1b357d112b6),
    ("f32 sine_tracking/PID", 0xe192786e56f01b1a),
    ("f32 sine_tracking/SMC", 0x4f3c2e944c2d3c44),
    ("f32 sine_tracking/FTSMC", 0xb8203660dde19483),
    ("f32 sine_tracking/GFTSMC", 0x6c98bcd12b48c931),
    ("f32 sine_tracking/NNFTSMC", 0xe54b4e14d4512232),
    ("f32 attitude_locking/PID", 0x6c87d6f519e0ed89),
    ("f32 attitude_locking/SMC", 0xf4ef864cb024a5be),
    ("f32 attitude_locking/FTSMC", 0x41df41817023a505),
    ("f32 attitude_locking/GFTSMC", 0x1d007fc9334036a6),
    ("f32 attitude_locking/NNFTSMC", 0x4369ea0e9b6fce79),
    ("f32 noisy_sine_tracking/PID", 0x74aedf17a3279d05),
    ("f32 noisy_sine_tracking/SMC", 0x3a4f1fead5d350d1),
    ("f32 noisy_sine_tracking/FTSMC", 0xc55c4a992fd25e1d),
    ("f32 noisy_sine_tracking/GFTSMC", 0xca92c1c5f3975a97),
    ("f32 noisy_sine_tracking/NNFTSMC", 0x1071a7f74e3ef5a1),
];

#[test]
fn default_runs_are_bit_for_bit_those_of_the_release() {
    let now: Vec<(String, u64)> = fingerprints::<f64>()
        .into_iter()
        .map(|(name, hash)| (format!("f64 {name}"), hash))
        .chain(
            fingerprints::<f32>()
                .into_iter()
                .map(|(name, hash)| (format!("f32 {name}"), hash)),
        )
        .collect();
    assert_eq!(now.len(), RELEASED.len());
    for ((name, hash), (released_name, released)) in now.iter().zip(RELEASED) {
        assert_eq!(name, released_name);
        assert_eq!(hash, released, "{name} differs from the release");
    }
}

#[test]
fn the_fingerprint_sees_a_one_sample_sensor_delay() {
    let mut params = sine_tracking::<f64>();
    params.sensors.rate.delay = 1;
    let (_, controller) = all_controllers::<f64>().into_iter().next().unwrap();
    let mut closed = ClosedLoop::new(default_plant(), controller, params).unwrap();
    let delayed = fingerprint(&run(&mut closed, 5000));
    assert_ne!(delayed, RELEASED[0].1);
}
