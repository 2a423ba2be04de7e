//! The sensors between the platform and the controller: an angle channel (the encoders on the
//! joints, or the attitude estimate of an IMU) and a rate channel (the gyro), each with a
//! bandwidth, a bias and its random walk, white noise given as a density, a quantization step
//! and a delay in samples. The paper's controller sees the true
//! state (plus the loop's noise); every part here is off by default, and then the measurement is
//! what it was, bit for bit.
//!
//! Each sample `t_k`, for each channel and axis, from the true value `x_k`:
//! 1. sensor dynamics: a first-order low-pass `ẏ = ω_c (x - y)` or a second-order one
//!    `ÿ = ω_c² (x - y) - 2ζ ω_c ẏ` (`ω_c = 2π·bandwidth`), advanced from `t_{k-1}` exactly for an
//!    input that moves linearly from `x_{k-1}` to `x_k` (first-order hold, exact for ramps; the
//!    true state is continuous, so a held input would add half a sample of lag). The filter
//!    starts settled at the first value;
//! 2. plus the bias `b_k` (a random walk, `b_{k+1} = b_k + σ_b √h n_k`) and white noise
//!    `σ_w/√h n_k` (`σ_w` the noise density, unit/√Hz, `σ_b` the bias instability's random walk,
//!    unit/s/√Hz; the discrete standard deviations of the IMU noise model that data sheets and
//!    calibration tools use), `n_k` standard normal draws of a seeded generator;
//! 3. quantized to the nearest multiple of the step (`q·round(v/q)`, error at most `q/2`);
//! 4. delayed by `delay` samples: the controller sees at `t_k` what the sensor read at
//!    `t_{k-delay}` (the reading at `t_0` before that).

use crate::Error;
use crate::math::{Real, Vector3, ensure_non_negative, lit};
use crate::signal::{NoiseKind, NoiseSource};

/// Longest delay a channel holds, samples (32 ms at 1 kHz).
pub const MAX_DELAY: usize = 32;
/// Largest damping ratio of a second-order sensor filter (far past any sensor's, and where
/// `2ζω_c` stays finite at any finite bandwidth the coefficients allow).
pub const MAX_DAMPING: f64 = 1000.0;

/// Order of a sensor's low-pass dynamics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FilterOrder {
    /// `ẏ = ω_c (x - y)`: -3 dB at the bandwidth. Default.
    #[default]
    First,
    /// `ÿ = ω_c² (x - y) - 2ζ ω_c ẏ`: -3 dB at the bandwidth for `ζ = 1/√2` (Butterworth).
    Second,
}

/// One sensor channel, the same on each axis but for the per-axis vectors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelParams<T> {
    /// Samples between a reading and the controller's use of it (≤ [`MAX_DELAY`]). Default 0.
    pub delay: u32,
    /// Quantization step per axis (an encoder's `2π / counts per revolution`), ≥ 0; 0: none.
    /// Default 0.
    pub quantization: Vector3<T>,
    /// Initial bias per axis. Default 0.
    pub bias: Vector3<T>,
    /// Bias random walk per axis, unit/s/√Hz (≥ 0). Default 0.
    pub bias_walk: Vector3<T>,
    /// White noise density per axis, unit/√Hz (≥ 0). Default 0.
    pub noise_density: Vector3<T>,
    /// Low-pass bandwidth, Hz (≥ 0; 0: none). Default 0.
    pub bandwidth: T,
    /// Order of the low-pass. Default [`FilterOrder::First`].
    pub filter_order: FilterOrder,
    /// Damping ratio of a second-order low-pass (> 0). Default `1/√2`.
    pub damping: T,
}

impl<T: Real> Default for ChannelParams<T> {
    /// A perfect sensor.
    fn default() -> Self {
        Self {
            delay: 0,
            quantization: Vector3::zeros(),
            bias: Vector3::zeros(),
            bias_walk: Vector3::zeros(),
            noise_density: Vector3::zeros(),
            bandwidth: T::zero(),
            filter_order: FilterOrder::First,
            damping: lit(core::f64::consts::FRAC_1_SQRT_2),
        }
    }
}

impl<T: Real> ChannelParams<T> {
    /// True when the channel changes what it measures.
    pub fn is_on(&self) -> bool {
        self.delay != 0
            || self.bandwidth != T::zero()
            || [
                &self.quantization,
                &self.bias,
                &self.bias_walk,
                &self.noise_density,
            ]
            .iter()
            .any(|v| v.iter().any(|x| *x != T::zero()))
    }

