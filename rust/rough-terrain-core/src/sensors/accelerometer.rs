//! The measurement chain of the validation experiments (section 3.3, Appendix A.4): a Crossbow
//! CXL04M3 three-axis accelerometer (Table A.6) read by a Pace Scientific XR440-M logger
//! (Table A.7).
//!
//! Per axis, in order:
//! 1. input: the specific force (acceleration minus gravity) at the mount point in body axes,
//!    m/s², one value per physics step (see [`specific_force_at_point`]);
//! 2. the sensor's DC-100 Hz bandwidth as a 2nd-order Butterworth low-pass
//!    ([`ButterworthLowPass2`]), run at the physics step;
//! 3. sample-and-hold at the logger's rate (200 Hz): the filtered signal, linearly interpolated
//!    to the exact sample instant k / f_s inside the physics step that crosses it;
//! 4. sensor noise, 10 mg rms, added to each sample;
//! 5. the sensor's output range: the output voltage 2.5 V + 0.5 V/g · a clipped to
//!    2.5 V ± 4 g · 0.5 V/g (switchable);
//! 6. the logger's 12-bit converter over 0-5 V, back to m/s².
//!
//! Not modelled: the 0.2 % FS non-linearity of Table A.6 (about 8 mg at full scale, below one
//! noise standard deviation) and cross-axis sensitivity. Misalignment, zero offsets, a
//! compliant mount and another bandwidth are unmodelled effects, off by default
//! ([`Accelerometer::for_robot`], `crate::unmodelled`).
//!
//! The model keeps its own clock (step count times dt) and draws noise from a caller-supplied
//! RNG only when it produces a sample, four 64-bit words per sample, so the same seed gives the
//! same bits. Nothing allocates.

use rand::Rng;

use crate::error::{check_positive, Result, SimError};
use crate::params::{AccelerometerParams, GRAVITY};

/// A 2nd-order Butterworth low-pass filter, discretised step-invariantly (zero-order hold)
/// for the physics step, in transposed direct form II.
///
/// Analog prototype H(s) = ω_c² / (s² + 2ζω_c s + ω_c²), ζ = 1/√2 (-3 dB and -90° at ω_c,
/// step overshoot exp(-π) = 4.32 %). The discretisation holds each input x_n constant over
/// the physics step (t_{n-1}, t_n] that it ends and integrates the analog filter exactly over
/// it. With σ = ζω_c, ω_d = ω_c √(1 - ζ²), E = exp(-σ dt), C = cos(ω_d dt), S = sin(ω_d dt):
///
/// y_n = b₀ x_n + b₁ x_{n-1} - a₁ y_{n-1} - a₂ y_{n-2},
/// b₀ = 1 - E (C + σ/ω_d S) (the analog step response after one step),
/// b₁ = E² + E (σ/ω_d S - C), a₁ = -2 E C, a₂ = E².
///
/// Properties: DC gain exactly 1 (b₀ + b₁ = 1 + a₁ + a₂); the output at every physics
/// instant is the analog step response exactly, so the overshoot of a step is the analog one
/// (4.317 % sampled at 1 ms); the gain at the corner is 1/√2 times the hold's
/// sinc(f_c dt) and aliasing: 0.696 at dt = 1 ms, 0.704 at 0.5 ms. The hold makes a smooth
/// input lead by dt/2 (the phase at f_c is -72° at 1 ms, -81° at 0.5 ms), a tenth of the
/// 200 Hz logger's period at 1 ms.
///
/// Why not the bilinear transform: pre-warped, it has exactly -3 dB and -90° at f_c, but its
/// step overshoot is 4.98 % at dt = 1 ms and 4.44 % at 0.5 ms (frequency warping; an ideally
/// band-limited discretisation gives 4.25 %), and the thesis's comparisons are of impact
/// transients. The first-order-hold equivalent is exact for piecewise-linear input but loses
/// the linear interpolation's gain, 0.684 at the corner at 1 ms. (Figures computed with
/// scipy.signal for 100 Hz.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ButterworthLowPass2 {
    b0: f64,
    b1: f64,
    b2: f64,
    a1: f64,
    a2: f64,
    s1: f64,
    s2: f64,
}

impl ButterworthLowPass2 {
    /// A filter with cutoff `cutoff_hz` (Hz) for the step `dt` (s), at rest at zero.
    /// Errors unless both are positive and the cutoff lies below the Nyquist frequency 1/(2 dt).
    pub fn new(cutoff_hz: f64, dt: f64) -> Result<Self> {
        check_positive("accelerometer.bandwidth_hz", cutoff_hz)?;
        check_positive("dt", dt)?;
        if cutoff_hz * dt >= 0.5 {
            return Err(SimError::invalid(
                "accelerometer.bandwidth_hz",
                cutoff_hz,
                format!(
                    "must lie below the Nyquist frequency 1/(2 dt) = {} Hz",
                    0.5 / dt
                ),
            ));
        }
        let zeta = std::f64::consts::FRAC_1_SQRT_2;
        let wc = std::f64::consts::TAU * cutoff_hz;
        let sigma = zeta * wc;
        let wd = wc * (1.0 - zeta * zeta).sqrt();
        let e = (-sigma * dt).exp();
        let (sn, cs) = (wd * dt).sin_cos();
        let r = sigma / wd;
        Ok(Self {
            b0: 1.0 - e * (cs + r * sn),
            b1: e * e + e * (r * sn - cs),
            b2: 0.0,
            a1: -2.0 * e * cs,
            a2: e * e,
            s1: 0.0,
            s2: 0.0,
        })
    }

    /// Sets the state to the steady state of a constant input `value` (the output is then
    /// `value` too), so a filter started on a resting robot has no start-up transient.
    pub fn reset(&mut self, value: f64) {
        // From y = x in y = b0 x + s1, s2' = b2 x - a2 y.
        self.s1 = value * (1.0 - self.b0);
        self.s2 = value * (self.b2 - self.a2);
    }

    /// Advances one step with input `x` and returns the output.
    #[inline]
    pub fn step(&mut self, x: f64) -> f64 {
        let y = self.b0 * x + self.s1;
        self.s1 = self.b1 * x - self.a1 * y + self.s2;
        self.s2 = self.b2 * x - self.a2 * y;
        y
    }
}

