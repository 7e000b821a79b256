//! The per-sample estimator (docs/IMU.md §2-4): one raw IMU sample in, the
//! thigh's sagittal inclination out, with flags. Bounded work per sample
//! (two 3x3 products, one `atan2`, one `exp`), no allocation, no clock, no
//! panic, never a non-finite angle.
//!
//! **The filter.** In the thigh frame (crate::config) flexion is a rotation
//! by `theta` about `-y`, so the gyro's flexion rate is `w_m = -(R_TS w_S)_y`
//! and, for a thigh at rest, the specific force is
//! `f_T = g (sin theta, 0, cos theta)`: `theta_a = atan2(f_x, f_z)`. A
//! moving thigh adds its own acceleration about the hip, removed first
//! (with `r = (r_x, r_z)` the sensor's position from the hip):
//!
//! ```text
//! a_x = -r_z theta'' - r_x theta'^2        a_z = r_x theta'' - r_z theta'^2
//! ```
//!
//! The angle follows the gyro, and the accelerometer's tilt corrects it
//! through a low-passed innovation with a proportional and an integral
//! (bias) path, a third-order complementary filter:
//!
//! ```text
//! e    = wrap(theta_a - theta)
//! x'   = wl (e - x)                      wl = 3p    (innovation low-pass)
//! b'   = -kI x                           kI = p^2/3 (gyro bias, flexion axis)
//! theta' = (w_m - b) + kP x              kP = p
//! ```
//!
//! The loop `L(s) = wl (kP s + kI) / (s^2 (s + wl))` has its three closed-loop
//! poles at `-p` (`(s + p)^3`); the accelerometer reaches the angle through
//! `T(s) = (3p^2 s + p^3) / (s + p)^3` (unity at DC, `3 p^2 / w^2` above `p`:
//! 40 dB per decade), the gyro through `1 - T(s)`, which rejects a constant
//! bias entirely and a bias ramp `b'` with a constant error `3 b' / p^2`.
//! Mahony, Hamel & Pflimlin (IEEE TAC 53(5), 2008) give the
//! proportional-integral correction on SO(3); on the one sagittal angle it
//! is this linear filter, with the low-pass that makes the accelerometer
//! path roll off at second order. `p` ramps from `2 pi init_crossover_hz`
//! to `2 pi crossover_hz` over `init_s` after every (re)start.

use core::f64::consts::PI;

use libm::{atan2, exp, sqrt};

use crate::config::{ImuConfig, ImuConfigError, SATURATION_FRACTION};

/// One raw IMU sample, sensor axes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImuSample {
    /// Time stamp, s (strictly increasing).
    pub t_s: f64,
    /// Specific force (what an accelerometer reads: `a - g`; +g up at
    /// rest), m/s^2.
    pub acc_m_s2: [f64; 3],
    /// Angular rate, rad/s.
    pub gyro_rad_s: [f64; 3],
}

/// What the estimator said about one sample: bits of [`ImuOutput::flags`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ImuFlags(pub u16);

impl ImuFlags {
    /// No estimate: before the first usable sample, after a gap the
    /// accelerometer could not restart, or after the gyro was lost. The
    /// angle is the last estimate held (0 before any): a consumer treats
    /// the sample as rejected.
    pub const INVALID: u16 = 1 << 0;
    /// The time stamp is non-finite or not after the last one: the sample
    /// is ignored (nothing of it is used), the last output repeats.
    pub const TIME_REFUSED: u16 = 1 << 1;
    /// The interval since the last sample exceeded `max_gap_s`: the
    /// estimate restarted from this sample's accelerometer.
    pub const GAP: u16 = 1 << 2;
    /// The estimate (re)started on this sample from the accelerometer tilt.
    pub const RESTART: u16 = 1 << 3;
    /// Within `init_s` of a (re)start: the fast initial gain is in force,
    /// the estimate carries part of the initial tilt's error.
    pub const SETTLING: u16 = 1 << 4;
    /// An accelerometer axis is at its full scale.
    pub const ACC_SATURATED: u16 = 1 << 5;
    /// A gyro axis is at its full scale.
    pub const GYRO_SATURATED: u16 = 1 << 6;
    /// An accelerometer axis repeated bit for bit `dead_axis_samples` times.
    pub const ACC_DEAD_AXIS: u16 = 1 << 7;
    /// A gyro axis repeated bit for bit `dead_axis_samples` times.
    pub const GYRO_DEAD_AXIS: u16 = 1 << 8;
    /// A reading (acc or gyro) is NaN or infinite.
    pub const NON_FINITE: u16 = 1 << 9;
    /// The accelerometer did not correct this sample (unusable, or its
    /// magnitude outside the gate): the gyro alone propagated the angle.
    pub const ACC_UNUSED: u16 = 1 << 10;
    /// The gyro was unusable: the last good rate was held (at most
    /// `max_gap_s`; after that the estimate is [`Self::INVALID`]).
    pub const GYRO_HELD: u16 = 1 << 11;

