//! The virtual bench: the true robot in Rapier with compliant drives, the
//! rig's spring-tensioned wire reels with nozzle guides and quantised
//! encoders, and parry3d feasibility checks.
//!
//! A [`Bench`] is built from the nominal model (for the rig's design: where
//! the nozzles aim) and a [`Truth`]; it zeroes its encoders at the rig's home
//! pose, then [`Bench::visit`]s poses: a minimum-jerk move, a dwell until
//! the joints settle, a feasibility check and a reading. What a visit reports
//! as measured is what a real rig gives — the commanded joint angles (the
//! motor encoders report the command) and the wire encoders' counts; the true
//! state sits apart in [`VisitTruth`].
//!
//! ```no_run
//! use wirecal::bench::{Bench, PhysicsConfig};
//! use wirecal::model::Model;
//! use wirecal::model::{Rig, Robot};
//! use wirecal::truth::{Perturbation, Truth};
//!
//! let model = Model::new(Robot::load("doghi")?, Rig::load("isotropic")?);
//! let truth = Truth::draw(&model, &Perturbation::DEFAULT, 1);
//! let mut bench = Bench::new(&model, &truth, &PhysicsConfig::default(), 1)?;
//! for q in wirecal::model::poses::uniform(&model.rig().workspace, 10, 2) {
//!     let visit = bench.visit(&q)?;
//!     match visit.readings() {
//!         Some(r) => println!("{:?}: {r:?}", visit.q),
//!         None => println!("{:?}: {:?}", visit.q, visit.outcome),
//!     }
//! }
//! # Ok::<(), wirecal::Error>(())
//! ```

pub(crate) mod approach;
pub mod characterise;
mod config;
pub(crate) mod feasibility;
pub mod iso9283;
pub(crate) mod move_clashes;
mod play;
pub(crate) mod reel;
pub(crate) mod registered;
pub(crate) mod scene;
pub(crate) mod slide;
pub mod targets;
pub mod touch;
mod tracker;
pub(crate) mod trajectory;

pub use approach::OneSided;
pub use config::DEFAULT_JOINT_REPEATABILITY;
pub use config::{Drive, PhysicsConfig};
pub use feasibility::Infeasible;
pub use play::Play;
pub use reel::{Reel, Wire};
pub use registered::{Models, Registered, RegisteredFigure, SetErrors};
pub use scene::Owner;
use scene::Scene;

use crate::error::{Error, Result};
use crate::kinematics;
use crate::model::Model;
use crate::model::frame::Frame;
use crate::model::poses::Pose;
use crate::model::rig::Sensor;
use crate::truth::Truth;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};
use trajectory::MinJerk;

/// Where a sample was taken in a visit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Phase {
    /// Moving along the trajectory to the pose.
    Move,
    /// Dwelling at the pose until the joints settle.
    Dwell,
}

/// The bench's state at one instant, at the sampling rate, for recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Simulation time, s.
    pub t: f64,
    /// Move or dwell.
    pub phase: Phase,
    /// Index of the visit, counting the zeroing visit as 0.
    pub visit: usize,
    /// The joint encoders, rad: a motor encoder reports the drive's command, so
    /// this is the commanded trajectory.
    pub q_encoder: Pose,
    /// Wire encoder counts since zeroing.
    pub counts: Vec<i64>,
    /// Wire readings, m (counts × resolution; exact lengths in ideal mode).
    pub readings: Vec<f64>,
    /// Truth: the links' joint angles, rad.
    pub q_true: Pose,
    /// Truth: the gripper frame.
    pub tool: Frame,
    /// Truth: each wire's length from nozzle to end, m.
    pub lengths: Vec<f64>,
    /// Truth: each wire's tension, N.
    pub tensions: Vec<f64>,
}

/// What the rig gives at a settled pose: for wires, the mean of the hold's
/// samples, as a data logger (and replay's windows) averages them.
#[derive(Debug, Clone, PartialEq)]
pub struct Reading {
    /// Wire encoder counts since zeroing (the hold's mean count, rounded).
    pub counts: Vec<i64>,
    /// Wire readings, m (the mean of counts × resolution, whole counts when
    /// the samples agree; exact lengths in ideal mode).
    pub metres: Vec<f64>,
}

