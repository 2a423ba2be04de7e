//! A 1 kHz attitude-hold loop as firmware would run it: `f32`, no heap, parameters validated once
//! at start-up, one `update` per control tick. The plant stands in for the gimbal's sensors and
//! motors; on hardware, `read_imu` and `write_motors` would talk to the drivers.
//!
//! Run with `cargo run -p gimbalctl-core --example firmware_loop`.

use gimbalctl_core::{
    Controller, Error, Measurement, Plant, PlantParams, PlantState, Reference, SlidingMode,
    SlidingModeParams, TorqueLimit, Vector3,
};

fn main() -> Result<(), Error> {
    // Start-up: the paper's NNFTSMC with a 1 N·m actuator limit.
    let mut params = SlidingModeParams::<f32, 7>::nnftsmc();
    params.torque_limit = TorqueLimit::uniform(1.0);
    let mut controller = SlidingMode::new(params)?;
    let mut gimbal = Plant::new(
        PlantParams::default(),
        PlantState::at_rest(Vector3::new(0.05, -0.03, 0.02)),
    )?;
    let hold = Reference::angles(Vector3::zeros());
    let dt = 1e-3_f32;

    for tick in 0..2000u32 {
        let t = tick as f32 * dt;
        let measured: Measurement<f32> = *gimbal.state(); // read_imu()
        let torque = match controller.update(&measured, &hold, dt) {
            Ok(out) => out.torque,
            // A bad sample (non-finite reading): hold the motors at zero for this tick.
            Err(_) => Vector3::zeros(),
        };
        gimbal.step(&torque, t, dt, |_| Vector3::zeros())?; // write_motors(torque)
    }
    let error = gimbal.state().angles.amax();
    println!("largest angle error after 2 s: {error:.2e} rad");
    Ok(())
}