    /// Every named bit, in bit order: `(NAME, mask)`.
    pub const NAMES: &'static [(&'static str, u16)] = &[
        ("INVALID", Self::INVALID),
        ("TIME_REFUSED", Self::TIME_REFUSED),
        ("GAP", Self::GAP),
        ("RESTART", Self::RESTART),
        ("SETTLING", Self::SETTLING),
        ("ACC_SATURATED", Self::ACC_SATURATED),
        ("GYRO_SATURATED", Self::GYRO_SATURATED),
        ("ACC_DEAD_AXIS", Self::ACC_DEAD_AXIS),
        ("GYRO_DEAD_AXIS", Self::GYRO_DEAD_AXIS),
        ("NON_FINITE", Self::NON_FINITE),
        ("ACC_UNUSED", Self::ACC_UNUSED),
        ("GYRO_HELD", Self::GYRO_HELD),
    ];

    /// Whether any bit of `mask` is set.
    pub const fn any(self, mask: u16) -> bool {
        self.0 & mask != 0
    }
}

/// One output.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImuOutput {
    /// Thigh inclination from vertical in the sagittal plane, deg, flexion
    /// (knee ahead of hip) positive; always finite. While
    /// [`ImuFlags::INVALID`]: the last estimate (0 before any).
    pub thigh_deg: f64,
    /// Its rate, deg/s (gyro less the bias estimate); 0 while invalid.
    pub thigh_rate_deg_s: f64,
    /// The gyro bias about the flexion axis in use, deg/s.
    pub gyro_bias_deg_s: f64,
    /// What happened ([`ImuFlags`]).
    pub flags: ImuFlags,
}

impl ImuOutput {
    /// Whether `thigh_deg` is an estimate (not [`ImuFlags::INVALID`]).
    pub const fn is_valid(&self) -> bool {
        !self.flags.any(ImuFlags::INVALID)
    }
}

/// Samples counted by kind since [`Estimator::new`]: each sample counts
/// once per kind that applies.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ImuCounters {
    /// Every call of [`Estimator::step`].
    pub samples: u64,
    /// [`ImuFlags::INVALID`] outputs.
    pub invalid: u64,
    /// [`ImuFlags::TIME_REFUSED`].
    pub time_refused: u64,
    /// [`ImuFlags::GAP`].
    pub gaps: u64,
    /// [`ImuFlags::RESTART`] (the first start included).
    pub restarts: u64,
    /// [`ImuFlags::ACC_SATURATED`].
    pub acc_saturated: u64,
    /// [`ImuFlags::GYRO_SATURATED`].
    pub gyro_saturated: u64,
    /// [`ImuFlags::ACC_DEAD_AXIS`].
    pub acc_dead_axis: u64,
    /// [`ImuFlags::GYRO_DEAD_AXIS`].
    pub gyro_dead_axis: u64,
    /// [`ImuFlags::NON_FINITE`].
    pub non_finite: u64,
    /// [`ImuFlags::ACC_UNUSED`].
    pub acc_unused: u64,
    /// [`ImuFlags::GYRO_HELD`].
    pub gyro_held: u64,
}