    fn validate(&self, names: &ChannelNames) -> Result<(), Error> {
        if self.delay as usize > MAX_DELAY {
            return Err(Error::invalid(
                names.delay,
                "at most MAX_DELAY (32) samples",
            ));
        }
        ensure_non_negative(&self.quantization, names.quantization)?;
        ensure_non_negative(&self.bias_walk, names.bias_walk)?;
        ensure_non_negative(&self.noise_density, names.noise_density)?;
        if !self.bias.iter().all(|b| b.is_finite()) {
            return Err(Error::invalid(names.bias, "finite"));
        }
        if !(self.bandwidth.is_finite() && self.bandwidth >= T::zero()) {
            return Err(Error::invalid(names.bandwidth, "finite and >= 0 (Hz)"));
        }
        if !(self.damping > T::zero() && self.damping <= lit(MAX_DAMPING)) {
            return Err(Error::invalid(names.damping, "> 0 and <= 1000"));
        }
        Ok(())
    }
}

/// The parameter names of one channel in errors.
struct ChannelNames {
    delay: &'static str,
    quantization: &'static str,
    bias: &'static str,
    bias_walk: &'static str,
    noise_density: &'static str,
    bandwidth: &'static str,
    damping: &'static str,
}

const ANGLE_NAMES: ChannelNames = ChannelNames {
    delay: "sensors.angle.delay",
    quantization: "sensors.angle.quantization",
    bias: "sensors.angle.bias",
    bias_walk: "sensors.angle.bias_walk",
    noise_density: "sensors.angle.noise_density",
    bandwidth: "sensors.angle.bandwidth",
    damping: "sensors.angle.damping",
};

const RATE_NAMES: ChannelNames = ChannelNames {
    delay: "sensors.rate.delay",
    quantization: "sensors.rate.quantization",
    bias: "sensors.rate.bias",
    bias_walk: "sensors.rate.bias_walk",
    noise_density: "sensors.rate.noise_density",
    bandwidth: "sensors.rate.bandwidth",
    damping: "sensors.rate.damping",
};

/// The angle channel (rad), the rate channel (rad/s) and the seed of their noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorParams<T> {
    /// The angle channel (an encoder's quantization, an estimator's delay).
    pub angle: ChannelParams<T>,
    /// The rate channel.
    pub rate: ChannelParams<T>,
    /// Seed of the sensors' own generator (independent of the loop's noise seed); the same seed
    /// gives the same readings bit for bit.
    pub seed: u64,
}

impl<T: Real> Default for SensorParams<T> {
    /// Perfect sensors.
    fn default() -> Self {
        Self {
            angle: ChannelParams::default(),
            rate: ChannelParams::default(),
            seed: 0,
        }
    }
}

impl<T: Real> SensorParams<T> {
    /// Validates both channels.
    pub fn validate(&self) -> Result<(), Error> {
        self.angle.validate(&ANGLE_NAMES)?;
        self.rate.validate(&RATE_NAMES)
    }

    /// True when either channel changes what it measures.
    pub fn is_on(&self) -> bool {
        self.angle.is_on() || self.rate.is_on()
    }
}

/// The readings of the last [`MAX_DELAY`] samples, newest last.
#[derive(Debug, Clone, Copy, PartialEq)]
struct DelayLine<T> {
    readings: [Vector3<T>; MAX_DELAY],
    /// Where the next reading goes.
    next: usize,
}

impl<T: Real> DelayLine<T> {
    fn new() -> Self {
        Self {
            readings: [Vector3::zeros(); MAX_DELAY],
            next: 0,
        }
    }

    /// The reading `delay` samples before `current` (`1 ≤ delay ≤ MAX_DELAY`, at least one
    /// reading pushed).
    fn before(&self, delay: usize) -> Vector3<T> {
        self.readings[(self.next + MAX_DELAY - delay) % MAX_DELAY]
    }

    fn push(&mut self, reading: Vector3<T>, first: bool) {
        if first {
            // Before the first reading the sensor reads the first reading.
            self.readings = [reading; MAX_DELAY];
        }
        self.readings[self.next] = reading;
        self.next = (self.next + 1) % MAX_DELAY;
    }
}

/// One channel's state between samples.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ChannelState<T> {
    /// Filter output and its derivative.
    filtered: [Vector3<T>; 2],
    /// The true value at the last sample.
    last_input: Vector3<T>,
    bias: Vector3<T>,
}

impl<T: Real> ChannelState<T> {
    /// Before the first sample: no reading yet, the initial bias.
    fn start(params: &ChannelParams<T>) -> Self {
        Self {
            filtered: [Vector3::zeros(); 2],
            last_input: Vector3::zeros(),
            bias: params.bias,
        }
    }
}

/// One channel at one sample, before it is committed.
#[derive(Debug, Clone, Copy)]
struct ChannelReading<T> {
    state: ChannelState<T>,
    reading: Vector3<T>,
    measured: Vector3<T>,
}

/// One channel: its parameters, discretization and state.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Channel<T> {
    params: ChannelParams<T>,
    low_pass: Option<Discretized<T>>,
    state: ChannelState<T>,
    delay_line: DelayLine<T>,
}