/// Which stages of the measurement chain are on. [`AccelerometerConfig::REALISTIC`] (the
/// default) has all of them; [`AccelerometerConfig::IDEAL`] none, so a sample is the input
/// itself at the sample instant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AccelerometerConfig {
    /// The DC-`bandwidth_hz` 2nd-order Butterworth low-pass.
    pub filter: bool,
    /// White noise of `noise_rms_g` rms on each sample.
    pub noise: bool,
    /// Clipping at ±`range_g` (at the sensor's output) and at the converter's rails.
    /// Off, the converter is taken as unbounded (the quantisation step stays), to see the
    /// unclipped signal.
    pub saturation: bool,
    /// The `adc_bits` converter over `adc_span_v`.
    pub quantisation: bool,
}

impl AccelerometerConfig {
    /// Every stage on: the instrument of the experiments.
    pub const REALISTIC: Self = Self {
        filter: true,
        noise: true,
        saturation: true,
        quantisation: true,
    };
    /// Every stage off: an ideal sampled channel.
    #[cfg(test)]
    pub const IDEAL: Self = Self {
        filter: false,
        noise: false,
        saturation: false,
        quantisation: false,
    };
}

impl Default for AccelerometerConfig {
    fn default() -> Self {
        Self::REALISTIC
    }
}

/// One logged reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelSample {
    /// Sample instant on the sensor's clock, s: k / sample_rate_hz, k = 1, 2, ...
    pub time: f64,
    /// Measured specific force per body axis, m/s² (after the whole chain).
    pub specific_force: [f64; 3],
}

/// The accelerometer and logger chain for three axes, driven at a fixed physics step.
#[derive(Debug, Clone)]
pub struct Accelerometer {
    config: AccelerometerConfig,
    dt: f64,
    sample_rate_hz: f64,
    /// Sensor output per m/s², V.
    volts_per_ms2: f64,
    /// Zero-g output, V.
    zero_v: f64,
    /// Output clip range of the sensor intersected with the converter's input span, V.
    clip_v: [f64; 2],
    /// Converter step, V.
    lsb_v: f64,
    /// Largest converter code.
    max_count: f64,
    /// Noise standard deviation, m/s².
    noise_ms2: f64,
    filters: [ButterworthLowPass2; 3],
    /// The unmodelled sensor effects (none: the nominal chain).
    effects: SensorEffects,
    /// Chain output before sampling at the previous step (for interpolation), m/s².
    previous: [f64; 3],
    steps: u64,
    next_sample: u64,
    /// Offset of the sample instants in sample periods: sample k is at (k + phase) / f_s
    /// (0: at k / f_s; see [`Accelerometer::start_at`]).
    phase: f64,
}

/// Sample instants are taken as crossed when the physics time is within this fraction of a
/// sample period of them, so that rounding of n·dt does not push a sample a step late.
const SAMPLE_TIME_TOLERANCE: f64 = 1e-9;

impl Accelerometer {
    /// A chain for the physics step `dt` (s), at rest with zero input at time 0.
    ///
    /// The zero-g output sits at the middle of the converter's span (**ASSUMPTION**: 2.5 V of a
    /// 0-5 V span, the CXL04M3's nominal zero with a 5 V supply; Table A.6 does not list it),
    /// which puts zero on a converter code. Errors (naming the field) unless the parameters are
    /// positive, `dt ≤ 1 / sample_rate_hz` (at most one sample per step) and, with the filter
    /// on, `bandwidth_hz < 1/(2 dt)`.
    pub fn new(params: &AccelerometerParams, dt: f64, config: AccelerometerConfig) -> Result<Self> {
        check_positive("dt", dt)?;
        check_positive("accelerometer.range_g", params.range_g)?;
        check_positive(
            "accelerometer.sensitivity_v_per_g",
            params.sensitivity_v_per_g,
        )?;
        check_positive("accelerometer.adc_span_v", params.adc_span_v)?;
        check_positive("accelerometer.sample_rate_hz", params.sample_rate_hz)?;
        if !params.noise_rms_g.is_finite() || params.noise_rms_g < 0.0 {
            return Err(SimError::invalid(
                "accelerometer.noise_rms_g",
                params.noise_rms_g,
                "must be finite and >= 0",
            ));
        }
        if !(1..=24).contains(&params.adc_bits) {
            return Err(SimError::invalid(
                "accelerometer.adc_bits",
                params.adc_bits,
                "must lie in 1..=24",
            ));
        }
        if dt * params.sample_rate_hz > 1.0 + SAMPLE_TIME_TOLERANCE {
            return Err(SimError::invalid(
                "dt",
                dt,
                format!(
                    "must not exceed the sample period 1/{} s (one sample per step at most)",
                    params.sample_rate_hz
                ),
            ));
        }
        let filter = if config.filter {
            ButterworthLowPass2::new(params.bandwidth_hz, dt)?
        } else {
            // Unused; any valid filter will do.
            ButterworthLowPass2::new(0.25 / dt, dt)?
        };
        let volts_per_ms2 = params.sensitivity_v_per_g / GRAVITY;
        let zero_v = 0.5 * params.adc_span_v;
        let swing = params.range_g * params.sensitivity_v_per_g;
        let counts = (1u64 << params.adc_bits) as f64;
        Ok(Self {
            config,
            dt,
            sample_rate_hz: params.sample_rate_hz,
            volts_per_ms2,
            zero_v,
            clip_v: [
                (zero_v - swing).max(0.0),
                (zero_v + swing).min(params.adc_span_v),
            ],
            lsb_v: params.adc_span_v / counts,
            max_count: counts - 1.0,
            noise_ms2: params.noise_rms_g * GRAVITY,
            filters: [filter; 3],
            effects: SensorEffects::default(),
            previous: [0.0; 3],
            steps: 0,
            next_sample: 1,
            phase: 0.0,
        })
    }

    /// Restarts the clock at 0 and puts the filters in the steady state of the constant input
    /// `input` (m/s², e.g. (0, 0, 9.81) for a level robot at rest), so no start-up transient
    /// appears. The next sample is at 1 / sample_rate_hz.
    pub fn reset(&mut self, input: [f64; 3]) {
        let input = self.effects.steady(input);
        for (f, &x) in self.filters.iter_mut().zip(input.iter()) {
            f.reset(x);
        }
        self.previous = input;
        self.steps = 0;
        self.next_sample = 1;
    }

