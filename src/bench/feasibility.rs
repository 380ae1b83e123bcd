//! Whether a pose can be measured, by parry3d: every wire against every link
//! and the support structure, wire-to-wire clearance, wire extension and exit
//! angle, robot self-collision and robot against the structure.

use super::reel::Wire;
use super::scene::{Owner, to_vec};
use crate::model::rig::Sensor;
use nalgebra::Vector3;
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query::{self, Ray};
use parry3d_f64::shape::{Segment, Shape};
use std::fmt;

/// A wire is trimmed this far past where it leaves the body it is attached to, m:
/// touching its own attachment is not a collision.
const ATTACH_TRIM: f64 = 1e-4;
/// Two wires that share an end are compared this far from it, m (about the size
/// of the attachment): closer than the clearance there, they rub.
const SHARED_END_TRIM: f64 = 0.02;

/// Why a pose cannot be measured.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Infeasible {
    /// A commanded joint angle is outside the robot's range.
    JointRange {
        /// Joint index, 0-based.
        joint: usize,
        /// Commanded angle, rad.
        q: f64,
        /// Range, rad.
        range: (f64, f64),
    },
    /// A wire is extended outside its sensor's range.
    WireRange {
        /// Sensor name.
        sensor: String,
        /// Wire length, m.
        length: f64,
        /// Range, m.
        range: (f64, f64),
    },
    /// A wire leaves its nozzle past the guide's angle limit.
    GuideAngle {
        /// Sensor name.
        sensor: String,
        /// Exit angle, rad.
        angle: f64,
        /// Limit, rad.
        limit: f64,
    },
    /// A wire touches a robot link, the base or the support structure.
    WireContact {
        /// Sensor name.
        sensor: String,
        /// What it touches.
        what: Owner,
    },
    /// Two wires come closer than the clearance.
    WiresTooClose {
        /// First sensor.
        a: String,
        /// Second sensor.
        b: String,
        /// Their distance, m.
        distance: f64,
        /// The clearance, m.
        clearance: f64,
    },
    /// Two robot parts, or the robot and the structure, intersect.
    Collision {
        /// One part.
        a: Owner,
        /// The other.
        b: Owner,
    },
    /// A tracker's reflector faces too far from the tracker.
    OutsideAcceptance {
        /// Reflector name.
        reflector: String,
        /// Angle between its facing direction and the beam, rad.
        angle: f64,
        /// Its acceptance half-angle, rad.
        limit: f64,
    },
    /// A link, the base or the structure lies on the beam to a reflector.
    BeamBlocked {
        /// Reflector name.
        reflector: String,
        /// What is in the way.
        what: Owner,
    },
    /// A wire clashed at a sample of the move to the pose (see
    /// [`super::PhysicsConfig::check_moves`]): it touched a body or another
    /// wire on the way, so the reading that follows is not trusted.
    OnTheWay {
        /// The clash at its deepest sample: a [`Infeasible::WireContact`] or
        /// an [`Infeasible::WiresTooClose`].
        clash: Box<Infeasible>,
        /// How far past the rule it went there, m: the wire's penetration
        /// into the body, or the least distance allowed less the wires'.
        depth: f64,
        /// Time into the move of the first sample that clashed, s.
        time: f64,
    },
    /// The pose was not visited: on the nominal model, the straight joint
    /// path from home (where the wires are hooked on, untangled) to it
    /// clashes, so the cell's route planner cannot reach it with untangled
    /// wires (see `design::plan::route`).
    Unreachable {
        /// The nominal path's clash, an [`Infeasible::OnTheWay`].
        clash: Box<Infeasible>,
    },
    /// A reflector is outside the tracker's range.
    TrackerRange {
        /// Reflector name.
        reflector: String,
        /// Its distance from the tracker, m.
        distance: f64,
        /// The range, m.
        range: (f64, f64),
    },
}

impl Infeasible {
    /// The tracker's reflector a reason concerns (its range, its acceptance
    /// cone, its beam), if it is one of those.
    pub fn reflector(&self) -> Option<&str> {
        match self {
            Infeasible::OutsideAcceptance { reflector, .. }
            | Infeasible::BeamBlocked { reflector, .. }
            | Infeasible::TrackerRange { reflector, .. } => Some(reflector),
            _ => None,
        }
    }

    /// The wires a reason concerns, by sensor name (none for joint ranges,
    /// collisions and the tracker's sight lines).
    pub fn sensors(&self) -> Vec<&str> {
        match self {
            Infeasible::WireRange { sensor, .. }
            | Infeasible::GuideAngle { sensor, .. }
            | Infeasible::WireContact { sensor, .. } => vec![sensor.as_str()],
            Infeasible::WiresTooClose { a, b, .. } => vec![a.as_str(), b.as_str()],
            Infeasible::OnTheWay { clash, .. } | Infeasible::Unreachable { clash } => {
                clash.sensors()
            }
            Infeasible::JointRange { .. }
            | Infeasible::Collision { .. }
            | Infeasible::OutsideAcceptance { .. }
            | Infeasible::BeamBlocked { .. }
            | Infeasible::TrackerRange { .. } => Vec::new(),
        }
    }
}