impl<T: Real> Channel<T> {
    fn new(params: ChannelParams<T>, h: T, names: &ChannelNames) -> Result<Self, Error> {
        Ok(Self {
            low_pass: Discretized::low_pass(&params, h, names.bandwidth)?,
            state: ChannelState::start(&params),
            delay_line: DelayLine::new(),
            params,
        })
    }

    /// Back to before the first sample.
    fn restart(&mut self) {
        self.state = ChannelState::start(&self.params);
        self.delay_line = DelayLine::new();
    }

    fn read(
        &self,
        input: &Vector3<T>,
        h: T,
        first: bool,
        noise: &mut NoiseSource,
    ) -> ChannelReading<T> {
        let p = &self.params;
        let mut state = self.state;
        let filtered = match (&self.low_pass, first) {
            (None, _) => *input,
            (Some(_), true) => {
                state.filtered = [*input, Vector3::zeros()];
                *input
            }
            (Some(d), false) => {
                let [y, rate] = state.filtered;
                let (from, step) = (state.last_input, input - state.last_input);
                let row = |r: usize| {
                    y * d.phi[(r, 0)]
                        + rate * d.phi[(r, 1)]
                        + from * d.gamma0[r]
                        + step * d.gamma1[r]
                };
                state.filtered = [row(0), row(1)];
                state.filtered[0]
            }
        };
        state.last_input = *input;
        let root_h = h.sqrt();
        let white = Vector3::from_fn(|i, _| p.noise_density[i] / root_h * noise.sample::<T>());
        let walk = Vector3::from_fn(|i, _| p.bias_walk[i] * root_h * noise.sample::<T>());
        let biased = filtered + self.state.bias + white;
        state.bias += walk;
        let reading = Vector3::from_fn(|i, _| {
            let q = p.quantization[i];
            if q == T::zero() {
                biased[i]
            } else {
                (biased[i] / q).round() * q
            }
        });
        let measured = match p.delay as usize {
            0 => reading,
            _ if first => reading,
            delay => self.delay_line.before(delay),
        };
        ChannelReading {
            state,
            reading,
            measured,
        }
    }

    fn commit(&mut self, reading: &ChannelReading<T>, first: bool) {
        self.state = reading.state;
        if self.params.delay != 0 {
            self.delay_line.push(reading.reading, first);
        }
    }
}

/// What both channels measure at one sample, to be committed once the sample succeeds.
#[derive(Debug, Clone)]
pub struct SensorReading<T> {
    angle: ChannelReading<T>,
    rate: ChannelReading<T>,
    noise: NoiseSource,
}

impl<T: Real> SensorReading<T> {
    /// The measured angles and rates.
    pub fn measured(&self) -> (Vector3<T>, Vector3<T>) {
        (self.angle.measured, self.rate.measured)
    }
}

/// The angle and rate channels of a loop, with their state.
#[derive(Debug, Clone)]
pub struct Sensors<T> {
    angle: Channel<T>,
    rate: Channel<T>,
    seed: u64,
    noise: NoiseSource,
    started: bool,
}

impl<T: Real> Sensors<T> {
    /// The sensors of `params` sampled every `h` seconds (a checked step), after validating
    /// `params` and their filters' coefficients at `h`.
    pub fn new(params: &SensorParams<T>, h: T) -> Result<Self, Error> {
        params.validate()?;
        Ok(Self {
            angle: Channel::new(params.angle, h, &ANGLE_NAMES)?,
            rate: Channel::new(params.rate, h, &RATE_NAMES)?,
            seed: params.seed,
            noise: NoiseSource::new(NoiseKind::Gaussian, params.seed),
            started: false,
        })
    }

    /// Back to before the first sample.
    pub fn reset(&mut self) {
        self.angle.restart();
        self.rate.restart();
        self.noise = NoiseSource::new(NoiseKind::Gaussian, self.seed);
        self.started = false;
    }

    /// What the sensors read from the true `angles` and `rates` at the next sample (`h` the
    /// sample time), without changing them; [`Sensors::commit`] makes it so.
    pub fn read(&self, angles: &Vector3<T>, rates: &Vector3<T>, h: T) -> SensorReading<T> {
        let first = !self.started;
        let mut noise = self.noise.clone();
        let angle = self.angle.read(angles, h, first, &mut noise);
        let rate = self.rate.read(rates, h, first, &mut noise);
        SensorReading { angle, rate, noise }
    }

    /// Takes `reading` (from [`Sensors::read`] on this state) as the sample's.
    pub fn commit(&mut self, reading: SensorReading<T>) {
        let first = !self.started;
        self.angle.commit(&reading.angle, first);
        self.rate.commit(&reading.rate, first);
        self.noise = reading.noise;
        self.started = true;
    }
}

mod filter;

use filter::Discretized;

#[cfg(test)]
mod tests;
