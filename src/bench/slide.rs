//! The characterisation slide (paper §III.B, the CHEOPE linear axis): a
//! carriage on a Rapier prismatic joint held by a stiff implicit spring, a
//! linear optical encoder on the carriage as the reference, and one sensor's
//! wire from a nozzle fixed at the end of the axis to the carriage, its
//! tension pulling the carriage toward the nozzle.
//!
//! Geometry: the nozzle sits at the world origin aiming along +x; the wire
//! end on the carriage is at `(start + x, 0, 0)`, `x` the joint coordinate,
//! so the wire runs along the nozzle axis (no lip wrap) and its length is
//! `start + x`.

use super::reel::{Reel, Wire};
use super::scene::{to_na, to_vec};
use crate::error::{Error, Result};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};
use rapier3d_f64::glamx::DVec3;
use rapier3d_f64::math::Pose as Iso;
use rapier3d_f64::prelude::*;

/// Rapier's index of the linear x axis in a joint's six spatial coordinates.
const LIN_X: usize = 0;

/// The slide's mechanics, reference encoder and motion profile.
#[derive(Debug, Clone, PartialEq)]
pub struct SlideConfig {
    /// Time step, s.
    pub dt: f64,
    /// Time step while moving, s, taken down to a whole number of `dt`; the
    /// settling and the hold step at `dt`, so the readings do not depend on it.
    pub move_dt: f64,
    /// Time step of the hold after settling, s, taken down to a whole number
    /// of `dt`: the settled carriage does not move, so the reading is that of
    /// a hold stepped at `dt` (tested).
    pub hold_dt: f64,
    /// Carriage mass, kg.
    pub carriage_mass: f64,
    /// Position-loop stiffness of the linear motor, N/m.
    pub stiffness: f64,
    /// Damping as a fraction of critical (`2ζ√(K·m)`).
    pub damping_ratio: f64,
    /// Linear optical encoder resolution, m per count.
    pub encoder_resolution: f64,
    /// Peak speed of a move, m/s.
    pub max_speed: f64,
    /// Peak acceleration of a move, m/s².
    pub max_accel: f64,
    /// Settled when the carriage moves less than this over one step, m.
    pub settle_dx: f64,
    /// Steps allowed for settling after a move.
    pub max_settle_steps: usize,
    /// Time held still after settling before the reading, s.
    pub hold_time: f64,
}

impl Default for SlideConfig {
    fn default() -> Self {
        SlideConfig {
            dt: 1e-3,
            move_dt: 0.01,
            hold_dt: 0.01,
            carriage_mass: 2.0,
            stiffness: 1e6,
            damping_ratio: 1.0,
            encoder_resolution: 1e-6,
            max_speed: 0.2,
            max_accel: 1.0,
            settle_dx: 1e-10,
            max_settle_steps: 3000,
            hold_time: 0.05,
        }
    }
}

/// One settled reading of the slide.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SlideReading {
    /// Reference encoder counts (absolute, from the slide's zero).
    pub reference_counts: i64,
    /// The sensor's reading since its zeroing, m (`None` before zeroing).
    pub sensor: Option<f64>,
    /// Truth: the carriage position, m.
    pub x: f64,
    /// Truth: the wire at the reading.
    pub wire: Wire,
}

/// The slide with one sensor mounted.
pub(crate) struct Slide {
    /// Rapier's sets, pipeline and parameters; no gravity (the axis is level).
    world: PhysicsWorld,
    carriage: RigidBodyHandle,
    joint: MultibodyJointHandle,
    reel: Reel,
    start: f64,
    config: SlideConfig,
    damping: f64,
    target: f64,
    repeatability: f64,
    rng: StdRng,
    unit: Normal<f64>,
    steps: u64,
}

