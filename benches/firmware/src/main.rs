//! The firmware cost of the core, measured on an emulated Cortex-M4F: the paper's NNFTSMC at
//! `f32` with a 1 N·m torque limit, built for `thumbv7em-none-eabihf` without `std` or a heap,
//! updated once per 1 ms tick on a damped attitude oscillation for `TICKS` ticks.
//!
//! Each `update` runs in `control`, out of line: `count.py` counts the instructions QEMU executes
//! from its entry until the return to `main`, and their kinds. The program prints a checksum of the torques and exits through semihosting with
//! success only if every update succeeded and the torques stayed within the limit.

#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use gimbalctl_core::{
    ControlOutput, Controller, Error, Measurement, Reference, SlidingMode, SlidingModeParams,
    TorqueLimit, Vector3,
};

/// Control ticks measured (1 kHz).
const TICKS: u32 = 200;
/// Control period, s.
const DT: f32 = 1e-3;
/// Torque limit, N·m.
const LIMIT: f32 = 1.0;

/// One controller update, kept out of line so that the trace shows where it starts: `count.py`
/// counts every instruction from its entry until execution is back in `main`.
#[inline(never)]
fn control(
    controller: &mut SlidingMode<f32, 7>,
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

#[entry]
fn main() -> ! {
    let mut params = SlidingModeParams::<f32, 7>::nnftsmc();
    params.torque_limit = TorqueLimit::uniform(LIMIT);
    let Ok(mut controller) = SlidingMode::new(params) else {
        hprintln!("the NNFTSMC preset did not validate");
        exit(debug::EXIT_FAILURE)
    };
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
        let result = control(&mut controller, &measured, &hold);
        match result {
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
    hprintln!("{} updates, torques summed: {:e}", TICKS, checksum);
    exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    })
}