    /// Advances the sensor's clock by one physics step; `input` is the specific force at the
    /// mount point (body axes, m/s²) at the *end* of the step. Returns the sample whose instant
    /// the step crossed, if any (the instant t_k lies in (t - dt, t]; with dt dividing the sample
    /// period the instant coincides with the end of the step).
    ///
    /// The noise is drawn from `rng` (e.g. a seeded `rand_chacha::ChaCha8Rng`), standard normal
    /// by the Box-Muller transform, only when a sample is produced and the noise stage is on.
    /// The noise is white from sample to sample with the rms of Table A.6: this is white noise
    /// band-limited to f_s/2 (100 Hz at 200 Hz, the sensor's own band) and sampled at f_s.
    #[inline]
    pub fn step<R: Rng + ?Sized>(&mut self, input: [f64; 3], rng: &mut R) -> Option<AccelSample> {
        self.steps += 1;
        let mut current = if self.effects.is_empty() {
            input
        } else {
            self.effects.step(input)
        };
        if self.config.filter {
            for (y, f) in current.iter_mut().zip(self.filters.iter_mut()) {
                *y = f.step(*y);
            }
        }
        let step_fraction = self.dt * self.sample_rate_hz;
        // How far, in sample periods, the end of this step lies past the next sample instant.
        let past = self.steps as f64 * step_fraction - (self.next_sample as f64 + self.phase);
        let sample = if past >= -SAMPLE_TIME_TOLERANCE {
            // Position of the instant inside the step: 0 at its start, 1 at its end.
            let alpha = (1.0 - past / step_fraction).clamp(0.0, 1.0);
            let mut out = [0.0; 3];
            for i in 0..3 {
                out[i] = self.previous[i] + alpha * (current[i] - self.previous[i]);
            }
            if self.config.noise && self.noise_ms2 > 0.0 {
                let (z0, z1) = standard_normal_pair(rng);
                let (z2, _) = standard_normal_pair(rng);
                out[0] += self.noise_ms2 * z0;
                out[1] += self.noise_ms2 * z1;
                out[2] += self.noise_ms2 * z2;
            }
            for v in out.iter_mut() {
                *v = self.convert(*v);
            }
            let time = (self.next_sample as f64 + self.phase) / self.sample_rate_hz;
            self.next_sample += 1;
            Some(AccelSample {
                time,
                specific_force: out,
            })
        } else {
            None
        };
        self.previous = current;
        sample
    }

    /// Output range clip and conversion of one noisy sample, m/s² -> V -> counts -> m/s².
    #[inline]
    fn convert(&self, a: f64) -> f64 {
        if !self.config.saturation && !self.config.quantisation {
            return a;
        }
        let mut v = self.zero_v + a * self.volts_per_ms2;
        if self.config.saturation {
            v = v.clamp(self.clip_v[0], self.clip_v[1]);
        }
        if self.config.quantisation {
            // Rounding to the nearest code (a mid-tread converter with its half-step offset
            // calibrated out, as a zeroed logger reads).
            let mut c = (v / self.lsb_v).round();
            if self.config.saturation {
                c = c.clamp(0.0, self.max_count);
            }
            v = c * self.lsb_v;
        }
        (v - self.zero_v) / self.volts_per_ms2
    }

    /// The chain of `params.accelerometer` with the unmodelled sensor effects of
    /// `params.unmodelled` (`crate::unmodelled`): the misalignment rotates the specific force
    /// into the sensor's axes, the mount resonance filters it, the bias offsets it, and the
    /// bandwidth replaces the low-pass's cutoff, in that order and all before the low-pass.
    /// (The lever arm moves the point the specific force is taken at: `vehicle::VehicleModel`.)
    /// With every sensor effect off this is [`Accelerometer::new`]. Errors name the effect's
    /// parameter when its frequency lies at or above the Nyquist frequency 1/(2 dt).
    pub fn for_robot(
        params: &crate::params::RobotParams,
        dt: f64,
        config: AccelerometerConfig,
    ) -> Result<Self> {
        let u = &params.unmodelled;
        let mut p = params.accelerometer.clone();
        let cutoff = u.sensor_bandwidth.cutoff;
        if cutoff > 0.0 {
            if cutoff * dt >= 0.5 {
                return Err(nyquist("unmodelled.sensor_bandwidth.cutoff", cutoff, dt));
            }
            p.bandwidth_hz = cutoff;
        }
        let mut acc = Self::new(&p, dt, config)?;
        acc.effects = SensorEffects::new(params, dt)?;
        Ok(acc)
    }

    /// Moves the sample instants so that the first lies at `t0` (s, >= 0) on the sensor's
    /// clock and the others follow every sample period: a logger started at its own time, not
    /// synchronised with the run. At `t0` = one sample period this is the default timing.
    pub fn start_at(&mut self, t0: f64) -> Result<()> {
        crate::error::check_non_negative("logger.start", t0)?;
        self.phase = t0 * self.sample_rate_hz - 1.0;
        self.next_sample = 1;
        Ok(())
    }

    /// The unmodelled sensor effects of the chain.
    pub fn effects(&self) -> &SensorEffects {
        &self.effects
    }

    /// The sensor's clock, s: steps taken times dt.
    #[cfg(test)]
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.dt
    }

    /// The physics step the chain was built for, s.
    #[cfg(test)]
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// One converter count in m/s²: span / 2^bits / sensitivity · g (5/4096/0.5 g = 0.0240
    /// m/s² at the defaults).
    #[cfg(test)]
    pub fn count_step(&self) -> f64 {
        self.lsb_v / self.volts_per_ms2
    }

    /// Largest reading magnitude with saturation on, m/s²: the clip level before quantisation
    /// (range_g · g when the range fits the converter's span).
    #[cfg(test)]
    pub fn full_scale(&self) -> f64 {
        (self.clip_v[1] - self.zero_v).min(self.zero_v - self.clip_v[0]) / self.volts_per_ms2
    }
}