impl fmt::Display for Infeasible {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Infeasible::JointRange { joint, q, range } => write!(
                f,
                "joint {} commanded to {:.3}° outside its range [{:.1}°, {:.1}°]",
                joint + 1,
                q.to_degrees(),
                range.0.to_degrees(),
                range.1.to_degrees()
            ),
            Infeasible::WireRange {
                sensor,
                length,
                range,
            } => write!(
                f,
                "wire {sensor} extended to {length:.4} m, outside its range [{}, {}] m",
                range.0, range.1
            ),
            Infeasible::GuideAngle {
                sensor,
                angle,
                limit,
            } => write!(
                f,
                "wire {sensor} leaves its nozzle at {:.1}°, past the guide's {:.1}° limit",
                angle.to_degrees(),
                limit.to_degrees()
            ),
            Infeasible::WireContact { sensor, what } => write!(f, "wire {sensor} touches {what}"),
            Infeasible::WiresTooClose {
                a,
                b,
                distance,
                clearance,
            } => write!(
                f,
                "wires {a} and {b} are {:.1} mm apart, under the {:.1} mm clearance",
                distance * 1e3,
                clearance * 1e3
            ),
            Infeasible::Collision { a, b } => write!(f, "{a} intersects {b}"),
            Infeasible::OutsideAcceptance {
                reflector,
                angle,
                limit,
            } => write!(
                f,
                "reflector {reflector} faces {:.1}° away from the tracker, past its {:.1}° acceptance",
                angle.to_degrees(),
                limit.to_degrees()
            ),
            Infeasible::BeamBlocked { reflector, what } => {
                write!(f, "the beam to reflector {reflector} is blocked by {what}")
            }
            Infeasible::OnTheWay { clash, depth, time } => {
                write!(
                    f,
                    "on the way here, from {time:.2} s into the move: {clash}"
                )?;
                match **clash {
                    Infeasible::WireContact { .. } => {
                        write!(f, ", {:.2} mm deep at worst", depth * 1e3)
                    }
                    _ => write!(f, " at worst"),
                }
            }
            Infeasible::Unreachable { clash } => write!(
                f,
                "refused before the run, as no straight joint path from home reaches it with untangled wires on the nominal model: {clash}"
            ),
            Infeasible::TrackerRange {
                reflector,
                distance,
                range,
            } => write!(
                f,
                "reflector {reflector} is {distance:.3} m from the tracker, outside its range [{}, {}] m",
                range.0, range.1
            ),
        }
    }
}

/// The joints of `q` outside `ranges`, which a controller refuses to move to.
pub(crate) fn joint_ranges(ranges: &[(f64, f64)], q: &[f64]) -> Vec<Infeasible> {
    (0..q.len())
        .filter(|&j| !(ranges[j].0..=ranges[j].1).contains(&q[j]))
        .map(|j| Infeasible::JointRange {
            joint: j,
            q: q[j],
            range: ranges[j],
        })
        .collect()
}

fn segment(a: &Vector3<f64>, b: &Vector3<f64>) -> Segment {
    Segment::new(to_vec(a), to_vec(b))
}

/// What of a wire's segment is to be checked against a shape.
enum Part {
    /// The wire lies inside the shape from its attached end to its free end.
    Inside,
    /// Nothing of it can meet the shape.
    Clear,
    /// This segment of it.
    Check(Segment),
}

/// The segment from `free` to `attached` as it is checked against `shape`,
/// without where it leaves `shape` at the `attached` end when `trim` is set.
fn wire_part(
    free: &Vector3<f64>,
    attached: &Vector3<f64>,
    shape: &dyn Shape,
    pose: &Pose,
    trim: bool,
) -> Part {
    let d = free - attached;
    let len = d.norm();
    if len == 0.0 {
        return Part::Clear;
    }
    let dir = d / len;
    let mut start = 0.0;
    if trim {
        // From inside, a non-solid cast finds where the wire leaves the shape.
        let ray = Ray::new(to_vec(attached), to_vec(&dir));
        start = ATTACH_TRIM;
        if shape.contains_point(pose, to_vec(attached)) {
            match shape.cast_ray(pose, &ray, len, false) {
                Some(toi) => start += toi,
                None => return Part::Inside,
            }
        }
    }
    if start >= len {
        return Part::Clear;
    }
    Part::Check(segment(&(attached + dir * start), free))
}

/// Whether the segment from `free` to `attached` meets `shape`, ignoring where
/// it leaves `shape` at the `attached` end when `trim` is set.
pub(crate) fn wire_meets(
    free: &Vector3<f64>,
    attached: &Vector3<f64>,
    shape: &dyn Shape,
    pose: &Pose,
    trim: bool,
) -> bool {
    match wire_part(free, attached, shape, pose, trim) {
        Part::Inside => true,
        Part::Clear => false,
        Part::Check(seg) => meets(&seg, shape, pose),
    }
}

fn meets(seg: &Segment, shape: &dyn Shape, pose: &Pose) -> bool {
    !clear_of(seg, shape, pose)
        && query::intersection_test(&Pose::IDENTITY, seg, pose, shape).is_ok_and(|r| r.intersecting)
}

/// How far a bound must prove a pair clear of its rule for the exact query
/// to be skipped, m. Far above the bounds' rounding (~1e-15 m at the bench's
/// metre scale) and the gap parry's GJK resolves (about √ε times the shapes'
/// size, ~1e-8 m here: closer than that it may call them intersecting), so a
/// skip changes no verdict: it only saves the query.
const SKIP_MARGIN: f64 = 1e-6;