/// The result of a visit: a reading, or why there is none.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The pose was measured.
    Measured(Reading),
    /// The pose cannot be measured; every reason found.
    Infeasible(Vec<Infeasible>),
}

impl Outcome {
    /// Why the pose could not be measured, one sentence per reason; `None` if it was.
    pub(crate) fn reasons(&self) -> Option<Vec<String>> {
        match self {
            Outcome::Measured(_) => None,
            Outcome::Infeasible(r) => Some(r.iter().map(ToString::to_string).collect()),
        }
    }

    /// Why `sensor`'s wire could not measure, its reasons joined by "; ";
    /// `None` if no reason concerns it.
    pub fn wire_trouble(&self, sensor: &str) -> Option<String> {
        let Outcome::Infeasible(r) = self else {
            return None;
        };
        let why: Vec<String> = r
            .iter()
            .filter(|r| r.sensors().contains(&sensor))
            .map(ToString::to_string)
            .collect();
        (!why.is_empty()).then(|| why.join("; "))
    }
}

/// The true state at the end of a visit (for evaluation and recording only).
#[derive(Debug, Clone, PartialEq)]
pub struct VisitTruth {
    /// The drives' targets: the command through the gear trains' lost motion,
    /// plus this visit's joint repeatability offsets, rad.
    pub q_drive: Pose,
    /// The settled joint angles, rad.
    pub q: Pose,
    /// The settled gripper frame.
    pub tool: Frame,
    /// Each wire at the settled pose.
    pub wires: Vec<Wire>,
}

/// One visit of one pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Visit {
    /// Index of the visit (the zeroing visit is 0).
    pub index: usize,
    /// The commanded pose, which the joint encoders report, rad.
    pub q: Pose,
    /// Reading or reasons.
    pub outcome: Outcome,
    /// Steps of the move.
    pub move_steps: usize,
    /// Steps of the dwell until settled.
    pub settle_steps: usize,
    /// Simulation time when the dwell started (the move ended), s.
    pub dwell_start: f64,
    /// Simulation time when the joints had settled and the reading was taken, s.
    pub dwell_end: f64,
    /// The true state.
    pub truth: VisitTruth,
}

impl Visit {
    /// The readings in metres, if the pose was measured.
    pub fn readings(&self) -> Option<&[f64]> {
        match &self.outcome {
            Outcome::Measured(r) => Some(&r.metres),
            Outcome::Infeasible(_) => None,
        }
    }
}

/// The measured visits in the identifier's layout: their commanded poses and
/// their readings, pose after pose (see [`crate::identify::Measurements`]). Infeasible
/// visits are left out.
pub fn measured(visits: &[Visit]) -> (Vec<Pose>, Vec<f64>) {
    let mut poses = Vec::with_capacity(visits.len());
    let mut readings = Vec::new();
    for v in visits {
        if let Some(r) = v.readings() {
            poses.push(v.q);
            readings.extend_from_slice(r);
        }
    }
    (poses, readings)
}

/// The virtual bench.
pub struct Bench {
    scene: Scene,
    reels: Vec<Reel>,
    sensors: Vec<Sensor>,
    /// True gripper points of each sensor, gripper frame.
    ends: Vec<Vector3<f64>>,
    limits: Vec<f64>,
    /// Wire repeatability, one standard deviation, m.
    repeatability: f64,
    /// White noise of each sample of the readings, one standard deviation, m.
    sample_noise: f64,
    /// Its own stream for the samples only the log sees (moves, settling),
    /// so turning it on, or listening, changes no other draw.
    sample_rng: StdRng,
    /// Seed of each visit's own stream for its hold samples and its reading,
    /// so a reading does not depend on how many samples came before it.
    hold_seed: u64,
    ranges: Vec<(f64, f64)>,
    /// The robot's prismatic joints (0-based), for messages.
    prismatic: Vec<usize>,
    config: PhysicsConfig,
    sample_every: usize,
    /// Steps of `dt` in one step of a move (see [`PhysicsConfig::move_dt`]).
    move_stride: usize,
    /// Steps of `dt` in one step of the hold (see [`PhysicsConfig::hold_dt`]).
    hold_stride: usize,
    rng: StdRng,
    unit: Normal<f64>,
    q_cmd: Pose,
    play: Play,
    time: f64,
    steps: u64,
    visits: usize,
    forces: Vec<(Vector3<f64>, Vector3<f64>)>,
    /// The wires where the scene is now, when `placed` (set by
    /// [`Bench::place_wires`], cleared by each step): the logger, the check
    /// along the moves and the next step's forces read the same wires.
    now: Vec<Wire>,
    placed: bool,
    home: Option<Visit>,
    /// A tracker rig's tracker, which reads instead of the (absent) wires.
    tracker: Option<tracker::Sight>,
}

