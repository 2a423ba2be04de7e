//! Fixtures shared by the criterion benchmarks (`benches/core.rs`) and the allocation check
//! (`tests/no_alloc.rs`): the sine-tracking experiment of section 5.2 (`LoopParams::sine_tracking`)
//! at `f32` or `f64`, the five
//! controllers as the bindings build them, and recorded controller inputs.
//!
//! The experiment: `xd = sin(πt)` on every axis, `d_t = sin(πt) + 0.1 sin(20πt)` read as a torque,
//! no measurement noise, 1 kHz control, 5 s (5000 samples), RK4 plant with the default
//! (Table 1) platform and friction.

use gimbalctl_core::math::lit;
use gimbalctl_core::{
    AnyController, ClosedLoop, ControlOutput, Controller, FrictionModel, LoopParams, Measurement,
    Pid, PidParams, Plant, PlantParams, PlantState, Real, Reference, SlidingMode,
    SlidingModeParams, Stepping, Vector3,
};

/// Neurons of the NNFTSMC network (the paper's seven, as in the bindings).
pub const NEURONS: usize = 7;

/// Control sample time, s (1 kHz).
pub const SAMPLE_TIME: f64 = 1e-3;

/// Samples in one 5 s run at 1 kHz.
pub const RUN_SAMPLES: usize = 5000;

/// The controller type the bindings step: any controller of the core behind one enum.
pub type AnyCtl<T> = AnyController<T, NEURONS>;

/// The closed loop the bindings' `simulate` steps.
pub type Loop<T> = ClosedLoop<T, AnyCtl<T>>;

/// The five controllers of the paper's comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// PID with the default pole-placement gains.
    Pid,
    /// Classical SMC, `c = 45`, `K = 60`, boundary layer 1.4.
    Smc,
    /// FTSMC with the same gains as SMC.
    Ftsmc,
    /// GFTSMC with the paper's gains.
    Gftsmc,
    /// NNFTSMC with the paper's gains and network.
    Nnftsmc,
}

impl Kind {
    /// Every kind, in the paper's order.
    pub const ALL: [Self; 5] = [
        Self::Pid,
        Self::Smc,
        Self::Ftsmc,
        Self::Gftsmc,
        Self::Nnftsmc,
    ];

    /// Lower-case name, as in the controller tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Pid => "pid",
            Self::Smc => "smc",
            Self::Ftsmc => "ftsmc",
            Self::Gftsmc => "gftsmc",
            Self::Nnftsmc => "nnftsmc",
        }
    }

    /// A fresh controller of this kind.
    pub fn build<T: Real>(self) -> AnyCtl<T> {
        let (gain, switching, layer) = (
            Vector3::repeat(lit(45.0)),
            Vector3::repeat(lit(60.0)),
            lit(1.4),
        );
        let sliding = match self {
            Self::Pid => {
                return AnyController::Pid(
                    Pid::new(PidParams::default()).expect("valid PID preset"),
                );
            }
            Self::Smc => SlidingModeParams::smc(gain, switching, layer),
            Self::Ftsmc => SlidingModeParams::ftsmc(gain, switching, layer),
            Self::Gftsmc => SlidingModeParams::gftsmc(),
            Self::Nnftsmc => SlidingModeParams::nnftsmc(),
        };
        AnyController::SlidingMode(SlidingMode::new(sliding).expect("valid sliding-mode preset"))
    }
}

/// How the plant steps: the stepping mode and the sub-steps where it takes them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Steps {
    /// Adaptive (the default) or fixed.
    pub stepping: Stepping,
    /// Sub-steps per sample (where the friction needs them, with adaptive stepping).
    pub substeps: u32,
}

impl Steps {
    /// The plant's default: adaptive, 10 sub-steps where the friction needs them.
    pub const DEFAULT: Self = Self {
        stepping: Stepping::Adaptive,
        substeps: 10,
    };

    /// `substeps` on every sample.
    pub const fn fixed(substeps: u32) -> Self {
        Self {
            stepping: Stepping::Fixed,
            substeps,
        }
    }

    /// A name for benchmark ids: `adaptive_10`, `fixed_1`.
    pub fn name(self) -> String {
        let mode = match self.stepping {
            Stepping::Adaptive => "adaptive",
            Stepping::Fixed => "fixed",
        };
        format!("{mode}_{}", self.substeps)
    }
}

/// The default plant (Table 1, RK4) stepping as `steps` say with the friction `model`, at rest.
pub fn plant<T: Real>(steps: Steps, model: FrictionModel) -> Plant<T> {
    let mut params = PlantParams::<T> {
        substeps: steps.substeps,
        stepping: steps.stepping,
        ..PlantParams::default()
    };
    params.friction.model = model;
    Plant::new(params, PlantState::default()).expect("valid default plant")
}

/// `kind` on the default plant (default stick-slip friction) stepping as `steps` say, tracking
/// the sine of the experiment.
pub fn closed_loop<T: Real>(kind: Kind, steps: Steps) -> Loop<T> {
    let plant = plant(steps, FrictionModel::default());
    ClosedLoop::new(plant, kind.build(), LoopParams::sine_tracking()).expect("valid loop")
}

/// Steps `closed` `samples` times, returning the last sample's controller output.
///
/// # Panics
/// If a step fails: the experiment never reaches gimbal lock.
pub fn run<T: Real, C: Controller<T>>(
    closed: &mut ClosedLoop<T, C>,
    samples: usize,
) -> ControlOutput<T> {
    let mut last = ControlOutput::zero();
    for _ in 0..samples {
        last = closed.step().expect("the sine-tracking loop steps").output;
    }
    last
}

/// One sample of a recorded run: what the controller was given and the torque it applied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recorded<T> {
    /// `t_k`, s.
    pub time: T,
    /// The measured state.
    pub measurement: Measurement<T>,
    /// The reference angles alone, so a controller's differentiator derives the reference's rate
    /// and acceleration.
    pub reference: Reference<T>,
    /// The torque the controller applied over the sample.
    pub torque: Vector3<T>,
}

/// The first `samples` samples of an NNFTSMC sine-tracking run stepping as `steps` say.
pub fn recorded<T: Real>(samples: usize, steps: Steps) -> Vec<Recorded<T>> {
    let mut closed = closed_loop::<T>(Kind::Nnftsmc, steps);
    (0..samples)
        .map(|_| {
            let sample = closed.step().expect("the sine-tracking loop steps");
            Recorded {
                time: sample.time,
                measurement: sample.measurement,
                reference: Reference::angles(sample.reference),
                torque: sample.output.torque,
            }
        })
        .collect()
}
