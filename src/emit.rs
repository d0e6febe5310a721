//! Emitters (nozzles) and sinks: their definitions, their live state, and the planning of which
//! particles a nozzle adds in a step.
//!
//! A nozzle is a disc (centre, direction, radius) that emits a layer of particles on a dp lattice
//! every `dp/u` seconds with velocity `u` along its direction, while `start <= t < stop`, it is
//! enabled and `u > 0`. Speed 0 pauses it without breaking its phase (SPlisHSPlasH PR #369 is the
//! bug this avoids); raising the speed resumes it. A sink is a box that deactivates the particles
//! inside it. Planning is deterministic and independent of the backend: the CPU plans candidate
//! positions, the backend keeps those that are clear and fit the capacity.

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// A nozzle emitter, as written in a scene file or sent by a service.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmitterDef {
    /// Unique name.
    pub name: String,
    /// Disc centre (m).
    pub position: [f64; 3],
    /// Emission direction (normalised on use; must not be zero).
    pub direction: [f64; 3],
    /// Disc radius (m).
    pub radius: f64,
    /// Exit speed (m/s); 0 pauses.
    pub speed: f64,
    /// Simulated time at which emission starts (s).
    #[serde(default)]
    pub start: f64,
    /// Simulated time at which emission stops (s); absent = never.
    #[serde(default)]
    pub stop: Option<f64>,
    /// Whether the emitter runs.
    #[serde(default = "yes")]
    pub enabled: bool,
}

/// A box sink, as written in a scene file or sent by a service.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SinkDef {
    /// Unique name.
    pub name: String,
    /// Lower corner (m).
    pub min: [f64; 3],
    /// Upper corner (m).
    pub max: [f64; 3],
    /// Whether the sink runs.
    #[serde(default = "yes")]
    pub enabled: bool,
}

fn yes() -> bool {
    true
}

/// Largest nozzle speed accepted (m/s).
pub const MAX_EMITTER_SPEED: f64 = 100.0;