fn nyquist(field: &str, hz: f64, dt: f64) -> SimError {
    SimError::invalid(
        field,
        hz,
        format!(
            "must lie below the Nyquist frequency 1/(2 dt) = {} Hz",
            0.5 / dt
        ),
    )
}

/// The mount resonance of `unmodelled.mount_resonance`: the base-excitation transmissibility
/// H(s) = (2ζω s + ω²) / (s² + 2ζω s + ω²) of a sensor on a compliant mount, per axis,
/// discretised step-invariantly like [`ButterworthLowPass2`] (the input held over the step it
/// ends, the analog system integrated exactly over it: the matrix exponential of its
/// controllable canonical form). DC gain 1; at ω the gain is √(1 + 4ζ²) / (2ζ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MountResonance {
    phi: [[f64; 2]; 2],
    gamma: [f64; 2],
    c: [f64; 2],
    omega2: f64,
    state: [[f64; 2]; 3],
}

impl MountResonance {
    /// A mount of natural frequency `frequency_hz` (> 0, below 1/(2 dt)) and damping ratio
    /// `damping` (>= 0) for the step `dt`, at rest.
    pub fn new(frequency_hz: f64, damping: f64, dt: f64) -> Result<Self> {
        check_positive("unmodelled.mount_resonance.frequency", frequency_hz)?;
        crate::error::check_non_negative("unmodelled.mount_resonance.damping", damping)?;
        if frequency_hz * dt >= 0.5 {
            return Err(nyquist(
                "unmodelled.mount_resonance.frequency",
                frequency_hz,
                dt,
            ));
        }
        let w = std::f64::consts::TAU * frequency_hz;
        let (w2, two_zw) = (w * w, 2.0 * damping * w);
        // [[A, B], [0, 0]] dt, A = [[0, 1], [-w², -2ζw]], B = (0, 1): its exponential holds
        // Φ = exp(A dt) and Γ = ∫ exp(A t) dt B.
        let m = nalgebra::Matrix3::new(0.0, dt, 0.0, -w2 * dt, -two_zw * dt, dt, 0.0, 0.0, 0.0);
        let e = m.exp();
        Ok(Self {
            phi: [[e[(0, 0)], e[(0, 1)]], [e[(1, 0)], e[(1, 1)]]],
            gamma: [e[(0, 2)], e[(1, 2)]],
            c: [w2, two_zw],
            omega2: w2,
            state: [[0.0; 2]; 3],
        })
    }

    /// Sets each axis to the steady state of the constant input `value` (output = input).
    pub fn reset(&mut self, value: [f64; 3]) {
        for (s, v) in self.state.iter_mut().zip(value) {
            *s = [v / self.omega2, 0.0];
        }
    }

    /// Advances one step with input `x` per axis; returns the output.
    #[inline]
    pub fn step(&mut self, x: [f64; 3]) -> [f64; 3] {
        let mut y = [0.0; 3];
        for ((s, xi), yi) in self.state.iter_mut().zip(x).zip(y.iter_mut()) {
            let a = self.phi[0][0] * s[0] + self.phi[0][1] * s[1] + self.gamma[0] * xi;
            let b = self.phi[1][0] * s[0] + self.phi[1][1] * s[1] + self.gamma[1] * xi;
            *s = [a, b];
            *yi = self.c[0] * a + self.c[1] * b;
        }
        y
    }
}

/// The unmodelled effects of the measurement chain ahead of its low-pass
/// ([`Accelerometer::for_robot`]): misalignment, mount resonance, bias. Empty: nothing.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorEffects {
    /// Rotation from body to sensor axes (f_sensor = R f_body), when misaligned.
    rotation: Option<[[f64; 3]; 3]>,
    mount: Option<MountResonance>,
    bias: [f64; 3],
}

impl SensorEffects {
    /// The effects of `params.unmodelled` for the step `dt`.
    pub fn new(params: &crate::params::RobotParams, dt: f64) -> Result<Self> {
        let u = &params.unmodelled;
        let m = &u.accel_misalignment;
        let rotation = if m.roll != 0.0 || m.pitch != 0.0 || m.yaw != 0.0 {
            // The sensor's axes are the body's rotated by R = Rz(yaw) Ry(pitch) Rx(roll):
            // a body vector reads Rᵀ f in them.
            let r = nalgebra::Rotation3::from_euler_angles(m.roll, m.pitch, m.yaw);
            let t = r.matrix().transpose();
            Some([
                [t[(0, 0)], t[(0, 1)], t[(0, 2)]],
                [t[(1, 0)], t[(1, 1)], t[(1, 2)]],
                [t[(2, 0)], t[(2, 1)], t[(2, 2)]],
            ])
        } else {
            None
        };
        let r = &u.mount_resonance;
        let mount = if r.frequency > 0.0 {
            Some(MountResonance::new(r.frequency, r.damping, dt)?)
        } else {
            None
        };
        let b = &u.accel_bias;
        Ok(Self {
            rotation,
            mount,
            bias: [b.x, b.y, b.z],
        })
    }

    /// No effect on.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.rotation.is_none() && self.mount.is_none() && self.bias == [0.0; 3]
    }

    /// A body-axes vector in the sensor's axes (the identity without misalignment): for the
    /// accelerometer and for a gyro on the same board.
    #[inline]
    pub fn in_sensor_axes(&self, v: [f64; 3]) -> [f64; 3] {
        match &self.rotation {
            None => v,
            Some(r) => [0, 1, 2].map(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2]),
        }
    }

    /// One step of the effects on the specific force `input` (body axes).
    #[inline]
    fn step(&mut self, input: [f64; 3]) -> [f64; 3] {
        let mut f = self.in_sensor_axes(input);
        if let Some(m) = self.mount.as_mut() {
            f = m.step(f);
        }
        if self.bias != [0.0; 3] {
            for (v, b) in f.iter_mut().zip(self.bias) {
                *v += b;
            }
        }
        f
    }

    /// The output of the effects in the steady state of a constant input, the mount at rest
    /// there.
    fn steady(&mut self, input: [f64; 3]) -> [f64; 3] {
        if self.is_empty() {
            return input;
        }
        let f = self.in_sensor_axes(input);
        if let Some(m) = self.mount.as_mut() {
            m.reset(f);
        }
        [0, 1, 2].map(|i| f[i] + self.bias[i])
    }
}

