//! What the controller is told about the plant: the plant's state, with
//! measurement noise and a latency of whole ticks, as a robot's sensors and
//! bus would deliver it.

use crate::controller::Measurement;
use crate::robot::Robot;
use crate::sim::Data;

/// Standard deviations of white Gaussian measurement noise, drawn afresh
/// every tick and independently for every channel. Zero: exact.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MeasurementNoise {
    /// On every joint position (not the free flyer), rad.
    pub joint_position: f64,
    /// On every joint velocity (not the free flyer), rad/s.
    pub joint_velocity: f64,
    /// On every component of the soles' force sensors and on their touch
    /// sensors, N. (The torque sensors, which the controller does not read,
    /// are left exact.)
    pub force: f64,
}

impl MeasurementNoise {
    /// The noise the robustness sweeps state: 1 mrad on joint positions
    /// (about 0.06°, coarse for a harmonic-drive joint encoder), 0.02 rad/s on
    /// joint velocities (what differentiating such positions at 1 kHz and
    /// filtering gives) and 5 N on the sole force readings (about 1 % of the
    /// robot's weight).
    pub const STATED: MeasurementNoise = MeasurementNoise { joint_position: 1e-3, joint_velocity: 0.02, force: 5.0 };

    /// Whether every deviation is zero.
    pub fn is_zero(&self) -> bool {
        *self == MeasurementNoise::default()
    }

    /// Every deviation finite and ≥ 0.
    pub fn is_valid(&self) -> bool {
        [self.joint_position, self.joint_velocity, self.force].iter().all(|v| v.is_finite() && *v >= 0.0)
    }
}

/// A small deterministic generator (xoshiro256++ seeded through SplitMix64),
/// so that a run's noise and a soak's pushes follow from its seed alone on
/// every machine, without a dependency in the core.
#[derive(Clone, Debug)]
pub struct Random {
    state: [u64; 4],
    spare_gaussian: Option<f64>,
}

impl Random {
    /// A generator seeded by `seed`.
    pub fn new(seed: u64) -> Random {
        let mut x = seed;
        let mut next = || {
            x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        };
        Random { state: [next(), next(), next(), next()], spare_gaussian: None }
    }

    fn next_u64(&mut self) -> u64 {
        let s = &mut self.state;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller; the second value of a pair is kept).
    pub fn gaussian(&mut self) -> f64 {
        if let Some(value) = self.spare_gaussian.take() {
            return value;
        }
        let radius = (-2.0 * (1.0 - self.uniform()).ln()).sqrt();
        let angle = std::f64::consts::TAU * self.uniform();
        self.spare_gaussian = Some(radius * angle.sin());
        radius * angle.cos()
    }
}

/// One recorded measurement.
#[derive(Clone, Debug)]
struct Sample {
    time: f64,
    qpos: Vec<f64>,
    qvel: Vec<f64>,
    sensordata: Vec<f64>,
}

/// Delivers the plant's state `delay` ticks late, with noise. Every buffer
/// is sized at construction; recording allocates nothing.
#[derive(Clone, Debug)]
pub struct MeasurementChannel {
    noise: MeasurementNoise,
    random: Random,
    /// A ring of `delay + 1` samples; `newest` is the last recorded.
    samples: Vec<Sample>,
    newest: usize,
    recorded: usize,
    joint_positions: Vec<usize>,
    joint_velocities: Vec<usize>,
    force_channels: Vec<usize>,
}

impl MeasurementChannel {
    /// A channel for `robot`'s measurements with this noise (seeded by
    /// `seed`) and a latency of `delay` ticks.
    pub fn new(robot: &Robot, data: &Data, noise: MeasurementNoise, delay: usize, seed: u64) -> MeasurementChannel {
        let sample = Sample { time: data.time(), qpos: data.qpos().to_vec(), qvel: data.qvel().to_vec(), sensordata: data.sensordata().to_vec() };
        let mut force_channels = Vec::new();
        for sole in &robot.soles {
            if let Some((address, size)) = sole.force_sensor {
                force_channels.extend(address..address + size);
            }
            force_channels.extend(sole.touch_sensor);
        }
        MeasurementChannel {
            noise,
            random: Random::new(seed),
            samples: vec![sample; delay + 1],
            newest: 0,
            recorded: 0,
            joint_positions: robot.joints.iter().map(|j| j.qpos_index).collect(),
            joint_velocities: robot.joints.iter().map(|j| j.dof_index).collect(),
            force_channels,
        }
    }

    /// The latency, ticks.
    pub fn delay(&self) -> usize {
        self.samples.len() - 1
    }

    /// Records the plant's state of this tick (after `mj_step1`), noise added.
    pub fn record(&mut self, data: &Data) {
        self.newest = (self.newest + 1) % self.samples.len();
        self.recorded += 1;
        let sample = &mut self.samples[self.newest];
        sample.time = data.time();
        sample.qpos.copy_from_slice(data.qpos());
        sample.qvel.copy_from_slice(data.qvel());
        sample.sensordata.copy_from_slice(data.sensordata());
        let noise = self.noise;
        if noise.is_zero() {
            return;
        }
        for &k in &self.joint_positions {
            sample.qpos[k] += noise.joint_position * self.random.gaussian();
        }
        for &k in &self.joint_velocities {
            sample.qvel[k] += noise.joint_velocity * self.random.gaussian();
        }
        for &k in &self.force_channels {
            sample.sensordata[k] += noise.force * self.random.gaussian();
        }
    }

    /// What the controller measures now: the sample recorded `delay` ticks
    /// ago (the oldest one while fewer have been recorded), with its own time.
    pub fn measurement(&self) -> Measurement<'_> {
        let n = self.samples.len();
        let back = self.delay().min(self.recorded.saturating_sub(1));
        let sample = &self.samples[(self.newest + n - back) % n];
        Measurement { time: sample.time, qpos: &sample.qpos, qvel: &sample.qvel, sensordata: &sample.sensordata }
    }
}