impl Slide {
    /// A slide whose carriage sits `start` m from the nozzle at `x = 0`,
    /// carrying `reel`'s wire (its nozzle and axis are set to the slide's).
    /// `repeatability` is the sensor's per-visit noise σ, m; `seed` drives it.
    pub(crate) fn new(
        mut reel: Reel,
        start: f64,
        repeatability: f64,
        config: &SlideConfig,
        seed: u64,
    ) -> Result<Slide> {
        let positive = [
            ("dt", config.dt),
            ("move_dt", config.move_dt),
            ("hold_dt", config.hold_dt),
            ("carriage_mass", config.carriage_mass),
            ("stiffness", config.stiffness),
            ("encoder_resolution", config.encoder_resolution),
            ("max_speed", config.max_speed),
            ("max_accel", config.max_accel),
            ("settle_dx", config.settle_dx),
            ("start", start),
        ];
        if let Some((name, v)) = positive.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
            return Err(Error::input(format!(
                "slide: {name} must be a positive number, found {v}"
            )));
        }
        reel.nozzle = Vector3::zeros();
        reel.axis = Vector3::x();
        let mut bodies = RigidBodySet::new();
        let colliders = ColliderSet::new();
        let mut multibody_joints = MultibodyJointSet::new();
        let ground = bodies.insert(RigidBodyBuilder::fixed());
        let m = config.carriage_mass;
        let carriage = bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(DVec3::new(start, 0.0, 0.0))
                .additional_mass_properties(MassProperties::new(
                    DVec3::ZERO,
                    m,
                    DVec3::splat(m * 0.01),
                ))
                .can_sleep(false),
        );
        let data = GenericJointBuilder::new(JointAxesMask::LOCKED_PRISMATIC_AXES)
            .local_frame1(Iso::from_translation(DVec3::new(start, 0.0, 0.0)))
            .build();
        let joint = multibody_joints
            .insert(ground, carriage, data, true)
            .ok_or_else(|| Error::infeasible("slide: Rapier refused the prismatic joint"))?;
        let params = IntegrationParameters {
            dt: config.dt,
            num_solver_iterations: 1,
            ..IntegrationParameters::default()
        };
        let mut slide = Slide {
            world: PhysicsWorld {
                gravity: DVec3::ZERO,
                integration_parameters: params,
                bodies,
                colliders,
                multibody_joints,
                ..PhysicsWorld::new()
            },
            carriage,
            joint,
            reel,
            start,
            damping: 2.0 * config.damping_ratio * (config.stiffness * m).sqrt(),
            config: config.clone(),
            target: 0.0,
            repeatability,
            rng: StdRng::seed_from_u64(seed),
            unit: Normal::new(0.0, 1.0).expect("unit normal is valid"),
            steps: 0,
        };
        slide.drive(0.0);
        Ok(slide)
    }

    /// The carriage position along the axis (the joint coordinate), m.
    pub(crate) fn x(&self) -> f64 {
        self.world
            .multibody_joints
            .get(self.joint)
            .and_then(|(mb, id)| mb.link(id))
            .map_or(f64::NAN, |l| l.joint().coords()[LIN_X])
    }

    fn drive(&mut self, target: f64) {
        self.target = target;
        let (k, d) = (self.config.stiffness, self.damping);
        if let Some((mb, id)) = self.world.multibody_joints.get_mut(self.joint)
            && let Some(link) = mb.link_mut(id)
        {
            let dof = link.assembly_id();
            link.joint.set_spring(LIN_X, k, target);
            mb.damping_mut()[dof] = d;
        }
    }

    fn wire(&self) -> Wire {
        let end = to_na(self.world.bodies[self.carriage].position().translation);
        self.reel.wire(&end)
    }

    /// One step with the wire pulling on the carriage; the drum follows the wire.
    fn step(&mut self) {
        self.advance(1);
    }

    /// One step `n` times `dt` long.
    fn advance(&mut self, n: usize) {
        self.world.integration_parameters.dt = n as f64 * self.config.dt;
        let w = self.wire();
        self.reel.track(&w);
        let rb = &mut self.world.bodies[self.carriage];
        rb.reset_forces(false);
        rb.reset_torques(false);
        rb.add_force_at_point(to_vec(&w.force()), to_vec(&w.end), false);
        self.world.step();
        self.steps += n as u64;
    }

    /// Moves to `x` along a minimum-jerk profile, settles, holds, and reads.
    /// `zero` zeroes the sensor there first (its counter preset to zero).
    pub(crate) fn visit(&mut self, x: f64, zero: bool) -> Result<SlideReading> {
        if !x.is_finite() || self.start + x <= 0.0 {
            return Err(Error::input(format!(
                "slide: position {x} m would put the carriage on or behind the nozzle"
            )));
        }
        let from = self.target;
        let span = (x - from).abs();
        // Minimum jerk: peak rate 1.875·span/T, peak acceleration 5.7735·span/T².
        let duration = (1.875 * span / self.config.max_speed)
            .max((5.773_502_691_896_258 * span / self.config.max_accel).sqrt());
        let dt = self.config.dt;
        let n = (duration / dt).ceil() as usize;
        let stride = ((self.config.move_dt / dt) * (1.0 + 1e-9)).floor().max(1.0) as usize;
        let mut k = 0;
        while k < n {
            let m = stride.min(n - k);
            k += m;
            let tau = (k as f64 * dt / duration).min(1.0);
            let s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
            self.drive(from + (x - from) * s);
            self.advance(m);
        }
        self.drive(x);
        let mut prev = self.x();
        let mut settled = false;
        for _ in 0..self.config.max_settle_steps {
            self.step();
            let now = self.x();
            let dx = (now - prev).abs();
            prev = now;
            if dx < self.config.settle_dx {
                settled = true;
                break;
            }
        }
        if !settled {
            return Err(Error::infeasible(format!(
                "slide: the carriage did not settle at {x} m within {} steps",
                self.config.max_settle_steps
            )));
        }
        let hold = (self.config.hold_time / dt).round() as usize;
        let stride = ((self.config.hold_dt / dt) * (1.0 + 1e-9)).floor().max(1.0) as usize;
        let mut k = 0;
        while k < hold {
            let m = stride.min(hold - k);
            k += m;
            self.advance(m);
        }
        let wire = self.wire();
        let noise = self.repeatability * self.unit.sample(&mut self.rng);
        let drum = self.reel.drum_length(&wire, noise);
        if zero {
            self.reel.zero(drum);
        }
        let x_true = self.x();
        Ok(SlideReading {
            reference_counts: (x_true / self.config.encoder_resolution).floor() as i64,
            sensor: self.reel.read(drum).map(|(_, m)| m),
            x: x_true,
            wire,
        })
    }
}