fn finite3(v: &[f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl EmitterDef {
    /// Checks the definition on its own (the scene checks it against the domain).
    pub fn check(&self) -> Result<(), String> {
        if self.name.is_empty() {
            return Err("emitter name must not be empty".into());
        }
        if !finite3(&self.position) || !finite3(&self.direction) {
            return Err(format!(
                "emitter '{}': position and direction must be finite",
                self.name
            ));
        }
        let d = Vec3::new(
            self.direction[0] as f32,
            self.direction[1] as f32,
            self.direction[2] as f32,
        );
        if d.length() < 1e-6 {
            return Err(format!(
                "emitter '{}': direction {:?} has zero length",
                self.name, self.direction
            ));
        }
        if !(self.radius.is_finite() && self.radius > 0.0 && self.radius <= 10.0) {
            return Err(format!(
                "emitter '{}': radius = {} m is out of range (0, 10]",
                self.name, self.radius
            ));
        }
        if !(self.speed.is_finite() && self.speed >= 0.0 && self.speed <= MAX_EMITTER_SPEED) {
            return Err(format!(
                "emitter '{}': speed = {} m/s is out of range [0, {MAX_EMITTER_SPEED}]",
                self.name, self.speed
            ));
        }
        if !self.start.is_finite() || self.start < 0.0 {
            return Err(format!(
                "emitter '{}': start = {} s must be >= 0",
                self.name, self.start
            ));
        }
        if let Some(stop) = self.stop
            && (!stop.is_finite() || stop <= self.start)
        {
            {
                return Err(format!(
                    "emitter '{}': stop = {stop} s must be after start = {} s",
                    self.name, self.start
                ));
            }
        }
        Ok(())
    }

    /// Whether the nozzle emits at simulated time `t`.
    pub fn active_at(&self, t: f64) -> bool {
        self.enabled && self.speed > 0.0 && t >= self.start && self.stop.is_none_or(|s| t < s)
    }

    /// Unit direction.
    pub fn dir(&self) -> Vec3 {
        Vec3::new(
            self.direction[0] as f32,
            self.direction[1] as f32,
            self.direction[2] as f32,
        )
        .normalize()
    }

    /// Disc centre.
    pub fn pos(&self) -> Vec3 {
        Vec3::new(
            self.position[0] as f32,
            self.position[1] as f32,
            self.position[2] as f32,
        )
    }

    /// The disc's lattice points (offsets in the disc plane), spacing `dp`.
    pub fn disc_offsets(&self, dp: f32) -> Vec<Vec3> {
        let d = self.dir();
        let a = if d.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
        let u = d.cross(a).normalize();
        let v = d.cross(u);
        let r = self.radius as f32;
        let n = (r / dp).floor() as i32 + 1;
        let mut out = Vec::new();
        for i in -n..=n {
            for j in -n..=n {
                // centred lattice: one point at the centre, so tiny nozzles still emit
                let (x, y) = (i as f32 * dp, j as f32 * dp);
                if x * x + y * y <= r * r + 1e-6 * dp * dp {
                    out.push(u * x + v * y);
                }
            }
        }
        out
    }
}

impl SinkDef {
    /// Checks the definition on its own.
    pub fn check(&self) -> Result<(), String> {
        if self.name.is_empty() {
            return Err("sink name must not be empty".into());
        }
        if !finite3(&self.min) || !finite3(&self.max) {
            return Err(format!("sink '{}': corners must be finite", self.name));
        }
        if (0..3).any(|a| self.min[a] >= self.max[a]) {
            return Err(format!(
                "sink '{}': min {:?} must be below max {:?} on every axis",
                self.name, self.min, self.max
            ));
        }
        Ok(())
    }

    /// Whether `p` is inside the (enabled) sink.
    #[inline]
    pub fn contains(&self, p: Vec3) -> bool {
        self.enabled && (0..3).all(|a| (p[a] as f64) >= self.min[a] && (p[a] as f64) <= self.max[a])
    }
}

/// A running emitter: its definition plus the phase that carries over pauses.
#[derive(Debug, Clone, PartialEq)]
pub struct Emitter {
    /// The definition.
    pub def: EmitterDef,
    /// Distance the last emitted layer has travelled since it was emitted (m), in `[0, dp)`.
    pub phase: f64,
    /// Particles emitted so far.
    pub emitted: u64,
    /// Candidates dropped because the space was occupied or capacity was full.
    pub blocked: u64,
}

impl Emitter {
    /// A fresh emitter; its first layer leaves at `start`.
    pub fn new(def: EmitterDef, dp: f64) -> Self {
        // a full phase: the first active step emits at once
        Emitter {
            def,
            phase: dp,
            emitted: 0,
            blocked: 0,
        }
    }

    /// Advances the phase over `[t, t+dt)` and returns the candidate particles to add
    /// (position, velocity) for the layers that fall due, each already carried forward by the
    /// distance it travelled since its own emission instant.
    pub fn plan(&mut self, t: f64, dt: f64, dp: f64) -> Vec<(Vec3, Vec3)> {
        let mut out = Vec::new();
        if !self.def.active_at(t) {
            return out;
        }
        let u = self.def.speed;
        self.phase += u * dt;
        let d = self.def.dir();
        let c = self.def.pos();
        let vel = d * u as f32;
        let offsets = self.def.disc_offsets(dp as f32);
        // emit every layer whose turn came, furthest-travelled first; cap at 4 layers per step
        let mut layers = 0;
        while self.phase >= dp && layers < 4 {
            self.phase -= dp;
            let travel = self.phase as f32;
            for o in &offsets {
                out.push((c + *o + d * travel, vel));
            }
            layers += 1;
        }
        if self.phase >= dp {
            // the step was far longer than dp/u: drop the backlog rather than stack layers
            self.phase %= dp;
        }
        out
    }
}