/// One sample's noise: the visit's repeatability errors `noise` plus a fresh
/// white-noise draw of σ `sigma` per sensor from `rng` (none drawn at 0).
fn sample(sigma: f64, unit: &Normal<f64>, rng: &mut StdRng, noise: &[f64]) -> Vec<f64> {
    if sigma == 0.0 {
        return noise.to_vec();
    }
    noise.iter().map(|e| e + sigma * unit.sample(rng)).collect()
}

/// The mean of the hold's readings, sensor by sensor, taken about the first so
/// that equal samples average to their value to the bit; the counts are the
/// mean count, rounded.
fn hold_mean(taken: &[Reading]) -> Reading {
    let n = taken.len() as f64;
    let about = |value: &dyn Fn(&Reading) -> f64| {
        let first = value(&taken[0]);
        first + taken.iter().map(|r| value(r) - first).sum::<f64>() / n
    };
    Reading {
        counts: (0..taken[0].counts.len())
            .map(|i| about(&|r| r.counts[i] as f64).round() as i64)
            .collect(),
        metres: (0..taken[0].metres.len())
            .map(|i| about(&|r| r.metres[i]))
            .collect(),
    }
}

/// A pose for a message: degrees, a `prismatic` joint's travel in metres
/// (then each value carries its unit).
fn joint_values(q: &[f64], prismatic: &[usize]) -> String {
    if prismatic.is_empty() {
        let v: Vec<String> = q.iter().map(|a| format!("{:.3}", a.to_degrees())).collect();
        return format!("[{}]°", v.join(", "));
    }
    let v: Vec<String> = q
        .iter()
        .enumerate()
        .map(|(j, a)| {
            if prismatic.contains(&j) {
                format!("{a:.4} m")
            } else {
                format!("{:.3}°", a.to_degrees())
            }
        })
        .collect();
    format!("[{}]", v.join(", "))
}

impl Bench {
    /// Builds the bench for `truth` and zeroes its encoders at the rig's home pose.
    ///
    /// `model` is the nominal model: the nozzles are aimed, as designed, at
    /// the nominal wire ends at home. `seed` drives the per-visit noise.
    pub fn new(model: &Model, truth: &Truth, config: &PhysicsConfig, seed: u64) -> Result<Bench> {
        config.validate()?;
        config.check_joints(&model.robot)?;
        let n = model.n_sensors();
        if truth.params.len() != model.n_params()
            || truth.zero_error.len() != n
            || truth.nonlinearity_sign.len() != n
            || truth.encoder_phase.len() != n
            || truth.gain.len() != n
        {
            return Err(Error::input(format!(
                "the truth does not fit rig `{}`: expected {} parameters and {n} sensors",
                model.rig.name,
                model.n_params()
            )));
        }
        let x = &truth.params;
        let nominal = model.nominal_params();
        let home_tool = kinematics::tool_frame(model, &nominal, &model.rig.home);
        let hw = &model.rig.hardware;
        let mut reels = Vec::with_capacity(n);
        let mut ends = Vec::with_capacity(n);
        for (i, s) in model.rig.sensors.iter().enumerate() {
            let aim = home_tool.point(&model.rig.wire_end(i)) - model.rig.ground[s.ground].xyz;
            if aim.norm() <= 0.0 || !aim.norm().is_finite() {
                return Err(Error::input(format!(
                    "rig `{}`: sensor {} has its wire end on its nozzle at home; expected them apart",
                    model.rig.name, s.name
                )));
            }
            let mut reel = Reel::new(
                hw,
                s,
                i,
                kinematics::ground_point(model, x, s.ground),
                aim,
                truth,
                config.ideal,
            );
            // Ideal sensors read the model exactly: a gain only where it has one.
            if config.ideal {
                reel.gain = crate::truth::modelled_gain(model, &truth.gain, i);
            }
            reels.push(reel);
            ends.push(kinematics::wire_end(model, x, i));
        }
        let mut bench = Bench {
            scene: Scene::new(&model.robot, &model.layout, &model.rig, x, config)?,
            limits: reels.iter().map(|r| r.guide_limit).collect(),
            repeatability: hw.repeatability,
            sample_noise: if config.ideal { 0.0 } else { hw.sample_noise },
            sample_rng: StdRng::seed_from_u64(seed ^ 0x5A3F_1E00_0715_E000),
            hold_seed: seed ^ 0x401D_5A3F_1E00_0001,
            reels,
            sensors: model.rig.sensors.clone(),
            ends,
            ranges: model.robot.ranges(),
            prismatic: model.robot.prismatic_joints(),
            config: config.clone(),
            sample_every: config.sample_every()?,
            move_stride: config.move_stride()?,
            hold_stride: config.hold_stride()?,
            rng: StdRng::seed_from_u64(seed),
            unit: Normal::new(0.0, 1.0).expect("unit normal is valid"),
            q_cmd: Pose::zeros(model.n_joints()),
            play: Play::new(
                config.effective_lost_motion(),
                Pose::zeros(model.n_joints()),
            ),
            time: 0.0,
            steps: 0,
            visits: 0,
            forces: Vec::with_capacity(n),
            now: Vec::with_capacity(n),
            placed: false,
            home: None,
            tracker: tracker::Sight::new(model, x),
        };
        let home = bench.run(&model.rig.home, &[], true, None)?;
        if let Some(why) = home.outcome.reasons() {
            return Err(Error::infeasible(format!(
                "rig `{}`: the home pose {}, where the encoders are zeroed, cannot be measured: {}",
                model.rig.name,
                joint_values(&model.rig.home, &bench.prismatic),
                why.join("; ")
            )));
        }
        bench.home = Some(home);
        Ok(bench)
    }