/// Consecutive bit-identical readings per axis.
#[derive(Clone, Copy, Debug, Default)]
struct RepeatCounter {
    last_bits: [u64; 3],
    run: [u32; 3],
}

impl RepeatCounter {
    /// Counts `v` (finite values only); whether an axis has repeated
    /// `limit` times or more.
    fn dead(&mut self, v: [f64; 3], limit: u32) -> bool {
        let mut dead = false;
        for (i, x) in v.iter().enumerate() {
            if !x.is_finite() {
                self.run[i] = 0;
                continue;
            }
            let bits = x.to_bits();
            if self.run[i] > 0 && bits == self.last_bits[i] {
                self.run[i] = self.run[i].saturating_add(1);
            } else {
                self.run[i] = 1;
                self.last_bits[i] = bits;
            }
            dead |= self.run[i] >= limit;
        }
        dead
    }
}

/// The filter's state between samples.
#[derive(Clone, Copy, Debug)]
struct FilterState {
    /// Angle, rad.
    theta_rad: f64,
    /// Low-passed innovation `x`, rad.
    innovation_rad: f64,
    /// Bias about the flexion axis `b`, rad/s (of the flexion rate).
    bias_rad_s: f64,
    /// Last bias-corrected flexion rate, rad/s.
    rate_rad_s: f64,
    /// Last measured (or held) flexion rate, before the bias, rad/s.
    measured_rate_rad_s: f64,
    /// Time since the (re)start, s.
    since_start_s: f64,
    /// Time stamp of the last usable gyro reading, s.
    last_gyro_t_s: f64,
}

/// The estimator: a validated configuration and the filter's state.
#[derive(Clone, Debug)]
pub struct Estimator {
    config: ImuConfig,
    /// `R_TS` rows.
    rotation: [[f64; 3]; 3],
    /// The stored bias about the flexion axis (of the flexion rate), rad/s.
    stored_bias_rad_s: f64,
    state: Option<FilterState>,
    last_t_s: Option<f64>,
    last_output: ImuOutput,
    acc_repeats: RepeatCounter,
    gyro_repeats: RepeatCounter,
    counters: ImuCounters,
}

fn rotate(rows: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    let mut out = [0.0; 3];
    for (o, row) in out.iter_mut().zip(rows) {
        *o = row[0] * v[0] + row[1] * v[1] + row[2] * v[2];
    }
    out
}

/// `x` wrapped to `(-pi, pi]`: the IEEE remainder by `2 pi` is exact for
/// any finite `x` and lies in `[-pi, pi]`.
fn wrap(x: f64) -> f64 {
    let y = libm::remainder(x, 2.0 * PI);
    if y <= -PI { y + 2.0 * PI } else { y }
}

/// Whether any axis is at or beyond `SATURATION_FRACTION` of `full_scale`.
fn saturated(v: [f64; 3], full_scale: f64) -> bool {
    v.iter()
        .any(|x| x.abs() >= SATURATION_FRACTION * full_scale)
}

impl Estimator {
    /// An estimator for `config`, validated (the only fallible step).
    pub fn new(config: &ImuConfig) -> Result<Self, ImuConfigError> {
        config.validate()?;
        let rotation = config.mounting.rotation_rows();
        let stored_bias_rad_s = -rotate(&rotation, config.mounting.gyro_bias_rad_s)[1];
        Ok(Self {
            config: *config,
            rotation,
            stored_bias_rad_s,
            state: None,
            last_t_s: None,
            last_output: ImuOutput {
                flags: ImuFlags(ImuFlags::INVALID),
                ..ImuOutput::default()
            },
            acc_repeats: RepeatCounter::default(),
            gyro_repeats: RepeatCounter::default(),
            counters: ImuCounters::default(),
        })
    }

    /// The configuration in force.
    pub fn config(&self) -> &ImuConfig {
        &self.config
    }

    /// The counts of every kind of sample so far.
    pub fn counters(&self) -> ImuCounters {
        self.counters
    }

