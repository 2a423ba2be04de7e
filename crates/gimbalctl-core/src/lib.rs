#![cfg_attr(not(feature = "std"), no_std)]
#![doc = include_str!("../README.md")]

/// The nalgebra version the core is built on, for naming its matrix types.
pub use nalgebra;

pub mod actuator;
pub mod closed_loop;
pub mod controller;
pub mod error;
pub mod eso;
pub mod friction;
pub mod ladrc;
pub mod math;
pub mod metrics;
pub mod pid;
pub mod plant;
pub mod platform;
pub mod rbf;
pub mod sensor;
pub mod signal;
pub mod sliding;
pub mod td;

pub use actuator::{ActuatorParams, ActuatorState, Ripple};
pub use closed_loop::{ClosedLoop, LoopParams, ReferenceDerivatives, Sample};
pub use controller::{
    AnyController, ControlOutput, Controller, MAX_STEP, Measurement, Reference, TorqueLimit,
};
pub use error::Error;
pub use eso::{EsoForm, EsoParams, EsoState, ExtendedStateObserver};
pub use friction::{FrictionModel, FrictionParams, StribeckForm};
pub use ladrc::{Ladrc, LadrcParams};
pub use math::{Axis, Matrix3, Real, Vector3};
pub use metrics::{MetricsAccumulator, RunMetrics};
pub use pid::{DerivativeOn, Pid, PidParams};
pub use plant::{
    BaseMotion, COARSE_PERIODS, Derivative, Integrator, Plant, PlantInputs, PlantModel,
    PlantParams, PlantState, Stepping,
};
pub use platform::{
    DisturbanceInput, Dynamics, Frame, G32Reading, H11Reading, H33Reading, PlatformParams,
};
pub use rbf::{RbfNetwork, RbfParams};
pub use sensor::{ChannelParams, FilterOrder, SensorParams, Sensors};
pub use signal::{
    AnchoredSignal, AxisSignal, Chirp, Interpolation, NoiseKind, NoiseParams, NoiseSource,
    PreparedSignal, Profile, Ramp, Recorded, Series, Signal3, SineTerm, Step, Sweep, Waveform,
};
pub use sliding::{
    ErrorReference, ReachingParams, SlidingMode, SlidingModeParams, SuperTwistingParams,
    SurfaceParams,
};
pub use td::{
    Derivatives, TdParams, TrackingDifferentiator, TwoStageDifferentiator, TwoStageParams, fhan,
};

/// The Rust examples of the repository's README, compiled and run as doctests so that they stay
/// true as written (only under `cargo test`; the README is not part of the crate otherwise).
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct RepositoryReadme;