/// A lower bound on the distance of segments `a` and `b`, m: their gap along
/// the line through parry's closest points. Two convex sets are at least
/// their gap along any direction apart, so rounding in the closest points
/// can only loosen the bound, never make it exceed the distance.
fn segment_gap(a: &Segment, b: &Segment) -> f64 {
    let (la, lb) = query::details::closest_points_segment_segment_with_locations_nD(
        (&a.a, &a.b),
        (&b.a, &b.b),
    );
    let (u, n) = (b.point_at(&lb) - a.point_at(&la)).normalize_and_length();
    if n == 0.0 {
        return 0.0;
    }
    u.dot(b.a).min(u.dot(b.b)) - u.dot(a.a).max(u.dot(a.b))
}

/// Whether the segment from `p` to `q` misses the box `[-h, h]` (its own
/// frame): clipped to each slab in turn, nothing of it is left.
fn misses_box(p: Vector, q: Vector, h: Vector) -> bool {
    let d = q - p;
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for i in 0..3 {
        if d[i] == 0.0 {
            if p[i].abs() > h[i] {
                return true;
            }
        } else {
            let (a, b) = ((-h[i] - p[i]) / d[i], (h[i] - p[i]) / d[i]);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
            if t0 > t1 {
                return true;
            }
        }
    }
    false
}

/// A lower bound on the distance of `seg` from `shape`, m (at most zero
/// where it proves nothing): from a ball's centre, a capsule's axis, a
/// cuboid's slabs (the segment's gap from the box along each of its axes),
/// any other shape's bounding sphere.
fn gap_to(seg: &Segment, shape: &dyn Shape, pose: &Pose) -> f64 {
    if let Some(ball) = shape.as_ball() {
        let c = pose.translation;
        segment_gap(seg, &Segment::new(c, c)) - ball.radius
    } else if let Some(capsule) = shape.as_capsule() {
        segment_gap(seg, &capsule.segment.transformed(pose)) - capsule.radius
    } else if let Some(cuboid) = shape.as_cuboid() {
        let (p, q) = (
            pose.inverse_transform_point(seg.a),
            pose.inverse_transform_point(seg.b),
        );
        let h = cuboid.half_extents;
        (0..3)
            .map(|i| (p[i].min(q[i]) - h[i]).max(-h[i] - p[i].max(q[i])))
            .fold(f64::NEG_INFINITY, f64::max)
    } else {
        let sphere = shape.compute_bounding_sphere(pose);
        let c = sphere.center;
        segment_gap(seg, &Segment::new(c, c)) - sphere.radius
    }
}

/// Whether `seg` is proven farther than [`SKIP_MARGIN`] from `shape` at
/// `pose`, so no query can find them touching: by [`gap_to`], or for a
/// cuboid by the segment missing the box widened by the margin.
fn clear_of(seg: &Segment, shape: &dyn Shape, pose: &Pose) -> bool {
    gap_to(seg, shape, pose) > SKIP_MARGIN
        || shape.as_cuboid().is_some_and(|c| {
            misses_box(
                pose.inverse_transform_point(seg.a),
                pose.inverse_transform_point(seg.b),
                c.half_extents + Vector::splat(SKIP_MARGIN),
            )
        })
}

/// The part of `wire` that is checked against `owner`'s shape, trimmed where
/// the wire is attached to it. A wire whose whole segment is proven clear of
/// the shape ([`clear_of`]) is clear without trimming it (the trimmed part
/// lies on the whole).
///
/// `gripper` is the owner of the gripper's shapes, where the wires end (the
/// last link: [`gripper_link`]).
fn contact_part(owner: &Owner, w: &Wire, shape: &dyn Shape, pose: &Pose, gripper: Owner) -> Part {
    if clear_of(&segment(&w.exit, &w.end), shape, pose) {
        return Part::Clear;
    }
    attached_part(owner, w, shape, pose, gripper)
}

/// The owner of the shapes of the link that carries the gripper (the last
/// of an arm of `joints` joints).
pub(crate) fn gripper_link(joints: usize) -> Owner {
    Owner::Link(joints.saturating_sub(1))
}

/// As [`contact_part`], without the bound.
fn attached_part(owner: &Owner, w: &Wire, shape: &dyn Shape, pose: &Pose, gripper: Owner) -> Part {
    match owner {
        // Anchored on the gripper: trim where the wire leaves its own link.
        o if *o == gripper => wire_part(&w.exit, &w.end, shape, pose, true),
        // Anchored at the nozzle on the structure: trim there.
        Owner::Structure(_) => wire_part(&w.end, &w.exit, shape, pose, true),
        _ => wire_part(&w.end, &w.exit, shape, pose, false),
    }
}

/// How far `seg`, which meets `shape`, goes into it, m (parry's penetration
/// depth: the least translation that separates them).
fn depth(seg: &Segment, shape: &dyn Shape, pose: &Pose) -> f64 {
    match query::contact(&Pose::IDENTITY, seg, pose, shape, 0.0) {
        Ok(Some(c)) => (-c.dist).max(0.0),
        _ => 0.0,
    }
}

fn shares_end(a: &Sensor, b: &Sensor) -> bool {
    a.ground == b.ground || a.gripper == b.gripper
}