    /// Forgets the estimate (the next usable sample restarts it); the
    /// counters stay.
    pub fn reset(&mut self) {
        self.state = None;
        self.last_t_s = None;
    }

    /// The crossover in force `since_start_s` after a (re)start, rad/s.
    fn pole_rad_s(&self, since_start_s: f64) -> f64 {
        let e = &self.config.estimator;
        let f = if e.init_s > 0.0 && since_start_s < e.init_s {
            let left = 1.0 - since_start_s / e.init_s;
            e.crossover_hz + (e.init_crossover_hz - e.crossover_hz) * left
        } else {
            e.crossover_hz
        };
        2.0 * PI * f
    }

    /// The accelerometer's tilt after removing the thigh's acceleration
    /// about the hip, rad; None when outside the gate.
    fn tilt(&self, f_t: [f64; 3], rate: f64, accel: f64) -> Option<f64> {
        let [rx, rz] = self.config.mounting.sensor_position_m;
        let fx = f_t[0] - (-rz * accel - rx * rate * rate);
        let fz = f_t[2] - (rx * accel - rz * rate * rate);
        let g = self.config.mounting.gravity_m_s2;
        let magnitude = sqrt(fx * fx + f_t[1] * f_t[1] + fz * fz);
        let gate = self.config.estimator.accel_gate_fraction * g;
        if (magnitude - g).abs() <= gate {
            Some(atan2(fx, fz))
        } else {
            None
        }
    }

    fn output(&mut self, flags: u16) -> ImuOutput {
        let out = match &self.state {
            Some(s) if flags & ImuFlags::INVALID == 0 => ImuOutput {
                thigh_deg: s.theta_rad.to_degrees(),
                thigh_rate_deg_s: s.rate_rad_s.to_degrees(),
                gyro_bias_deg_s: s.bias_rad_s.to_degrees(),
                flags: ImuFlags(flags),
            },
            _ => ImuOutput {
                thigh_deg: self.last_output.thigh_deg,
                thigh_rate_deg_s: 0.0,
                gyro_bias_deg_s: self.last_output.gyro_bias_deg_s,
                flags: ImuFlags(flags | ImuFlags::INVALID),
            },
        };
        // Never a non-finite angle out: the state is built from finite
        // inputs only, and a state that went non-finite anyway is dropped.
        let out = if out.thigh_deg.is_finite()
            && out.thigh_rate_deg_s.is_finite()
            && out.gyro_bias_deg_s.is_finite()
        {
            out
        } else {
            self.state = None;
            ImuOutput {
                thigh_deg: 0.0,
                thigh_rate_deg_s: 0.0,
                gyro_bias_deg_s: 0.0,
                flags: ImuFlags(out.flags.0 | ImuFlags::INVALID),
            }
        };
        self.count(out.flags.0);
        self.last_output = out;
        out
    }

    fn count(&mut self, flags: u16) {
        let c = &mut self.counters;
        let bits = [
            (ImuFlags::INVALID, &mut c.invalid),
            (ImuFlags::TIME_REFUSED, &mut c.time_refused),
            (ImuFlags::GAP, &mut c.gaps),
            (ImuFlags::RESTART, &mut c.restarts),
            (ImuFlags::ACC_SATURATED, &mut c.acc_saturated),
            (ImuFlags::GYRO_SATURATED, &mut c.gyro_saturated),
            (ImuFlags::ACC_DEAD_AXIS, &mut c.acc_dead_axis),
            (ImuFlags::GYRO_DEAD_AXIS, &mut c.gyro_dead_axis),
            (ImuFlags::NON_FINITE, &mut c.non_finite),
            (ImuFlags::ACC_UNUSED, &mut c.acc_unused),
            (ImuFlags::GYRO_HELD, &mut c.gyro_held),
        ];
        for (bit, counter) in bits {
            if flags & bit != 0 {
                *counter += 1;
            }
        }
    }