    /// The zeroing visit at the home pose.
    pub fn home_visit(&self) -> Option<&Visit> {
        self.home.as_ref()
    }

    /// Simulation time, s.
    pub(crate) fn time(&self) -> f64 {
        self.time
    }

    /// Physics steps taken so far.
    pub(crate) fn steps(&self) -> u64 {
        self.steps
    }

    /// The sensors' reels (their true hardware).
    pub fn reels(&self) -> &[Reel] {
        &self.reels
    }

    /// Moves to `q`, settles and reads.
    pub fn visit(&mut self, q: &Pose) -> Result<Visit> {
        self.run(q, &[], false, None)
    }

    /// As [`Bench::visit`], handing `sink` a [`Sample`] at the sampling rate
    /// through the move and the dwell.
    pub fn visit_sampled(&mut self, q: &Pose, sink: &mut dyn FnMut(&Sample)) -> Result<Visit> {
        self.run(q, &[], false, Some(sink))
    }

    /// As [`Bench::visit_sampled`], moving to `q` through the `via` poses
    /// in turn: a via pose is moved through (the robot comes to rest there
    /// and goes on), not dwelt at nor read, and its samples are the move's;
    /// `physics.check_moves` judges the whole route.
    pub fn visit_through(
        &mut self,
        via: &[Pose],
        q: &Pose,
        sink: &mut dyn FnMut(&Sample),
    ) -> Result<Visit> {
        self.run(q, via, false, Some(sink))
    }

    /// As [`Bench::visit`], the final motion onto `q` one-sided when
    /// `approach` says so: through its pre-pose ([`approach::OneSided`]).
    pub(crate) fn visit_approached(
        &mut self,
        q: &Pose,
        approach: Option<&approach::OneSided>,
    ) -> Result<Visit> {
        match approach {
            // A pose outside the ranges is refused unmoved, as by a visit.
            Some(a) if feasibility::joint_ranges(&self.ranges, q).is_empty() => {
                let pre = a.pre_pose(q, &self.ranges);
                self.run(q, &[pre], false, None)
            }
            _ => self.visit(q),
        }
    }

    /// Records a visit of `q` that the cell refused before the run, for
    /// `reasons`: the robot does not move, as for a pose outside the joint
    /// ranges.
    pub fn refuse(&mut self, q: &Pose, reasons: Vec<Infeasible>) -> Visit {
        let index = self.visits;
        self.visits += 1;
        self.unmoved(index, q, reasons)
    }