/// The segment of a wire that is compared with another wire sharing an end.
fn trimmed(wire: &Wire, from_exit: bool, from_end: bool) -> (Vector3<f64>, Vector3<f64>) {
    let d = wire.end - wire.exit;
    let len = d.norm();
    let u = if len > 0.0 { d / len } else { d };
    let s = SHARED_END_TRIM.min(0.5 * len);
    let a = if from_exit {
        wire.exit + u * s
    } else {
        wire.exit
    };
    let b = if from_end { wire.end - u * s } else { wire.end };
    (a, b)
}

/// Wires `i` and `k` as they are compared: their segments (trimmed where
/// they share an end), the least distance they may have, m (the clearance,
/// or for a shared end the smaller of the clearance and the trim), and a
/// lower bound on how far they are past it, m ([`segment_gap`]).
struct Pairing {
    a: Segment,
    b: Segment,
    threshold: f64,
    slack: f64,
}

fn pairing(sensors: &[Sensor], wires: &[Wire], i: usize, k: usize, clearance: f64) -> Pairing {
    let (a, b) = (&sensors[i], &sensors[k]);
    let shared_ground = a.ground == b.ground;
    let shared_gripper = a.gripper == b.gripper;
    let (a0, a1) = trimmed(&wires[i], shared_ground, shared_gripper);
    let (b0, b1) = trimmed(&wires[k], shared_ground, shared_gripper);
    let threshold = if shares_end(a, b) {
        clearance.min(SHARED_END_TRIM)
    } else {
        clearance
    };
    let (a, b) = (segment(&a0, &a1), segment(&b0, &b1));
    let slack = segment_gap(&a, &b) - threshold;
    Pairing {
        a,
        b,
        threshold,
        slack,
    }
}

/// Wires `i` and `k`, compared as `p`, if they come closer than they may,
/// and by how much, m. Parry's distance decides, unless the bound proves
/// them clear.
fn paired_too_close(
    p: &Pairing,
    sensors: &[Sensor],
    i: usize,
    k: usize,
    clearance: f64,
) -> Option<(Infeasible, f64)> {
    if p.slack > SKIP_MARGIN {
        return None;
    }
    let distance =
        query::distance(&Pose::IDENTITY, &p.a, &Pose::IDENTITY, &p.b).map_or(0.0, |d| d.distance);
    (distance < p.threshold).then(|| {
        let r = Infeasible::WiresTooClose {
            a: sensors[i].name.clone(),
            b: sensors[k].name.clone(),
            distance,
            clearance,
        };
        (r, p.threshold - distance)
    })
}

/// Wires `i` and `k` if they come closer than they may, and by how much, m.
fn too_close(
    sensors: &[Sensor],
    wires: &[Wire],
    i: usize,
    k: usize,
    clearance: f64,
) -> Option<(Infeasible, f64)> {
    let p = pairing(sensors, wires, i, k, clearance);
    paired_too_close(&p, sensors, i, k, clearance)
}