    /// One sample in, one output out; never fails, never a non-finite
    /// angle (docs/IMU.md §4 for what each flag does to the output).
    pub fn step(&mut self, sample: ImuSample) -> ImuOutput {
        self.counters.samples += 1;
        let t = sample.t_s;
        let dt = match self.last_t_s {
            _ if !t.is_finite() => None,
            Some(last) if !(t > last) => None,
            Some(last) => Some(t - last),
            None => Some(0.0),
        };
        let Some(dt) = dt else {
            let mut out = self.last_output;
            out.flags = ImuFlags(ImuFlags::TIME_REFUSED | (out.flags.0 & ImuFlags::INVALID));
            self.count(out.flags.0);
            return out;
        };
        self.last_t_s = Some(t);

        let mut flags = 0u16;
        let sensor = self.config.sensor;
        let acc_finite = sample.acc_m_s2.iter().all(|x| x.is_finite());
        let gyro_finite = sample.gyro_rad_s.iter().all(|x| x.is_finite());
        if !(acc_finite && gyro_finite) {
            flags |= ImuFlags::NON_FINITE;
        }
        let acc_saturated = saturated(sample.acc_m_s2, sensor.acc_full_scale_m_s2);
        let gyro_saturated = saturated(sample.gyro_rad_s, sensor.gyro_full_scale_rad_s);
        let acc_dead = self
            .acc_repeats
            .dead(sample.acc_m_s2, sensor.dead_axis_samples);
        let gyro_dead = self
            .gyro_repeats
            .dead(sample.gyro_rad_s, sensor.dead_axis_samples);
        for (cond, bit) in [
            (acc_saturated, ImuFlags::ACC_SATURATED),
            (gyro_saturated, ImuFlags::GYRO_SATURATED),
            (acc_dead, ImuFlags::ACC_DEAD_AXIS),
            (gyro_dead, ImuFlags::GYRO_DEAD_AXIS),
        ] {
            if cond {
                flags |= bit;
            }
        }
        let acc_ok = acc_finite && !acc_saturated && !acc_dead;
        let gyro_ok = gyro_finite && !gyro_saturated && !gyro_dead;

        if self.state.is_some() && dt > self.config.estimator.max_gap_s {
            flags |= ImuFlags::GAP;
            self.state = None;
        }

        let f_t = rotate(&self.rotation, sample.acc_m_s2);
        let measured = -rotate(&self.rotation, sample.gyro_rad_s)[1];

        let Some(mut s) = self.state else {
            // (Re)start: both sensors usable, the angle from the tilt (the
            // centripetal part removed with the measured rate; the angular
            // acceleration is not known yet).
            if !(acc_ok && gyro_ok) {
                return self.output(flags | ImuFlags::INVALID);
            }
            let bias = self.stored_bias_rad_s;
            let rate = measured - bias;
            let Some(theta) = self.tilt(f_t, rate, 0.0) else {
                return self.output(flags | ImuFlags::INVALID | ImuFlags::ACC_UNUSED);
            };
            self.state = Some(FilterState {
                theta_rad: theta,
                innovation_rad: 0.0,
                bias_rad_s: bias,
                rate_rad_s: rate,
                measured_rate_rad_s: measured,
                since_start_s: 0.0,
                last_gyro_t_s: t,
            });
            let settling = if self.config.estimator.init_s > 0.0 {
                ImuFlags::SETTLING
            } else {
                0
            };
            return self.output(flags | ImuFlags::RESTART | settling);
        };

        let measured = if gyro_ok {
            s.last_gyro_t_s = t;
            measured
        } else if t - s.last_gyro_t_s <= self.config.estimator.max_gap_s {
            flags |= ImuFlags::GYRO_HELD;
            s.measured_rate_rad_s
        } else {
            // The gyro has been lost for longer than a gap: no estimate
            // until it comes back (then a restart).
            self.state = None;
            return self.output(flags | ImuFlags::GYRO_HELD | ImuFlags::INVALID);
        };
        let rate = measured - s.bias_rad_s;
        let accel = if dt > 0.0 {
            (rate - s.rate_rad_s) / dt
        } else {
            0.0
        };
        let p = self.pole_rad_s(s.since_start_s);
        let tilt = if acc_ok {
            self.tilt(f_t, rate, accel)
        } else {
            None
        };
        let correction = match tilt {
            Some(theta_a) => {
                let e = wrap(theta_a - s.theta_rad);
                let alpha = 1.0 - exp(-3.0 * p * dt);
                s.innovation_rad += alpha * (e - s.innovation_rad);
                let limit = self.config.estimator.bias_limit_rad_s;
                let b = s.bias_rad_s - p * p / 3.0 * s.innovation_rad * dt;
                s.bias_rad_s = b.clamp(
                    self.stored_bias_rad_s - limit,
                    self.stored_bias_rad_s + limit,
                );
                p * s.innovation_rad
            }
            None => {
                flags |= ImuFlags::ACC_UNUSED;
                0.0
            }
        };
        // Trapezoidal integration of the rate: exact for a rate that changes
        // linearly between samples.
        s.theta_rad = wrap(s.theta_rad + (0.5 * (rate + s.rate_rad_s) + correction) * dt);
        s.rate_rad_s = measured - s.bias_rad_s;
        s.measured_rate_rad_s = measured;
        s.since_start_s += dt;
        if s.since_start_s < self.config.estimator.init_s {
            flags |= ImuFlags::SETTLING;
        }
        self.state = Some(s);
        self.output(flags)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn still(t_s: f64) -> ImuSample {
        ImuSample {
            t_s,
            acc_m_s2: [
                0.001 * libm::sin(t_s * 91.0),
                0.001 * libm::cos(t_s * 71.0),
                9.80665 + 0.001 * libm::sin(t_s * 61.0),
            ],
            gyro_rad_s: [
                1e-4 * libm::sin(t_s * 37.0),
                1e-4 * libm::cos(t_s * 53.0),
                1e-4 * libm::sin(t_s * 43.0),
            ],
        }
    }

    #[test]
    fn wrap_is_within_half_turns() {
        for x in [
            -10.0, -PI, -3.0, 0.0, 3.0, PI, 3.2, 7.0, 100.0, 1e300, -1e300,
        ] {
            let w = wrap(x);
            assert!(w > -PI && w <= PI, "{x} -> {w}");
            if x.abs() < 1e3 {
                let k = (x - w) / (2.0 * PI);
                assert!((k - libm::round(k)).abs() < 1e-9, "{x} -> {w}");
            }
        }
    }

    #[test]
    fn a_tilted_still_sensor_reads_its_tilt() {
        let mut e = Estimator::new(&ImuConfig::default()).unwrap();
        let theta = 20f64.to_radians();
        let g = 9.80665;
        let mut out = ImuOutput::default();
        for k in 0..400 {
            out = e.step(ImuSample {
                t_s: k as f64 * 0.005,
                acc_m_s2: [
                    g * libm::sin(theta) + 1e-4 * (k % 3) as f64,
                    1e-4 * (k % 2) as f64,
                    g * libm::cos(theta) - 1e-4 * (k % 3) as f64,
                ],
                gyro_rad_s: [
                    1e-5 * (k % 7) as f64,
                    1e-5 * (k % 5) as f64,
                    1e-5 * (k % 3) as f64,
                ],
            });
        }
        assert!((out.thigh_deg - 20.0).abs() <= 1e-3, "{out:?}");
        assert!(out.is_valid());
    }

    #[test]
    fn time_refused_repeats_the_last_output() {
        let mut e = Estimator::new(&ImuConfig::default()).unwrap();
        let a = e.step(still(0.0));
        let b = e.step(still(0.005));
        let again = e.step(still(0.005));
        assert!(again.flags.any(ImuFlags::TIME_REFUSED));
        assert_eq!(again.thigh_deg, b.thigh_deg);
        let nan = e.step(still(f64::NAN));
        assert!(nan.flags.any(ImuFlags::TIME_REFUSED));
        assert!(a.flags.any(ImuFlags::RESTART));
    }
}
