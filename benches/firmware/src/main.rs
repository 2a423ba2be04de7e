//! The firmware cost of the core, measured on an emulated Cortex-M4F: the paper's NNFTSMC at
//! `f32` with a 1 N·m torque limit, built for `thumbv7em-none-eabihf` without `std` or a heap,
//! updated once per 1 ms tick on a damped attitude oscillation for `TICKS` ticks; with the
//! crate's features, its ablation GFTSMC and the laws beyond the paper (GFTSMC-ESO, NNFTSMC-ESO,
//! STSMC, LADRC at their defaults) on the same ticks, one after another.
//!
//! Each `update` runs in `control`, out of line: `count.py` counts the instructions QEMU executes
//! from its entry until the return to `main`, and their kinds, law by law in the order of the
//! lines the program prints. The program prints a checksum of each law's torques and exits
//! through semihosting with success only if every update succeeded and the torques stayed within
//! the limit.

#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use gimbalctl_core::{ControlOutput, Controller, Error, Measurement, Reference, Vector3};
#[cfg(feature = "ladrc")]
use gimbalctl_core::{Ladrc, LadrcParams, TorqueLimit};

/// Control ticks measured (1 kHz).
const TICKS: u32 = 200;
/// Control period, s.
const DT: f32 = 1e-3;
/// Torque limit, N·m.
const LIMIT: f32 = 1.0;

/// One controller update, kept out of line so that the trace shows where it starts: `count.py`
/// counts every instruction from its entry until execution is back in `main`. One instance per
/// law's type, so each law runs its own code as a firmware using it alone would.
#[inline(never)]
fn control<C: Controller<f32>>(
    controller: &mut C,
    measured: &Measurement<f32>,
    hold: &Reference<f32>,
) -> Result<ControlOutput<f32>, Error> {
    controller.update(measured, hold, DT)
}

/// Ends the program: QEMU exits with the semihosting status.
fn exit(status: debug::ExitStatus) -> ! {
    debug::exit(status);
    loop {
        core::hint::spin_loop();
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    exit(debug::EXIT_FAILURE)
}

/// `TICKS` updates of `controller` on the damped oscillation: whether every one succeeded
/// within the limit, and the sum of the torques.
fn run<C: Controller<f32>>(controller: &mut C) -> (bool, f32) {
    let hold = Reference::angles(Vector3::zeros());
    // A 2 Hz oscillation decaying with a 0.5 s time constant, rotated one tick at a time
    // (cos and sin of 2π·2·1 ms by their series), so the inputs cost a few instructions.
    let angle = 4.0 * core::f32::consts::PI * DT;
    let (step_cos, step_sin) = (
        1.0 - angle * angle / 2.0,
        angle - angle * angle * angle / 6.0,
    );
    let decay = 0.998_001_f32;
    let (mut c, mut s) = (1.0_f32, 0.0_f32);
    let amplitude = Vector3::new(0.05_f32, -0.03, 0.02);
    let omega = 4.0 * core::f32::consts::PI;
    let (mut checksum, mut ok) = (0.0_f32, true);
    for _ in 0..TICKS {
        let measured = Measurement {
            angles: amplitude * c,
            rates: amplitude * (-omega * s - 2.0 * c),
        };
        match control(controller, &measured, &hold) {
            Ok(out) => {
                ok &= out.torque.amax() <= LIMIT;
                checksum += out.torque.sum();
            }
            Err(_) => ok = false,
        }
        (c, s) = (
            decay * (c * step_cos - s * step_sin),
            decay * (s * step_cos + c * step_sin),
        );
    }
    (ok, checksum)
}

fn report(name: &str, (ok, checksum): (bool, f32)) -> bool {
    hprintln!(
        "{}: {} updates, torques summed: {:e}",
        name,
        TICKS,
        checksum
    );
    ok
}

/// The sliding-mode laws: built from their preset with the shared limit and run.
#[cfg(any(
    feature = "nnftsmc",
    feature = "gftsmc",
    feature = "gftsmc_eso",
    feature = "nnftsmc_eso",
    feature = "stsmc"
))]
mod sliding {
    use super::{LIMIT, hprintln, report, run};
    pub use gimbalctl_core::SlidingModeParams;
    use gimbalctl_core::{SlidingMode, TorqueLimit};

    /// Runs `params` as a sliding-mode law and prints its line.
    pub fn sliding(name: &str, mut params: SlidingModeParams<f32, 7>) -> bool {
        params.torque_limit = TorqueLimit::uniform(LIMIT);
        let Ok(mut controller) = SlidingMode::new(params) else {
            hprintln!("{}: the preset did not validate", name);
            return false;
        };
        report(name, run(&mut controller))
    }
}

#[entry]
fn main() -> ! {
    let mut ok = true;
    #[cfg(feature = "nnftsmc")]
    {
        ok &= sliding::sliding("nnftsmc", sliding::SlidingModeParams::nnftsmc());
    }
    #[cfg(feature = "gftsmc")]
    {
        ok &= sliding::sliding("gftsmc", sliding::SlidingModeParams::gftsmc());
    }
    #[cfg(feature = "gftsmc_eso")]
    {
        ok &= sliding::sliding("gftsmc_eso", sliding::SlidingModeParams::gftsmc_eso());
    }
    #[cfg(feature = "nnftsmc_eso")]
    {
        ok &= sliding::sliding("nnftsmc_eso", sliding::SlidingModeParams::nnftsmc_eso());
    }
    #[cfg(feature = "stsmc")]
    {
        ok &= sliding::sliding("stsmc", sliding::SlidingModeParams::stsmc());
    }
    #[cfg(feature = "ladrc")]
    {
        let params = LadrcParams {
            torque_limit: TorqueLimit::uniform(LIMIT),
            ..LadrcParams::default()
        };
        ok &= match Ladrc::new(params) {
            Ok(mut controller) => report("ladrc", run(&mut controller)),
            Err(_) => false,
        };
    }
    exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    })
}