/// The wires' clashes at one instant of a move, by the rules of [`check`]:
/// each wire touching a link, the base or the structure, and each pair of
/// wires closer than the clearance, with how far past the rule it is, m (the
/// wire's penetration into the body, or the clearance less the wires'
/// distance). Ranges, exit angles and the robot's own collisions are the
/// settled pose's to judge.
///
/// `slack` holds, for each wire–shape pair (wire after wire, its shapes in
/// turn) and then each pair of wires (`i < k`), a lower bound on how far it
/// was clear of its rule when last judged, less the most it can have moved
/// since ([`Slack`]); a pair whose slack proves it clear is skipped, every
/// other judged as at the settled pose and its slack renewed.
pub(crate) fn clashes(
    shapes: &[Placed<'_>],
    sensors: &[Sensor],
    wires: &[Wire],
    clearance: f64,
    slack: &mut [f64],
    gripper: Owner,
) -> Vec<(Infeasible, f64)> {
    let mut out = Vec::new();
    let mut slack = slack.iter_mut();
    for (s, w) in sensors.iter().zip(wires) {
        let whole = segment(&w.exit, &w.end);
        for ((owner, shape, pose), gap) in shapes.iter().zip(slack.by_ref()) {
            if *gap > SKIP_MARGIN {
                continue;
            }
            *gap = gap_to(&whole, *shape, pose);
            if clear_of(&whole, *shape, pose) {
                continue;
            }
            let deep = match attached_part(owner, w, *shape, pose, gripper) {
                Part::Inside => Some(depth(&whole, *shape, pose)),
                Part::Clear => None,
                Part::Check(seg) => meets(&seg, *shape, pose).then(|| depth(&seg, *shape, pose)),
            };
            if let Some(d) = deep {
                let r = Infeasible::WireContact {
                    sensor: s.name.clone(),
                    what: *owner,
                };
                if !out.iter().any(|(o, _)| *o == r) {
                    out.push((r, d));
                }
            }
        }
    }
    for i in 0..wires.len() {
        for k in i + 1..wires.len() {
            let Some(gap) = slack.next() else { return out };
            if *gap > SKIP_MARGIN {
                continue;
            }
            let p = pairing(sensors, wires, i, k, clearance);
            *gap = p.slack;
            out.extend(paired_too_close(&p, sensors, i, k, clearance));
        }
    }
    out
}

/// The pairs' slack of [`clashes`] along a move: each pair's proven
/// clearance, less the most it can have closed since it was proven.
pub(crate) struct Slack {
    /// Per pair, in [`clashes`]' order, m.
    pub(crate) gaps: Vec<f64>,
    /// The shapes' poses at the last instant.
    poses: Vec<Pose>,
    /// Each shape's reach from its pose's origin, m.
    reach: Vec<f64>,
    /// How far each wire, each wire trimmed and each shape moved at most
    /// since the last instant, m (kept for their allocations).
    raw: Vec<f64>,
    trim: Vec<f64>,
    moved: Vec<f64>,
}

impl Slack {
    /// No pair proven yet.
    pub(crate) fn new() -> Slack {
        Slack {
            gaps: Vec::new(),
            poses: Vec::new(),
            reach: Vec::new(),
            raw: Vec::new(),
            trim: Vec::new(),
            moved: Vec::new(),
        }
    }

    /// Takes the move from `before` to `after` (its shapes, the same shapes
    /// at every instant, `shapes`) off every pair's slack. A point of a wire
    /// moves no more than the farther of its ends (a trimmed end, whose
    /// place along the wire shifts as it turns and stretches, no more than
    /// `2 + 4·trim/length` times that); a point of a shape no more than its
    /// pose's translation plus twice the change of its quaternion (the
    /// nearer of `±q`) times its reach from the pose's origin. A distance
    /// shrinks by no more than the two motions together.
    pub(crate) fn advance(
        &mut self,
        shapes: &[Placed<'_>],
        sensors: &[Sensor],
        before: &[Wire],
        after: &[Wire],
    ) {
        let n = after.len();
        let pairs = n * shapes.len() + n * n.saturating_sub(1) / 2;
        if self.gaps.len() != pairs || self.poses.len() != shapes.len() || before.len() != n {
            self.gaps = vec![f64::NEG_INFINITY; pairs];
            self.poses = shapes.iter().map(|(_, _, p)| *p).collect();
            self.reach = shapes
                .iter()
                .map(|(_, shape, _)| {
                    let sphere = shape.compute_local_bounding_sphere();
                    sphere.center.length() + sphere.radius
                })
                .collect();
            return;
        }
        self.raw.clear();
        self.raw.extend(
            before
                .iter()
                .zip(after)
                .map(|(b, a)| (b.exit - a.exit).norm().max((b.end - a.end).norm())),
        );
        self.trim.clear();
        self.trim.extend(
            self.raw
                .iter()
                .zip(after)
                .map(|(m, a)| m * (2.0 + 4.0 * SHARED_END_TRIM / (a.end - a.exit).norm())),
        );
        self.moved.clear();
        for ((was, reach), (_, _, now)) in self.poses.iter_mut().zip(&self.reach).zip(shapes) {
            let dq = (now.rotation - was.rotation)
                .length()
                .min((now.rotation + was.rotation).length());
            self.moved
                .push((now.translation - was.translation).length() + 2.0 * dq * reach);
            *was = *now;
        }
        let mut gaps = self.gaps.iter_mut();
        for m in &self.raw {
            // The shapes first: zip takes from its first iterator first.
            for (s, gap) in self.moved.iter().zip(gaps.by_ref()) {
                *gap -= m + s;
            }
        }
        for i in 0..n {
            for k in i + 1..n {
                let motion = if shares_end(&sensors[i], &sensors[k]) {
                    self.trim[i] + self.trim[k]
                } else {
                    self.raw[i] + self.raw[k]
                };
                if let Some(gap) = gaps.next() {
                    *gap -= motion;
                }
            }
        }
    }
}

/// Where the lines of segments `a` and `b` come closest, as fractions along
/// each, and the side of `a` that `b` passes on (the sign of
/// `(da × db)·(b0 − a0)`); `None` for parallel lines.
fn line_crossing(
    a: (&Vector3<f64>, &Vector3<f64>),
    b: (&Vector3<f64>, &Vector3<f64>),
) -> Option<(f64, f64, f64)> {
    let (da, db, r) = (a.1 - a.0, b.1 - b.0, a.0 - b.0);
    let (aa, bb, ab) = (da.dot(&da), db.dot(&db), da.dot(&db));
    let den = aa * bb - ab * ab;
    if den <= 1e-12 * aa * bb {
        return None;
    }
    let (c, f) = (da.dot(&r), db.dot(&r));
    let s = (ab * f - c * bb) / den;
    let t = (aa * f - ab * c) / den;
    Some((s, t, da.cross(&db).dot(&(-r))))
}

/// Where the line of each pair of wires that share no end comes closest
/// to the other's (`i < k`, pair after pair), by [`line_crossing`]: `None`
/// for wires that share an end and for parallel ones. Into `out`, which
/// keeps its allocation.
pub(crate) fn crossings(
    sensors: &[Sensor],
    wires: &[Wire],
    out: &mut Vec<Option<(f64, f64, f64)>>,
) {
    out.clear();
    for i in 0..wires.len() {
        for k in i + 1..wires.len() {
            out.push(if shares_end(&sensors[i], &sensors[k]) {
                None
            } else {
                line_crossing(
                    (&wires[i].exit, &wires[i].end),
                    (&wires[k].exit, &wires[k].end),
                )
            });
        }
    }
}

/// The pairs of `n` wires, sharing no end, that passed through each other
/// between two instants, from their [`crossings`] there: their lines'
/// closest points inside both wires at both instants, and the one on the
/// other side of the other after. Such a crossing can be quicker than the
/// clearance band takes between samples.
pub(crate) fn crossed(
    n: usize,
    before: &[Option<(f64, f64, f64)>],
    after: &[Option<(f64, f64, f64)>],
) -> Vec<(usize, usize)> {
    let inside = |(s, t, _): (f64, f64, f64)| (0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t);
    let pairs = (0..n).flat_map(|i| (i + 1..n).map(move |k| (i, k)));
    pairs
        .zip(before.iter().zip(after))
        .filter_map(|(ik, lines)| match lines {
            (Some(p), Some(q)) if inside(*p) && inside(*q) && p.2 * q.2 < 0.0 => Some(ik),
            _ => None,
        })
        .collect()
}

/// A collision shape placed in the world: its owner, the shape and its world pose.
pub(crate) type Placed<'a> = (Owner, &'a dyn Shape, Pose);

/// Every reason the pose described by `shapes` and `wires` cannot be measured (empty if it can).
///
/// `shapes` are the robot's and the structure's shapes where they are (the
/// bench's Rapier scene, [`super::Scene::shapes`], or the planner's nominal
/// kinematics); `sensors[i]` owns `wires[i]` and `limits[i]` is its guide's
/// exit-angle limit, rad.
pub(crate) fn check(
    shapes: &[Placed<'_>],
    sensors: &[Sensor],
    wires: &[Wire],
    limits: &[f64],
    clearance: f64,
    gripper: Owner,
) -> Vec<Infeasible> {
    let mut out: Vec<Infeasible> = Vec::new();
    let mut push = |r: Infeasible| {
        if !out.contains(&r) {
            out.push(r);
        }
    };
    for ((s, w), limit) in sensors.iter().zip(wires).zip(limits) {
        if !(s.range.0..=s.range.1).contains(&w.length) {
            push(Infeasible::WireRange {
                sensor: s.name.clone(),
                length: w.length,
                range: s.range,
            });
        }
        if w.angle > *limit {
            push(Infeasible::GuideAngle {
                sensor: s.name.clone(),
                angle: w.angle,
                limit: *limit,
            });
        }
    }
    for (s, w) in sensors.iter().zip(wires) {
        for (owner, shape, pose) in shapes {
            let hit = match contact_part(owner, w, *shape, pose, gripper) {
                Part::Inside => true,
                Part::Clear => false,
                Part::Check(seg) => meets(&seg, *shape, pose),
            };
            if hit {
                push(Infeasible::WireContact {
                    sensor: s.name.clone(),
                    what: *owner,
                });
            }
        }
    }
    for i in 0..wires.len() {
        for k in i + 1..wires.len() {
            if let Some((r, _)) = too_close(sensors, wires, i, k, clearance) {
                push(r);
            }
        }
    }
    for (n, (oa, sa, pa)) in shapes.iter().enumerate() {
        for (ob, sb, pb) in &shapes[n + 1..] {
            let checked = match (oa, ob) {
                (Owner::Link(x), Owner::Link(y)) => x.abs_diff(*y) >= 2,
                (Owner::Base, Owner::Link(y)) | (Owner::Link(y), Owner::Base) => *y >= 1,
                (Owner::Structure(_), Owner::Structure(_)) => false,
                (Owner::Base, Owner::Base) => false,
                _ => true,
            };
            if checked && query::intersection_test(pa, *sa, pb, *sb).is_ok_and(|r| r.intersecting) {
                push(Infeasible::Collision { a: *oa, b: *ob });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    //! The bounds against parry's own queries, and the screened check along
    //! moves against the straightforward one (every pair by parry, no bound).

    use super::*;
    use crate::bench::scene::to_pose;
    use crate::kinematics;
    use crate::model::Model;
    use crate::model::assets::Shape as AssetShape;
    use crate::model::poses;
    use crate::model::rig::Rig;
    use crate::model::robot::{JOINTS, Robot};
    use parry3d_f64::shape::SharedShape;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    fn point(rng: &mut StdRng, r: f64) -> Vector {
        Vector::new(
            rng.random_range(-r..r),
            rng.random_range(-r..r),
            rng.random_range(-r..r),
        )
    }

    fn parry_distance(a: &Segment, shape: &dyn Shape, pose: &Pose) -> f64 {
        query::distance(&Pose::IDENTITY, a, pose, shape)
            .unwrap()
            .distance
    }

    #[test]
    fn the_segment_gap_is_parrys_distance_from_below() {
        let mut rng = StdRng::seed_from_u64(7);
        for n in 0..20_000 {
            let a = Segment::new(point(&mut rng, 1.0), point(&mut rng, 1.0));
            let b = match n % 4 {
                // Nearly parallel, a few µm to mm off.
                0 => {
                    let off = point(&mut rng, 1e-3);
                    let tilt = point(&mut rng, 1e-9);
                    Segment::new(a.a + off, a.b + off + tilt)
                }
                // Through a point of `a`, or up to 10 µm beside it.
                1 => {
                    let p = a.a.lerp(a.b, rng.random_range(0.0..1.0)) + point(&mut rng, 1e-5);
                    Segment::new(p, p + point(&mut rng, 0.5))
                }
                // A point.
                2 => {
                    let p = point(&mut rng, 1.0);
                    Segment::new(p, p)
                }
                _ => Segment::new(point(&mut rng, 1.0), point(&mut rng, 1.0)),
            };
            let d = parry_distance(&a, &b, &Pose::IDENTITY);
            let gap = segment_gap(&a, &b);
            assert!(gap <= d + 1e-15, "gap {gap} over distance {d}");
            // Tight where a skip hangs on it (past the margin; nearer, the
            // closest points' direction is rounding), but where parry takes
            // nearly parallel segments for parallel ones (a looser bound
            // there, never a wrong one).
            if n % 4 != 0 && d > SKIP_MARGIN {
                assert!(gap >= d - 1e-9, "gap {gap} far under distance {d}");
            }
        }
    }

    #[test]
    fn a_shape_is_skipped_only_where_parry_finds_it_clear() {
        // The shapes with a closed form. Any other keeps its bounding sphere,
        // as before these bounds (parry's GJK resolves a cylinder only to a
        // few µm, so no margin makes the sphere agree with it everywhere).
        let shapes = [
            AssetShape::Sphere {
                center: [0.01, -0.02, 0.03],
                radius: 0.05,
            },
            AssetShape::Capsule {
                a: [0.0, 0.0, -0.1],
                b: [0.02, 0.03, 0.2],
                radius: 0.04,
            },
            AssetShape::Cuboid {
                center: [0.0, 0.01, 0.0],
                half_extents: [0.3, 0.02, 0.05],
            },
        ];
        let mut rng = StdRng::seed_from_u64(11);
        for shape in &shapes {
            let (sh, local) = shape.to_parry().unwrap();
            let (mut skipped, mut far) = (0, 0);
            for _ in 0..20_000 {
                let body = Pose::from_parts(
                    point(&mut rng, 1.0),
                    parry3d_f64::math::Rotation::from_scaled_axis(point(&mut rng, 3.0)),
                );
                let pose = body * local;
                // A segment from near the shape's surface: a point on it
                // (parry's projection of a random point), moved out by 10 nm
                // to 1 mm (evenly in the exponent) or in by up to 1 mm.
                let p = point(&mut rng, 0.5) + pose.translation;
                let on = sh.project_point(&pose, p, false).point;
                let out = if rng.random_bool(0.8) {
                    10f64.powf(rng.random_range(-8.0..-3.0))
                } else {
                    -rng.random_range(0.0..1e-3)
                };
                let start = on + (p - on).normalize_or_zero() * out;
                let seg = Segment::new(start, start + point(&mut rng, 0.6));
                let d = parry_distance(&seg, sh.as_ref(), &pose);
                let hit = query::intersection_test(&Pose::IDENTITY, &seg, &pose, sh.as_ref())
                    .unwrap()
                    .intersecting;
                // Over parry's distance only where its GJK cannot resolve
                // the gap (its distance calls a capsule a few 1e-7 m away
                // touching; its intersection test, a few 1e-8 m).
                let g = gap_to(&seg, sh.as_ref(), &pose);
                assert!(
                    g <= d + 1e-12 || (d == 0.0 && g < SKIP_MARGIN),
                    "{shape:?}: gap {g} over distance {d}"
                );
                let clear = clear_of(&seg, sh.as_ref(), &pose);
                if clear {
                    assert!(!hit && d > SKIP_MARGIN / 2.0, "{shape:?}: skipped at {d} m");
                }
                // Parry's distance of a capsule can be ~1e-5 m long.
                if d > 1e-4 {
                    far += 1;
                    skipped += usize::from(clear);
                }
            }
            // Every pair clearly apart is skipped.
            assert_eq!(skipped, far, "{shape:?}");
            assert!(far > 1_000, "{shape:?}: {far}");
        }
    }

    /// [`clashes`] with no bound and no slack: every wire–shape pair and
    /// every pair of wires by parry's queries.
    fn straightforward(
        shapes: &[Placed<'_>],
        sensors: &[Sensor],
        wires: &[Wire],
        clearance: f64,
    ) -> Vec<(Infeasible, f64)> {
        let gripper = gripper_link(JOINTS);
        let mut out = Vec::new();
        for (s, w) in sensors.iter().zip(wires) {
            for (owner, shape, pose) in shapes {
                let parry_meets = |seg: &Segment| {
                    query::intersection_test(&Pose::IDENTITY, seg, pose, *shape)
                        .unwrap()
                        .intersecting
                };
                let deep = match attached_part(owner, w, *shape, pose, gripper) {
                    Part::Inside => Some(depth(&segment(&w.exit, &w.end), *shape, pose)),
                    Part::Clear => None,
                    Part::Check(seg) => parry_meets(&seg).then(|| depth(&seg, *shape, pose)),
                };
                if let Some(d) = deep {
                    let r = Infeasible::WireContact {
                        sensor: s.name.clone(),
                        what: *owner,
                    };
                    if !out.iter().any(|(o, _)| *o == r) {
                        out.push((r, d));
                    }
                }
            }
        }
        for i in 0..wires.len() {
            for k in i + 1..wires.len() {
                let p = pairing(sensors, wires, i, k, clearance);
                let distance = parry_distance(&p.a, &p.b, &Pose::IDENTITY);
                if distance < p.threshold {
                    let r = Infeasible::WiresTooClose {
                        a: sensors[i].name.clone(),
                        b: sensors[k].name.clone(),
                        distance,
                        clearance,
                    };
                    out.push((r, p.threshold - distance));
                }
            }
        }
        out
    }

    #[test]
    fn the_screened_check_along_moves_finds_what_every_query_finds() {
        let model = Model::new(
            Robot::load("doghi").unwrap(),
            Rig::load("isotropic").unwrap(),
        );
        let x = model.nominal_params();
        let wires_at = |q: &[f64]| -> Vec<Wire> {
            let tool = kinematics::tool_frame(&model, &x, q);
            (0..model.n_sensors())
                .map(|i| {
                    let exit = model.rig.ground[model.rig.sensors[i].ground].xyz;
                    let end = tool.point(&kinematics::wire_end(&model, &x, i));
                    Wire {
                        exit,
                        end,
                        angle: 0.0,
                        length: (end - exit).norm(),
                        tension: 0.0,
                    }
                })
                .collect()
        };
        // The robot's and the frame's shapes, and obstacles of every kind
        // halfway along four wires at home, for the moves to sweep through.
        let mut local: Vec<(Owner, SharedShape, Pose)> = Vec::new();
        for s in &model.robot.base_shapes {
            let (sh, p) = s.to_parry().unwrap();
            local.push((Owner::Base, sh, p));
        }
        for (j, joint) in model.robot.joints.iter().enumerate() {
            for s in &joint.link.shapes {
                let (sh, p) = s.to_parry().unwrap();
                local.push((Owner::Link(j), sh, p));
            }
        }
        let home = wires_at(&model.rig.home);
        let at = |i: usize| {
            let m = (home[i].exit + home[i].end) / 2.0;
            [m.x, m.y, m.z]
        };
        let add = |p: [f64; 3], d: [f64; 3]| [p[0] + d[0], p[1] + d[1], p[2] + d[2]];
        let obstacles = [
            AssetShape::Sphere {
                center: at(0),
                radius: 0.03,
            },
            AssetShape::Capsule {
                a: at(1),
                b: add(at(1), [0.0, 0.1, 0.0]),
                radius: 0.02,
            },
            AssetShape::Cuboid {
                center: at(2),
                half_extents: [0.02, 0.05, 0.02],
            },
            AssetShape::Cylinder {
                a: at(3),
                b: add(at(3), [0.0, 0.0, 0.1]),
                radius: 0.02,
            },
        ];
        for (k, s) in model.rig.structure.iter().chain(&obstacles).enumerate() {
            let (sh, p) = s.to_parry().unwrap();
            local.push((Owner::Structure(k), sh, p));
        }
        let place = |q: &[f64]| -> Vec<Placed<'_>> {
            let frames = kinematics::link_frames(&model, &x, q);
            local
                .iter()
                .map(|(owner, sh, p)| {
                    let pose = match owner {
                        Owner::Link(j) => to_pose(&frames[*j]) * *p,
                        _ => *p,
                    };
                    (*owner, sh.as_ref(), pose)
                })
                .collect()
        };
        let clearance = 1e-3;
        let sensors = &model.rig.sensors;
        let (mut contacts, mut close, mut judged, mut pairs) = (0, 0, 0, 0);
        let mut from = model.rig.home;
        // Random poses in draw order, each move sampled at 60 instants.
        for to in poses::uniform(&model.rig.workspace, 25, 3) {
            let mut slack = Slack::new();
            let mut last = wires_at(&from);
            for n in 1..=60 {
                let s = n as f64 / 60.0;
                let q: [f64; JOINTS] = std::array::from_fn(|j| from[j] + (to[j] - from[j]) * s);
                let (shapes, wires) = (place(&q), wires_at(&q));
                slack.advance(&shapes, sensors, &last, &wires);
                let before = slack.gaps.clone();
                let fast = clashes(
                    &shapes,
                    sensors,
                    &wires,
                    clearance,
                    &mut slack.gaps,
                    gripper_link(JOINTS),
                );
                let all = straightforward(&shapes, sensors, &wires, clearance);
                assert_eq!(fast, all, "move to {to:?} at {s}");
                judged += before.iter().filter(|g| **g <= SKIP_MARGIN).count();
                pairs += before.len();
                // Every slack, old or renewed, bounds what it stands for.
                let mut gaps = slack.gaps.iter();
                for w in &wires {
                    let whole = segment(&w.exit, &w.end);
                    for (_, shape, pose) in &shapes {
                        let d = parry_distance(&whole, *shape, pose);
                        assert!(*gaps.next().unwrap() <= d + 1e-12);
                    }
                }
                for i in 0..wires.len() {
                    for k in i + 1..wires.len() {
                        let p = pairing(sensors, &wires, i, k, clearance);
                        let d = parry_distance(&p.a, &p.b, &Pose::IDENTITY);
                        assert!(*gaps.next().unwrap() <= d - p.threshold + 1e-12);
                    }
                }
                for (r, _) in &all {
                    match r {
                        Infeasible::WireContact { .. } => contacts += 1,
                        _ => close += 1,
                    }
                }
                last = wires;
            }
            from = to;
        }
        // Enough of each clash to mean something (723 contacts and 61 pairs
        // too close when written), and most pairs skipped (all but 8.6 %).
        assert!(
            contacts > 300 && close > 30,
            "{contacts} contacts, {close} too close"
        );
        assert!(judged * 5 < pairs, "{judged} of {pairs} pairs judged");
    }
}