/// Two independent standard normal variates by the Box-Muller transform from two uniform
/// variates in (0, 1] (53-bit, from two 64-bit words of `rng`).
#[inline]
fn standard_normal_pair<R: Rng + ?Sized>(rng: &mut R) -> (f64, f64) {
    const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
    let u1 = ((rng.next_u64() >> 11) as f64 + 1.0) * SCALE;
    let u2 = (rng.next_u64() >> 11) as f64 * SCALE;
    let r = (-2.0 * u1.ln()).sqrt();
    let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
    (r * c, r * s)
}

/// Specific force at a point fixed on the body, in body axes, m/s²: what an ideal
/// accelerometer there measures,
///
/// f = a_cg + α × r + ω × (ω × r) - g,
///
/// with `accel_cg` the inertial acceleration of the centre of mass, `angular_velocity` ω and
/// `angular_acceleration` α of the body, and `gravity` the gravity vector (0, 0, -9.81) in the
/// world, all resolved in body axes; `point` is r, the point relative to the CG (e.g.
/// `AccelerometerParams::mount`). A robot at rest on level ground reads (0, 0, +9.81).
#[inline]
pub fn specific_force_at_point(
    accel_cg: [f64; 3],
    angular_velocity: [f64; 3],
    angular_acceleration: [f64; 3],
    gravity: [f64; 3],
    point: [f64; 3],
) -> [f64; 3] {
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let tangential = cross(angular_acceleration, point);
    let centripetal = cross(angular_velocity, cross(angular_velocity, point));
    let mut f = [0.0; 3];
    for i in 0..3 {
        f[i] = accel_cg[i] + tangential[i] + centripetal[i] - gravity[i];
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use std::f64::consts::{PI, SQRT_2};

    fn params() -> AccelerometerParams {
        AccelerometerParams::default()
    }

    /// Amplitude and phase of a filter's steady response to a unit sine at `f` Hz, from a
    /// least-squares projection on sin and cos over whole periods after settling.
    fn sine_response(f: f64, dt: f64) -> (f64, f64) {
        let mut lp = ButterworthLowPass2::new(100.0, dt).unwrap();
        let period_steps = (1.0 / (f * dt)).round() as usize;
        let settle = 200 * period_steps;
        let (mut s, mut c) = (0.0, 0.0);
        let total = settle + 100 * period_steps;
        for n in 0..total {
            let t = n as f64 * dt;
            let y = lp.step((2.0 * PI * f * t).sin());
            if n >= settle {
                s += y * (2.0 * PI * f * t).sin();
                c += y * (2.0 * PI * f * t).cos();
            }
        }
        let m = (total - settle) as f64 / 2.0;
        let (s, c) = (s / m, c / m);
        ((s * s + c * c).sqrt(), c.atan2(s))
    }

    #[test]
    fn butterworth_is_minus_3_db_at_the_corner() {
        for &dt in &[1e-3, 5e-4] {
            let (gain, phase) = sine_response(100.0, dt);
            assert!((gain - 1.0 / SQRT_2).abs() < 0.02, "dt {dt}: gain {gain}");
            // Analog -90 deg, plus the half-step lead of holding x_n over the step it ends:
            // +360 f dt / 2 (18 deg at 1 ms, 9 deg at 0.5 ms).
            let expected = -PI / 2.0 + PI * 100.0 * dt;
            assert!(
                (phase - expected).abs() < 1.5f64.to_radians(),
                "dt {dt}: phase {phase}"
            );
            // Inside the band the Butterworth is flat: |H| = 1/sqrt(1 + (f/fc)^4) = 0.99920 at
            // 20 Hz, times the hold's sinc(f dt) (0.99934 at 1 ms).
            let (gain, _) = sine_response(20.0, dt);
            let x = PI * 20.0 * dt;
            let expected = x.sin() / x / (1.0 + 0.2f64.powi(4)).sqrt();
            assert!((gain - expected).abs() < 5e-4, "{gain} vs {expected}");
            // Above the corner it rolls off at 40 dB/decade: analog 1/sqrt(17) at 200 Hz,
            // less the hold's attenuation.
            let (gain, _) = sine_response(200.0, dt);
            assert!(
                gain < 1.0 / 17f64.sqrt() && gain > 0.85 / 17f64.sqrt(),
                "{gain}"
            );
        }
    }

    #[test]
    fn butterworth_step_response_is_the_analog_one_at_every_step() {
        // Analog step response of wc^2 / (s^2 + sqrt2 wc s + wc^2):
        // g(t) = 1 - exp(-s t) (cos(wd t) + sin(wd t)), s = wd = wc / sqrt2; its peak is
        // exp(-pi) = 4.32 % at t = pi / wd = 7.07 ms for 100 Hz.
        let wc = 2.0 * PI * 100.0;
        let sw = wc / SQRT_2;
        let g = |t: f64| 1.0 - (-sw * t).exp() * ((sw * t).cos() + (sw * t).sin());
        for &dt in &[1e-3, 5e-4, 1e-4] {
            let mut lp = ButterworthLowPass2::new(100.0, dt).unwrap();
            let (mut peak, mut t_peak) = (0.0, 0.0);
            for n in 1..=(0.05 / dt) as usize {
                let y = lp.step(1.0);
                let t = n as f64 * dt;
                assert!((y - g(t)).abs() < 1e-12, "dt {dt} t {t}: {y} vs {}", g(t));
                if y > peak {
                    peak = y;
                    t_peak = t;
                }
            }
            let overshoot = peak - 1.0;
            assert!(
                (overshoot - (-PI).exp()).abs() < 1e-3,
                "dt {dt}: {overshoot}"
            );
            assert!(
                (t_peak - PI / sw).abs() <= 0.5 * dt + 1e-12,
                "dt {dt}: {t_peak}"
            );
        }
    }

    #[test]
    fn filter_reset_is_a_steady_state() {
        let mut lp = ButterworthLowPass2::new(100.0, 1e-3).unwrap();
        lp.reset(9.81);
        for _ in 0..10 {
            assert!((lp.step(9.81) - 9.81).abs() < 1e-12);
        }
        assert!(ButterworthLowPass2::new(600.0, 1e-3).is_err());
    }

    fn run(
        acc: &mut Accelerometer,
        input: [f64; 3],
        seconds: f64,
        rng: &mut ChaCha8Rng,
    ) -> Vec<AccelSample> {
        let n = (seconds / acc.dt()).round() as usize;
        (0..n).filter_map(|_| acc.step(input, rng)).collect()
    }

    #[test]
    fn dc_gain_is_one_within_a_count() {
        let p = params();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let quiet = AccelerometerConfig {
            noise: false,
            ..AccelerometerConfig::REALISTIC
        };
        let mut acc = Accelerometer::new(&p, 1e-3, quiet).unwrap();
        let input = [1.5 * GRAVITY, -0.37 * GRAVITY, 9.81];
        let samples = run(&mut acc, input, 0.5, &mut rng);
        let q = acc.count_step();
        for s in &samples[20..] {
            for (got, want) in s.specific_force.iter().zip(input.iter()) {
                assert!((got - want).abs() <= q, "{s:?}");
            }
        }
        // With noise the mean over many samples is within half a count (standard error of
        // the mean: 10 mg / sqrt(4000) = 0.16 mg = 0.065 counts).
        let mut acc = Accelerometer::new(&p, 1e-3, AccelerometerConfig::REALISTIC).unwrap();
        acc.reset(input);
        let samples = run(&mut acc, input, 20.0, &mut rng);
        for (i, want) in input.iter().enumerate() {
            let mean =
                samples.iter().map(|s| s.specific_force[i]).sum::<f64>() / samples.len() as f64;
            assert!((mean - want).abs() < 0.5 * q, "axis {i}: {mean}");
        }
    }

    #[test]
    fn noise_has_ten_mg_rms_through_the_whole_chain() {
        let p = params();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut acc = Accelerometer::new(&p, 1e-3, AccelerometerConfig::REALISTIC).unwrap();
        let samples = run(&mut acc, [0.0; 3], 100.0, &mut rng);
        assert_eq!(samples.len(), 20_000);
        let sigma = p.noise_rms_g * GRAVITY;
        for i in 0..3 {
            let n = samples.len() as f64;
            let rms = (samples
                .iter()
                .map(|s| s.specific_force[i].powi(2))
                .sum::<f64>()
                / n)
                .sqrt();
            // Quantisation adds q^2/12 (10.02 mg rms in all); the estimate's standard error
            // is 0.5 %.
            assert!((rms / sigma - 1.0).abs() < 0.1, "axis {i}: rms {rms}");
            assert!((rms / sigma - 1.0).abs() < 0.03, "axis {i}: rms {rms}");
        }
    }

    #[test]
    fn noise_is_white_gaussian_and_independent_across_axes() {
        let p = params();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let cfg = AccelerometerConfig {
            noise: true,
            ..AccelerometerConfig::IDEAL
        };
        let mut acc = Accelerometer::new(&p, 5e-4, cfg).unwrap();
        let samples = run(&mut acc, [0.0; 3], 100.0, &mut rng);
        let n = samples.len() as f64;
        let sigma = p.noise_rms_g * GRAVITY;
        for i in 0..3 {
            let x: Vec<f64> = samples.iter().map(|s| s.specific_force[i]).collect();
            let mean = x.iter().sum::<f64>() / n;
            let var = x.iter().map(|v| v * v).sum::<f64>() / n;
            assert!(mean.abs() < 4.0 * sigma / n.sqrt(), "axis {i}: mean {mean}");
            assert!(
                (var.sqrt() / sigma - 1.0).abs() < 0.02,
                "axis {i}: {}",
                var.sqrt()
            );
            // White: lag-1 autocorrelation within 4 standard errors (1/sqrt(n)) of 0.
            let r1 = x.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (n * var);
            assert!(r1.abs() < 4.0 / n.sqrt(), "axis {i}: r1 {r1}");
            // Gaussian: P(|z| < 1) = 0.6827 and P(|z| < 2) = 0.9545 (binomial standard errors
            // 0.0033 and 0.0015); excess kurtosis 0 (standard error sqrt(24/n) = 0.035).
            let within = |k: f64| x.iter().filter(|v| v.abs() < k * sigma).count() as f64 / n;
            assert!(
                (within(1.0) - 0.6827).abs() < 0.013,
                "axis {i}: {}",
                within(1.0)
            );
            assert!(
                (within(2.0) - 0.9545).abs() < 0.006,
                "axis {i}: {}",
                within(2.0)
            );
            let kurt = x.iter().map(|v| v.powi(4)).sum::<f64>() / n / (var * var) - 3.0;
            assert!(kurt.abs() < 0.14, "axis {i}: excess kurtosis {kurt}");
        }
        for (i, j) in [(0, 1), (0, 2), (1, 2)] {
            let r = samples
                .iter()
                .map(|s| s.specific_force[i] * s.specific_force[j])
                .sum::<f64>()
                / (n * sigma * sigma);
            assert!(r.abs() < 4.0 / n.sqrt(), "axes {i} {j}: {r}");
        }
    }

    #[test]
    fn quantisation_step_is_span_over_4096_over_sensitivity() {
        let p = params();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let cfg = AccelerometerConfig {
            quantisation: true,
            ..AccelerometerConfig::IDEAL
        };
        let mut acc = Accelerometer::new(&p, 1e-3, cfg).unwrap();
        let q = 5.0 / 4096.0 / 0.5 * GRAVITY;
        assert!((acc.count_step() - q).abs() < 1e-15);
        // A slow ramp over 0..0.5 g: the readings are multiples of q, and consecutive distinct
        // readings differ by exactly one q.
        let mut values = Vec::new();
        for n in 1..=2000 {
            let a = 0.5 * GRAVITY * n as f64 / 2000.0;
            if let Some(s) = acc.step([a, -a, 0.0], &mut rng) {
                values.push(s.specific_force);
            }
        }
        let mut distinct: Vec<f64> = values.iter().map(|v| v[0]).collect();
        distinct.dedup();
        assert!(distinct.len() > 150);
        for w in distinct.windows(2) {
            assert!((w[1] - w[0] - q).abs() < 1e-9, "{} -> {}", w[0], w[1]);
        }
        for v in &values {
            let k = v[0] / q;
            assert!((k - k.round()).abs() < 1e-9, "{k}");
            assert_eq!(v[2], 0.0); // zero is a code
            assert!((v[1] + v[0]).abs() <= q + 1e-12);
        }
    }

    #[test]
    fn saturation_reads_full_scale_and_can_be_switched_off() {
        let p = params();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut acc = Accelerometer::new(&p, 1e-3, AccelerometerConfig::REALISTIC).unwrap();
        let q = acc.count_step();
        assert!((acc.full_scale() - 4.0 * GRAVITY).abs() < 1e-12);
        let input = [10.0 * GRAVITY, -10.0 * GRAVITY, 3.9 * GRAVITY];
        let samples = run(&mut acc, input, 0.5, &mut rng);
        for s in &samples[20..] {
            assert!((s.specific_force[0] - 4.0 * GRAVITY).abs() <= q, "{s:?}");
            assert!((s.specific_force[1] + 4.0 * GRAVITY).abs() <= q, "{s:?}");
            // 3.9 g is inside the range: noise passes.
            assert!(
                (s.specific_force[2] - 3.9 * GRAVITY).abs() < 6.0 * 0.01 * GRAVITY,
                "{s:?}"
            );
        }
        let cfg = AccelerometerConfig {
            saturation: false,
            noise: false,
            ..AccelerometerConfig::REALISTIC
        };
        let mut acc = Accelerometer::new(&p, 1e-3, cfg).unwrap();
        let samples = run(&mut acc, input, 0.5, &mut rng);
        let last = samples.last().unwrap().specific_force;
        assert!((last[0] - 10.0 * GRAVITY).abs() <= q && (last[1] + 10.0 * GRAVITY).abs() <= q);
    }

    #[test]
    fn two_hundred_samples_per_second_at_exact_instants() {
        let p = params();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        for &dt in &[1e-3, 5e-4, 3e-4, 1e-4, 5e-3] {
            let mut acc = Accelerometer::new(&p, dt, AccelerometerConfig::IDEAL).unwrap();
            let mut count = 0;
            // Enough steps to reach t = 1 s (3334 of 0.3 ms).
            let n = (1.0 / dt - 1e-6).ceil() as usize;
            for k in 1..=n {
                let t = k as f64 * dt;
                // Ideal channel on a ramp: the reading is the input at the sample instant.
                if let Some(s) = acc.step([t, 2.0 * t, -t], &mut rng) {
                    count += 1;
                    let expected = count as f64 / 200.0;
                    assert!((s.time - expected).abs() < 1e-12, "dt {dt}");
                    assert!(
                        (s.specific_force[0] - expected).abs() < 1e-12,
                        "dt {dt}: {s:?}"
                    );
                    assert!((s.specific_force[1] - 2.0 * expected).abs() < 1e-12);
                    assert!(s.time <= t + 1e-12 && s.time > t - dt);
                }
            }
            assert_eq!(count, 200, "dt {dt}");
            assert!(acc.time() >= 1.0 - 1e-12 && acc.time() < 1.0 + dt);
        }
        assert!(Accelerometer::new(&p, 6e-3, AccelerometerConfig::IDEAL).is_err());
    }

    #[test]
    fn same_seed_same_bits_and_other_seed_differs() {
        let p = params();
        let record = |seed: u64| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut acc = Accelerometer::new(&p, 5e-4, AccelerometerConfig::REALISTIC).unwrap();
            acc.reset([0.0, 0.0, GRAVITY]);
            let mut bits = Vec::new();
            for n in 0..4000 {
                let t = n as f64 * 5e-4;
                let input = [
                    3.0 * (40.0 * t).sin(),
                    0.1,
                    GRAVITY + 20.0 * (90.0 * t).cos(),
                ];
                if let Some(s) = acc.step(input, &mut rng) {
                    bits.extend(s.specific_force.iter().map(|v| v.to_bits()));
                }
            }
            bits
        };
        let a = record(42);
        assert_eq!(a.len(), 3 * 400);
        assert_eq!(a, record(42));
        assert_ne!(a, record(43));
    }

    #[test]
    fn specific_force_kinematics() {
        let g = [0.0, 0.0, -GRAVITY];
        // At rest, level: +g on z.
        assert_eq!(
            specific_force_at_point([0.0; 3], [0.0; 3], [0.0; 3], g, [0.1, 0.2, 0.3]),
            [0.0, 0.0, GRAVITY]
        );
        // Spinning about z at w with the point at x = r: centripetal -w^2 r on x.
        let f = specific_force_at_point(
            [0.0; 3],
            [0.0, 0.0, 3.0],
            [0.0; 3],
            [0.0; 3],
            [0.5, 0.0, 0.0],
        );
        assert!((f[0] + 9.0 * 0.5).abs() < 1e-12 && f[1] == 0.0 && f[2] == 0.0);
        // Pitch acceleration alpha_y with the point above the CG (z = h): alpha x r gives
        // +alpha h on x (nose-down pitch pushes a high point forward).
        let f = specific_force_at_point(
            [0.0; 3],
            [0.0; 3],
            [0.0, 2.0, 0.0],
            [0.0; 3],
            [0.0, 0.0, 0.04],
        );
        assert!((f[0] - 0.08).abs() < 1e-12 && f[1] == 0.0 && f[2] == 0.0);
    }

    fn robot_with(f: impl Fn(&mut crate::params::UnmodelledParams)) -> crate::params::RobotParams {
        let mut p = crate::params::RobotParams::default();
        f(&mut p.unmodelled);
        p
    }

    fn feed(
        acc: &mut Accelerometer,
        f: impl Fn(f64) -> [f64; 3],
        seconds: f64,
    ) -> Vec<AccelSample> {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let n = (seconds / acc.dt()).round() as usize;
        (1..=n)
            .filter_map(|k| acc.step(f(k as f64 * acc.dt()), &mut rng))
            .collect()
    }

    #[test]
    fn the_robot_chain_without_effects_is_the_nominal_chain_bit_for_bit() {
        let p = crate::params::RobotParams::default();
        let mut a =
            Accelerometer::new(&p.accelerometer, 2.5e-4, AccelerometerConfig::REALISTIC).unwrap();
        let mut b = Accelerometer::for_robot(&p, 2.5e-4, AccelerometerConfig::REALISTIC).unwrap();
        assert!(b.effects().is_empty());
        a.reset([0.1, 0.0, GRAVITY]);
        b.reset([0.1, 0.0, GRAVITY]);
        let f = |t: f64| {
            [
                3.0 * (40.0 * t).sin(),
                0.2,
                GRAVITY + 30.0 * (300.0 * t).cos(),
            ]
        };
        let (sa, sb) = (feed(&mut a, f, 0.5), feed(&mut b, f, 0.5));
        assert_eq!(sa.len(), 100);
        for (x, y) in sa.iter().zip(&sb) {
            assert_eq!(x.time.to_bits(), y.time.to_bits());
            assert_eq!(
                x.specific_force.map(f64::to_bits),
                y.specific_force.map(f64::to_bits)
            );
        }
    }

    #[test]
    fn misalignment_and_bias_act_on_a_constant_input() {
        let p = robot_with(|u| {
            u.accel_misalignment.pitch = 0.02;
            u.accel_bias.y = -0.1;
        });
        let mut acc = Accelerometer::for_robot(&p, 1e-3, AccelerometerConfig::IDEAL).unwrap();
        acc.reset([0.0, 0.0, GRAVITY]);
        let s = feed(&mut acc, |_| [0.0, 0.0, GRAVITY], 0.1);
        for x in &s {
            // A sensor pitched nose down by p reads -g sin p along its x axis.
            assert!(
                (x.specific_force[0] + GRAVITY * 0.02f64.sin()).abs() < 1e-12,
                "{x:?}"
            );
            assert!((x.specific_force[1] + 0.1).abs() < 1e-12);
            assert!((x.specific_force[2] - GRAVITY * 0.02f64.cos()).abs() < 1e-12);
        }
        let fx = acc.effects();
        let v = fx.in_sensor_axes([1.0, 0.0, 0.0]);
        assert!((v[0] - 0.02f64.cos()).abs() < 1e-15 && (v[2] - 0.02f64.sin()).abs() < 1e-15);
    }

    #[test]
    fn mount_resonance_has_unit_dc_gain_and_its_peak_at_the_natural_frequency() {
        let (f0, zeta, dt) = (60.0, 0.15, 2.5e-4);
        let gain = |f: f64| {
            let mut m = MountResonance::new(f0, zeta, dt).unwrap();
            let w = std::f64::consts::TAU * f;
            let n = (2.0 / dt) as usize;
            let mut peak: f64 = 0.0;
            for k in 0..n {
                let y = m.step([(w * k as f64 * dt).sin(), 0.0, 0.0])[0];
                if k > n / 2 {
                    peak = peak.max(y.abs());
                }
            }
            peak
        };
        // |H(i w0)| = sqrt(1 + 4 zeta^2) / (2 zeta) = 3.48; the hold's sinc and the sampled
        // peak cost well under 1 % at 0.25 ms.
        let expected = (1.0 + 4.0 * zeta * zeta).sqrt() / (2.0 * zeta);
        assert!((gain(f0) / expected - 1.0).abs() < 0.01, "{}", gain(f0));
        // Far below, the transmissibility is 1; at ten times w0 it is
        // sqrt(1 + (2 zeta r)^2) / sqrt((1 - r^2)^2 + (2 zeta r)^2) = 0.0319, r = 10.
        assert!((gain(2.0) - 1.0).abs() < 0.01, "{}", gain(2.0));
        let r: f64 = 10.0;
        let q = 2.0 * zeta * r;
        let above = (1.0 + q * q).sqrt() / ((1.0 - r * r).powi(2) + q * q).sqrt();
        assert!((gain(600.0) / above - 1.0).abs() < 0.03, "{}", gain(600.0));
        let mut m = MountResonance::new(f0, zeta, dt).unwrap();
        m.reset([9.81, 0.0, -2.0]);
        let y = m.step([9.81, 0.0, -2.0]);
        assert!((y[0] - 9.81).abs() < 1e-12 && y[1] == 0.0 && (y[2] + 2.0).abs() < 1e-12);
        let err = MountResonance::new(2500.0, 0.1, dt).unwrap_err();
        assert!(
            err.to_string()
                .contains("unmodelled.mount_resonance.frequency"),
            "{err}"
        );
    }

    #[test]
    fn bandwidth_effect_replaces_the_cutoff() {
        let p = robot_with(|u| u.sensor_bandwidth.cutoff = 50.0);
        let cfg = AccelerometerConfig {
            filter: true,
            ..AccelerometerConfig::IDEAL
        };
        let mut acc = Accelerometer::for_robot(&p, 1e-3, cfg).unwrap();
        let mut reference = p.accelerometer.clone();
        reference.bandwidth_hz = 50.0;
        let mut nominal = Accelerometer::new(&reference, 1e-3, cfg).unwrap();
        let f = |t: f64| [(300.0 * t).sin(), 0.0, 1.0];
        assert_eq!(feed(&mut acc, f, 0.3), feed(&mut nominal, f, 0.3));
        let fast = robot_with(|u| u.sensor_bandwidth.cutoff = 600.0);
        let err = Accelerometer::for_robot(&fast, 1e-3, cfg).unwrap_err();
        assert!(
            err.to_string()
                .contains("unmodelled.sensor_bandwidth.cutoff"),
            "{err}"
        );
    }

    #[test]
    fn a_logger_started_at_its_own_time_samples_from_there() {
        let p = params();
        let mut acc = Accelerometer::new(&p, 2.5e-4, AccelerometerConfig::IDEAL).unwrap();
        acc.start_at(0.0123).unwrap();
        let s = feed(&mut acc, |t| [t, 0.0, 0.0], 0.1);
        assert!((s[0].time - 0.0123).abs() < 1e-12, "{:?}", s[0]);
        for (k, x) in s.iter().enumerate() {
            let t = 0.0123 + k as f64 / 200.0;
            assert!((x.time - t).abs() < 1e-12);
            // The reading is the input at the sample instant (linear between steps).
            assert!((x.specific_force[0] - t).abs() < 1e-12, "{x:?}");
        }
        assert_eq!(s.len(), 18);
        assert!(acc.start_at(-1.0).is_err());
    }
}