    /// Visit `index` of `q`, refused for `reasons` without moving.
    fn unmoved(&mut self, index: usize, q: &Pose, reasons: Vec<Infeasible>) -> Visit {
        Visit {
            index,
            q: *q,
            outcome: Outcome::Infeasible(reasons),
            move_steps: 0,
            settle_steps: 0,
            dwell_start: self.time,
            dwell_end: self.time,
            truth: VisitTruth {
                q_drive: self.q_cmd,
                q: self.scene.q(),
                tool: self.scene.tool(),
                wires: self.wires(),
            },
        }
    }

    /// Visits every pose in turn.
    pub fn visit_all(&mut self, poses: &[Pose]) -> Result<Vec<Visit>> {
        poses.iter().map(|q| self.visit(q)).collect()
    }

    /// A copy of the wires where the scene is now ([`Bench::place_wires`]).
    fn wires(&mut self) -> Vec<Wire> {
        self.place_wires();
        self.now.clone()
    }

    /// One physics step with the wires pulling on the gripper.
    fn step(&mut self) {
        self.advance(1);
    }

    /// Places the wires where the scene is now into `now`, unless they are
    /// there since the last step (a wire depends on the pose alone, not on
    /// its reel's tracking).
    fn place_wires(&mut self) {
        if self.placed {
            return;
        }
        let tool = self.scene.tool();
        self.now.clear();
        self.now.extend(
            self.reels
                .iter()
                .zip(&self.ends)
                .map(|(r, g)| r.wire(&tool.point(g))),
        );
        self.placed = true;
    }

    /// One physics step `n` times `dt` long, the wires pulling on the gripper.
    fn advance(&mut self, n: usize) {
        self.place_wires();
        self.forces.clear();
        for (r, w) in self.reels.iter_mut().zip(&self.now) {
            r.track(w);
            self.forces.push((w.force(), w.end));
        }
        self.scene.step(&self.forces, n as f64 * self.config.dt);
        self.placed = false;
        self.steps += n as u64;
        self.time = self.steps as f64 * self.config.dt;
    }

    /// Visit `index`'s own stream for its hold samples and its reading.
    fn hold_stream(&self, index: usize) -> StdRng {
        StdRng::seed_from_u64(
            self.hold_seed ^ (index as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        )
    }

    fn read(&self, wires: &[Wire], noise: &[f64]) -> Option<Reading> {
        let mut counts = Vec::with_capacity(wires.len());
        let mut metres = Vec::with_capacity(wires.len());
        for ((r, w), e) in self.reels.iter().zip(wires).zip(noise) {
            let (c, m) = r.read(r.drum_length(w, *e))?;
            counts.push(c);
            metres.push(m);
        }
        Some(Reading { counts, metres })
    }

    fn emit(
        &mut self,
        sink: &mut Option<&mut dyn FnMut(&Sample)>,
        phase: Phase,
        visit: usize,
        q: &Pose,
        noise: &[f64],
    ) {
        let Some(sink) = sink else { return };
        if !self.steps.is_multiple_of(self.sample_every as u64) {
            return;
        }
        let noise = sample(self.sample_noise, &self.unit, &mut self.sample_rng, noise);
        self.place_wires();
        if let Some(reading) = self.read(&self.now, &noise) {
            self.send(sink, phase, visit, q, &self.now, reading);
        }
    }

    /// Hands one sample to the logger.
    fn send(
        &self,
        sink: &mut dyn FnMut(&Sample),
        phase: Phase,
        visit: usize,
        q: &Pose,
        wires: &[Wire],
        reading: Reading,
    ) {
        sink(&Sample {
            t: self.time,
            phase,
            visit,
            q_encoder: *q,
            counts: reading.counts,
            readings: reading.metres,
            q_true: self.scene.q(),
            tool: self.scene.tool(),
            lengths: wires.iter().map(|w| w.length).collect(),
            tensions: wires.iter().map(|w| w.tension).collect(),
        });
    }

    fn run(
        &mut self,
        q: &Pose,
        via: &[Pose],
        zeroing: bool,
        mut sink: Option<&mut dyn FnMut(&Sample)>,
    ) -> Result<Visit> {
        let index = self.visits;
        self.check_command(index, q, via)?;
        self.visits += 1;
        let out_of_range = feasibility::joint_ranges(&self.ranges, q);
        if !out_of_range.is_empty() {
            // Not moved: the controller refuses the command.
            return Ok(self.unmoved(index, q, out_of_range));
        }
        let sigma = self.config.effective_joint_repeatability();
        let repeatability = if self.config.ideal {
            0.0
        } else {
            self.repeatability
        };
        let offset = Pose::from_fn(q.len(), |j| sigma[j] * self.unit.sample(&mut self.rng));
        let noise: Vec<f64> = (0..self.reels.len())
            .map(|_| repeatability * self.unit.sample(&mut self.rng))
            .collect();
        let with_offset = |c: &Pose| -> Pose { Pose::from_fn(c.len(), |j| c[j] + offset[j]) };
        let legs = self.legs(via, q);
        // Damping for the inertia at the target (the lost motion hardly changes it).
        self.scene.set_target(&with_offset(q));
        // The zeroing move is not judged: the wires are hooked on at home.
        let mut sweep = (self.config.check_moves && !zeroing)
            .then(|| move_clashes::MoveClashes::new(self.wires()));
        let move_steps = self.drive(&legs, index, &offset, &noise, &mut sink, &mut sweep);
        self.q_cmd = *q;
        let q_drive = with_offset(&self.play.follow(q));
        self.scene.move_target(&q_drive);
        let dwell_start = self.time;
        let mut hold_rng = self.hold_stream(index);
        let mut taken = Vec::new();
        let settle_steps = self.dwell(index, q, &noise, &mut sink, &mut hold_rng, &mut taken)?;
        let wires = self.wires();
        // The zeroing is one more sample of its own, as a counter reset is (and
        // so is the reading of a hold too short to hold a sample).
        let noise = sample(self.sample_noise, &self.unit, &mut hold_rng, &noise);
        if zeroing {
            for ((r, w), e) in self.reels.iter_mut().zip(&wires).zip(&noise) {
                let drum = r.drum_length(w, *e);
                r.zero(drum);
            }
        }
        let (reasons, unseen, tool) = self.judge(&wires, sweep);
        let outcome = if reasons.is_empty() {
            Outcome::Measured(self.measure(&tool, &unseen, &taken, &wires, &noise)?)
        } else {
            Outcome::Infeasible(reasons)
        };
        Ok(Visit {
            index,
            q: *q,
            outcome,
            move_steps,
            settle_steps,
            dwell_start,
            dwell_end: self.time,
            truth: VisitTruth {
                q_drive,
                q: self.scene.q(),
                tool: self.scene.tool(),
                wires,
            },
        })
    }

    /// Refuses a command that is not a finite pose, or a via pose outside the
    /// joint ranges (visit `index`).
    fn check_command(&self, index: usize, q: &Pose, via: &[Pose]) -> Result<()> {
        if let Some(j) = q.iter().position(|a| !a.is_finite()) {
            return Err(Error::input(format!(
                "visit {index}: joint {} is commanded to {}; expected a finite angle",
                j + 1,
                q[j]
            )));
        }
        for v in via {
            if v.iter().any(|a| !a.is_finite())
                || !feasibility::joint_ranges(&self.ranges, v).is_empty()
            {
                return Err(Error::input(format!(
                    "visit {index}: the via pose {} on the way to {} is not a finite pose inside the joint ranges",
                    joint_values(v, &self.prismatic),
                    joint_values(q, &self.prismatic)
                )));
            }
        }
        Ok(())
    }

    /// One minimum-jerk leg to each via pose in turn (moved through: the
    /// robot stops there, but neither dwells nor reads), then to `q`.
    fn legs(&self, via: &[Pose], q: &Pose) -> Vec<MinJerk> {
        let mut legs = Vec::with_capacity(via.len() + 1);
        let mut from = self.q_cmd;
        for to in via.iter().chain(std::iter::once(q)) {
            legs.push(if self.config.moves {
                MinJerk::new(
                    from,
                    *to,
                    self.config.max_joint_speed,
                    self.config.max_joint_accel,
                )
            } else {
                MinJerk {
                    from,
                    to: *to,
                    duration: 0.0,
                }
            });
            from = *to;
        }
        legs
    }

    /// Drives along `legs` (the joints offset by this visit's repeatability
    /// draw), sampling as it goes and, with `sweep`, the wires' clashes along
    /// the move. Returns the steps taken.
    fn drive(
        &mut self,
        legs: &[MinJerk],
        index: usize,
        offset: &Pose,
        noise: &[f64],
        sink: &mut Option<&mut dyn FnMut(&Sample)>,
        sweep: &mut Option<move_clashes::MoveClashes>,
    ) -> usize {
        let move_start = self.time;
        let with_offset = |c: &Pose| -> Pose { Pose::from_fn(c.len(), |j| c[j] + offset[j]) };
        let dt = self.config.dt;
        let stride = self.move_stride;
        let mut move_steps = 0;
        for path in legs {
            let leg_steps = (path.duration / dt).ceil() as usize;
            move_steps += leg_steps;
            let mut k = 0;
            while k < leg_steps {
                // Long steps on the stride grid, whose points include every sample
                // instant; short ones to reach it and to end on the leg's last step.
                let n = if self.steps.is_multiple_of(stride as u64) && k + stride <= leg_steps {
                    stride
                } else {
                    1
                };
                k += n;
                let c = path.at(k as f64 * dt);
                // Each joint moves one way along a leg, so the play operator
                // ends where it would have followed it step by step.
                let link = self.play.follow(&c);
                self.scene.move_target(&with_offset(&link));
                self.advance(n);
                self.emit(sink, Phase::Move, index, &c, noise);
                if let Some(sweep) = sweep.as_mut()
                    && self.steps.is_multiple_of(self.sample_every as u64)
                {
                    self.place_wires();
                    let shapes = self.scene.shapes();
                    sweep.sample(
                        self.time - move_start,
                        &shapes,
                        &self.sensors,
                        &self.now,
                        self.config.wire_clearance,
                        self.scene.gripper(),
                    );
                }
            }
        }
        move_steps
    }

    /// The pose's feasibility at the end of the dwell (and along the move,
    /// from `sweep`), which of the tracker's reflectors it cannot sight, and
    /// the tool frame.
    fn judge(
        &self,
        wires: &[Wire],
        sweep: Option<move_clashes::MoveClashes>,
    ) -> (Vec<Infeasible>, Vec<bool>, Frame) {
        let shapes = self.scene.shapes();
        let mut reasons = feasibility::check(
            &shapes,
            &self.sensors,
            wires,
            &self.limits,
            self.config.wire_clearance,
            self.scene.gripper(),
        );
        let tool = self.scene.tool();
        // A reflector the tracker cannot sight is left out of the pose's
        // reading, as a real tracker's operator leaves it: the pose is lost
        // only when none is seen.
        let mut unseen: Vec<bool> = Vec::new();
        if let Some(t) = &self.tracker {
            let sight = t.check(&tool, &shapes, self.scene.gripper());
            unseen = t
                .names
                .iter()
                .map(|n| sight.iter().any(|r| r.reflector() == Some(n.as_str())))
                .collect();
            if unseen.iter().all(|u| *u) {
                reasons.extend(sight);
            }
        }
        drop(shapes);
        reasons.extend(
            sweep
                .map(move_clashes::MoveClashes::reasons)
                .unwrap_or_default(),
        );
        (reasons, unseen, tool)
    }

    /// The reading of a feasible pose: the tracker's reflectors (those it
    /// cannot sight NaN), the hold's mean, or the encoders read once.
    fn measure(
        &mut self,
        tool: &Frame,
        unseen: &[bool],
        taken: &[Reading],
        wires: &[Wire],
        noise: &[f64],
    ) -> Result<Reading> {
        Ok(match &self.tracker {
            Some(t) => {
                let scale = if self.config.ideal { 0.0 } else { 1.0 };
                let z: Vec<f64> = (0..t.len())
                    .map(|_| scale * self.unit.sample(&mut self.rng))
                    .collect();
                let mut metres = t.read(tool, &z);
                for (k, _) in unseen.iter().enumerate().filter(|(_, u)| **u) {
                    metres[3 * k..3 * k + 3].fill(f64::NAN);
                }
                Reading {
                    counts: Vec::new(),
                    metres,
                }
            }
            None if !taken.is_empty() => hold_mean(taken),
            None => self.read(wires, noise).ok_or_else(|| {
                Error::usage("the wire encoders were read before zeroing".to_string())
            })?,
        })
    }

    /// Steps until the joints settle (Δq between steps under both thresholds),
    /// or fails once the step budget is spent. Returns the steps taken.
    fn dwell(
        &mut self,
        index: usize,
        q: &Pose,
        noise: &[f64],
        sink: &mut Option<&mut dyn FnMut(&Sample)>,
        hold_rng: &mut StdRng,
        taken: &mut Vec<Reading>,
    ) -> Result<usize> {
        let dt = self.config.dt;
        let mut prev = self.scene.q();
        let mut dq = f64::INFINITY;
        for steps in 1..=self.config.max_settle_steps {
            self.step();
            self.emit(sink, Phase::Dwell, index, q, noise);
            let now = self.scene.q();
            dq = (0..now.len())
                .map(|j| (now[j] - prev[j]).abs())
                .fold(0.0, f64::max);
            prev = now;
            if dq < self.config.settle_dq && dq / dt < self.config.settle_velocity {
                // A data logger needs a still stretch to average over, as on a
                // real rig; the visit's reading is the hold's mean, as replay's.
                let hold = (self.config.hold_time / dt).round() as usize;
                let mut k = 0;
                while k < hold {
                    // As in the move: long steps on the stride grid, which
                    // holds every sample instant.
                    let n = if self.steps.is_multiple_of(self.hold_stride as u64)
                        && k + self.hold_stride <= hold
                    {
                        self.hold_stride
                    } else {
                        1
                    };
                    k += n;
                    self.advance(n);
                    if !self.steps.is_multiple_of(self.sample_every as u64) {
                        continue;
                    }
                    let e = sample(self.sample_noise, &self.unit, hold_rng, noise);
                    self.place_wires();
                    if let Some(reading) = self.read(&self.now, &e) {
                        taken.push(reading.clone());
                        if let Some(sink) = sink {
                            self.send(&mut **sink, Phase::Dwell, index, q, &self.now, reading);
                        }
                    }
                }
                return Ok(steps + hold);
            }
        }
        Err(Error::infeasible(format!(
            "visit {index}: pose {} did not settle within {} steps ({:.3} s): the joints still moved {dq:.3e} rad in the last step (thresholds {:e} rad, {:e} rad/s); raise physics.max_settle_steps or check the stiffness and damping",
            joint_values(q, &self.prismatic),
            self.config.max_settle_steps,
            self.config.max_settle_steps as f64 * dt,
            self.config.settle_dq,
            self.config.settle_velocity,
        )))
    }
}

/// A pose the bench refused to measure.
#[derive(Debug, Clone, serde::Serialize)]
pub struct InfeasiblePose {
    /// Index in the pose set.
    pub pose: usize,
    /// Commanded joint angles, rad.
    pub q: Pose,
    /// Every reason found.
    pub reasons: Vec<String>,
}

/// How the route the bench drove through a run's poses was planned
/// (`[poses] route`; all zero when the poses are visited in list order).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct RouteCounts {
    /// Poses refused before the run: their straight joint path from home
    /// clashes on the nominal model.
    pub refused: usize,
    /// Poses reached through home, no move from the pose before being clear.
    pub detours: usize,
    /// Poses driven to out of list order.
    pub reordered: usize,
}

/// What a bench run produced.
pub struct Simulation {
    /// The nominal model.
    pub model: Model,
    /// The truth (for evaluation only).
    pub truth: Truth,
    /// Every visit, the zeroing visit excluded.
    pub visits: Vec<Visit>,
    /// Physics steps taken.
    pub steps: u64,
    /// Simulated time, s.
    pub sim_time: f64,
    /// How the route through the poses was planned.
    pub route: RouteCounts,
}

impl Simulation {
    /// The measured poses and their readings, pose-major; infeasible visits left out.
    pub fn measurements(&self) -> (Vec<Pose>, Vec<f64>) {
        measured(&self.visits)
    }

    /// The visits that could not be measured, with their reasons.
    pub(crate) fn infeasible(&self) -> Vec<InfeasiblePose> {
        self.visits
            .iter()
            .enumerate()
            .filter_map(|(k, v)| {
                Some(InfeasiblePose {
                    pose: k,
                    q: v.q,
                    reasons: v.outcome.reasons()?,
                })
            })
            .collect()
    }
}
