//! A picture of the rig that needs no viewer: the robot, its wires and the
//! support structure in two orthographic views (front: x right, z up; top:
//! x right, y up), as SVG, from the shapes the bench collides (the robot
//! asset's link and base shapes, the rig's structure) placed by the given
//! parameters' link frames.

use super::Figure;
use super::plot::escape;
use crate::bench::{Outcome, Simulation, Visit};
use crate::kinematics;
use crate::model::Model;
use crate::model::assets::Shape;
use crate::model::frame::Frame;
use crate::model::poses::Pose;
use nalgebra::{DVector, Vector3};
use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt::Write as _;

/// One wire to draw: a polyline from its nozzle to its end on the gripper.
#[derive(Debug, Clone)]
pub struct DrawnWire {
    /// The sensor's name.
    pub sensor: String,
    /// World points, m: the nozzle hole first, the wire end last.
    pub points: Vec<Vector3<f64>>,
    /// Why the wire cannot measure at this pose, if it cannot.
    pub infeasible: Option<String>,
}

/// The robot at one pose, with its wires.
#[derive(Debug, Clone)]
pub struct Posed {
    /// What the pose is, for the legend.
    pub label: String,
    /// Joint angles, rad.
    pub q: Pose,
    /// The wires at this pose (none to draw the robot alone).
    pub wires: Vec<DrawnWire>,
    /// Drawn in outline only, behind the others (the home pose).
    pub faint: bool,
    /// Why the pose could not be measured, one reason each (empty if it could).
    pub reasons: Vec<String>,
}

/// The wires as straight lines from the nozzle holes to the wire ends at `q`
/// (a tracker rig's beams from the tracker to each reflector), with no
/// verdict (what a model alone says, without a bench).
pub fn straight_wires(model: &Model, x: &DVector<f64>, q: &Pose) -> Vec<DrawnWire> {
    let tool = kinematics::tool_frame(model, x, q);
    if let Some(head) = kinematics::points::tracker_frame(model, x) {
        return beams(model, x, &tool, &head, |_| None);
    }
    model
        .rig
        .sensors
        .iter()
        .enumerate()
        .map(|(i, s)| DrawnWire {
            sensor: s.name.clone(),
            points: vec![
                kinematics::ground_point(model, x, s.ground),
                tool.point(&kinematics::wire_end(model, x, i)),
            ],
            infeasible: None,
        })
        .collect()
}

/// A tracker's beams from its head to each reflector on the gripper at
/// `tool`, each with what `trouble` says of its reflector.
fn beams(
    model: &Model,
    x: &DVector<f64>,
    tool: &Frame,
    head: &Frame,
    trouble: impl Fn(&str) -> Option<String>,
) -> Vec<DrawnWire> {
    model
        .rig
        .gripper
        .iter()
        .enumerate()
        .map(|(k, r)| DrawnWire {
            sensor: r.name.clone(),
            points: vec![head.p, tool.point(&kinematics::gripper_point(model, x, k))],
            infeasible: trouble(&r.name),
        })
        .collect()
}

/// Why the tracker cannot sight `reflector` at a visit, its reasons joined by "; ".
fn beam_trouble(outcome: &Outcome, reflector: &str) -> Option<String> {
    let Outcome::Infeasible(r) = outcome else {
        return None;
    };
    let why: Vec<String> = r
        .iter()
        .filter(|r| r.reflector() == Some(reflector))
        .map(ToString::to_string)
        .collect();
    (!why.is_empty()).then(|| why.join("; "))
}

/// The settled robot of a bench visit with its wires as the bench had them
/// (around the nozzle lips), each wire a reason concerns marked with it;
/// `pose` numbers it as the report's infeasible list does (its place in the
/// visits, not the visit index, which counts the zeroing visit).
fn visit_posed(model: &Model, x: &DVector<f64>, pose: usize, v: &Visit) -> Posed {
    let reasons = v.outcome.reasons().unwrap_or_default();
    let wires = match kinematics::points::tracker_frame(model, x) {
        Some(head) => beams(
            model,
            x,
            &kinematics::tool_frame(model, x, &v.truth.q),
            &head,
            |r| beam_trouble(&v.outcome, r),
        ),
        None => model
            .rig
            .sensors
            .iter()
            .zip(&v.truth.wires)
            .map(|(s, w)| DrawnWire {
                sensor: s.name.clone(),
                points: vec![kinematics::ground_point(model, x, s.ground), w.exit, w.end],
                infeasible: v.outcome.wire_trouble(&s.name),
            })
            .collect(),
    };
    let measured = if reasons.is_empty() {
        "measured"
    } else {
        "not measured"
    };
    Posed {
        label: format!("pose {pose} ({measured})"),
        q: v.truth.q,
        wires,
        faint: false,
        reasons,
    }
}

/// The picture's file name beside a report, which shows it first.
pub const FILE: &str = "rig.svg";

/// [`of_simulation`] as a report's figure, [`FILE`].
pub(crate) fn figure(sim: &Simulation) -> Figure {
    Figure {
        file: FILE,
        caption: if sim.model.rig.tracker.is_some() {
            "The tracker rig and the true robot, front and top views: at home (outline) and at \
             one visited pose, the tracker's beams to the reflectors, those it could not sight in red"
        } else {
            "The rig and the true robot, front and top views: at home (outline) and at \
             one visited pose, wires that could not measure in red"
        }
        .into(),
        svg: of_simulation(sim),
    }
}

/// The true robot of a bench run at home (outline) and at one visited pose:
/// the first whose wires could not measure, else the first not measured, else
/// the first visit.
pub fn of_simulation(sim: &Simulation) -> String {
    let (model, x) = (&sim.model, &sim.truth.params);
    let wire_trouble = |v: &&Visit| match &v.outcome {
        Outcome::Infeasible(why) => why.iter().any(|r| !r.sensors().is_empty()),
        Outcome::Measured(_) => false,
    };
    let shown = sim
        .visits
        .iter()
        .position(|v| wire_trouble(&v))
        .or_else(|| sim.visits.iter().position(|v| v.readings().is_none()))
        .or((!sim.visits.is_empty()).then_some(0));
    let home = model.rig.home;
    let mut poses = vec![Posed {
        label: "home (the encoders' zero)".into(),
        q: home,
        wires: straight_wires(model, x, &home),
        faint: true,
        reasons: Vec::new(),
    }];
    poses.extend(shown.map(|k| visit_posed(model, x, k, &sim.visits[k])));
    svg(
        &format!(
            "Rig `{}` with robot `{}` (true geometry, as the bench simulated it)",
            model.rig.name, model.robot.name
        ),
        model,
        x,
        &poses,
    )
}

/// A 2D shape in a view, px before scaling: a thick segment with round ends
/// (a capsule seen from anywhere), a disc, or a convex polygon.
#[derive(Debug, Clone)]
enum Flat {
    Stadium([f64; 2], [f64; 2], f64),
    Disc([f64; 2], f64),
    Polygon(Vec<[f64; 2]>),
}

impl Flat {
    fn extent(&self) -> [f64; 4] {
        let grow = |p: &[f64; 2], r: f64, e: &mut [f64; 4]| {
            e[0] = e[0].min(p[0] - r);
            e[1] = e[1].min(p[1] - r);
            e[2] = e[2].max(p[0] + r);
            e[3] = e[3].max(p[1] + r);
        };
        let mut e = [f64::INFINITY, f64::INFINITY, -f64::INFINITY, -f64::INFINITY];
        match self {
            Flat::Stadium(a, b, r) => {
                grow(a, *r, &mut e);
                grow(b, *r, &mut e);
            }
            Flat::Disc(c, r) => grow(c, *r, &mut e),
            Flat::Polygon(ps) => ps.iter().for_each(|p| grow(p, 0.0, &mut e)),
        }
        e
    }
}

/// A view: which world axes are right and up, and which points away from the viewer.
#[derive(Debug, Clone, Copy)]
struct View {
    name: &'static str,
    right: usize,
    up: usize,
    /// The world axis and its sign along which points are farther from the viewer.
    away: (usize, f64),
}

const VIEWS: [View; 2] = [
    View {
        name: "front (x right, z up)",
        right: 0,
        up: 2,
        away: (1, 1.0),
    },
    View {
        name: "top (x right, y up)",
        right: 0,
        up: 1,
        away: (2, -1.0),
    },
];

impl View {
    fn flat(&self, p: &Vector3<f64>) -> [f64; 2] {
        [p[self.right], p[self.up]]
    }

    fn depth(&self, p: &Vector3<f64>) -> f64 {
        p[self.away.0] * self.away.1
    }
}

/// How a shape is painted.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Paint {
    Structure,
    Robot,
    Faint,
}

impl Paint {
    /// Outline and fill colours.
    fn colours(self) -> (&'static str, &'static str) {
        match self {
            Paint::Structure => ("#8c8c8c", "#d9d9d9"),
            Paint::Robot => ("#8a4b0f", "#f4b46b"),
            Paint::Faint => ("#777", "none"),
        }
    }

    fn attributes(self) -> String {
        let (stroke, fill) = self.colours();
        let dash = if self == Paint::Faint {
            r#" stroke-dasharray="4 3""#
        } else {
            ""
        };
        format!(r#"fill="{fill}" stroke="{stroke}"{dash}"#)
    }
}

/// A shape's world points to project: its convex hull's corners (a cylinder
/// by its end circles), or its axis with a radius.
enum Solid {
    Round(Vec<Vector3<f64>>, f64),
    Hull(Vec<Vector3<f64>>),
}

/// `shape` (in the frame `f`) as world geometry.
fn solid(shape: &Shape, f: &Frame) -> Solid {
    let v = |p: &[f64; 3]| f.point(&Vector3::from(*p));
    match shape {
        Shape::Capsule { a, b, radius } => Solid::Round(vec![v(a), v(b)], *radius),
        Shape::Sphere { center, radius } => Solid::Round(vec![v(center)], *radius),
        Shape::Cuboid {
            center,
            half_extents: h,
        } => Solid::Hull(
            (0..8)
                .map(|k| {
                    let s = |bit: usize, i: usize| if k >> bit & 1 == 1 { h[i] } else { -h[i] };
                    v(&[
                        center[0] + s(0, 0),
                        center[1] + s(1, 1),
                        center[2] + s(2, 2),
                    ])
                })
                .collect(),
        ),
        Shape::Cylinder { a, b, radius } => {
            let (a, b) = (Vector3::from(*a), Vector3::from(*b));
            let axis = (b - a).normalize();
            // Two directions across the axis span the end circles.
            let u = axis.cross(&Vector3::x()).try_normalize(1e-9);
            let u = u.unwrap_or_else(|| axis.cross(&Vector3::y()).normalize());
            let w = axis.cross(&u);
            let mut pts = Vec::with_capacity(48);
            for end in [a, b] {
                for k in 0..24 {
                    let t = k as f64 * std::f64::consts::TAU / 24.0;
                    pts.push(f.point(&(end + (u * t.cos() + w * t.sin()) * *radius)));
                }
            }
            Solid::Hull(pts)
        }
        Shape::Convex { points } => Solid::Hull(points.iter().map(v).collect()),
    }
}

/// The convex hull of 2D points, counter-clockwise (Andrew's monotone chain).
fn hull(mut ps: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    ps.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    ps.dedup();
    if ps.len() < 3 {
        return ps;
    }
    let cross = |o: &[f64; 2], a: &[f64; 2], b: &[f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut out: Vec<[f64; 2]> = Vec::with_capacity(ps.len() + 1);
    for pass in [ps.clone(), ps.into_iter().rev().collect()] {
        let start = out.len();
        for p in pass {
            while out.len() >= start + 2
                && cross(&out[out.len() - 2], &out[out.len() - 1], &p) <= 0.0
            {
                out.pop();
            }
            out.push(p);
        }
        out.pop();
    }
    out
}

/// One item of a view, with its distance from the viewer.
struct Item {
    depth: f64,
    flat: Flat,
    paint: Paint,
}

fn items(view: &View, shapes: &[(Paint, &Shape, Frame)]) -> Vec<Item> {
    shapes
        .iter()
        .map(|(paint, shape, f)| {
            let (pts, flat) = match solid(shape, f) {
                Solid::Round(pts, r) => {
                    let flat = match pts.as_slice() {
                        [c] => Flat::Disc(view.flat(c), r),
                        _ => Flat::Stadium(view.flat(&pts[0]), view.flat(&pts[1]), r),
                    };
                    (pts, flat)
                }
                Solid::Hull(pts) => {
                    let flat = Flat::Polygon(hull(pts.iter().map(|p| view.flat(p)).collect()));
                    (pts, flat)
                }
            };
            let depth = pts.iter().map(|p| view.depth(p)).sum::<f64>() / pts.len() as f64;
            Item {
                depth,
                flat,
                paint: *paint,
            }
        })
        .collect()
}

const PANEL: f64 = 460.0;
const MARGIN: f64 = 30.0;
const TITLE: f64 = 56.0;
const LINE: f64 = 16.0;
const WIRE: &str = "#1f77b4";
const BAD_WIRE: &str = "#d62728";
const BEAM: &str = "#9467bd";

/// A capsule seen from the side (segment `a`–`b`, radius `r`) as a polygon:
/// its outline, to draw without hiding what is behind.
fn stadium_outline(a: &[f64; 2], b: &[f64; 2], r: f64) -> Vec<[f64; 2]> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy);
    let start = if len > 0.0 { dy.atan2(dx) } else { 0.0 };
    let mut out = Vec::with_capacity(26);
    // Half a circle round `b` from the left of a→b to its right, then round `a` back.
    for (c, from) in [(b, start - FRAC_PI_2), (a, start + FRAC_PI_2)] {
        for k in 0..=12 {
            let t = from + PI * k as f64 / 12.0;
            out.push([c[0] + r * t.cos(), c[1] + r * t.sin()]);
        }
    }
    out
}

/// The world points the gripper bracket joins at a pose: the tool frame's
/// origin, the rig's gripper points (reflectors, wire anchors) and the wire ends.
fn bracket_points(model: &Model, x: &DVector<f64>, p: &Posed) -> Vec<Vector3<f64>> {
    let tool = kinematics::tool_frame(model, x, &p.q);
    let mut pts = vec![tool.p];
    pts.extend(
        (0..model.rig.gripper.len()).map(|k| tool.point(&kinematics::gripper_point(model, x, k))),
    );
    pts.extend(p.wires.iter().filter(|w| !w.points.is_empty()).map(|w| {
        // A tracker's beam ends on its reflector; a wire on its end.
        w.points[w.points.len() - 1]
    }));
    pts
}

/// The gripper bracket: the hull of its points in the view, a grey plate
/// (the home pose's an outline).
fn bracket(s: &mut String, pts: &[[f64; 2]], faint: bool, at: &dyn Fn(&[f64; 2]) -> (f64, f64)) {
    let corners: Vec<String> = hull(pts.to_vec())
        .iter()
        .map(|p| {
            let (x, y) = at(p);
            format!("{x:.1},{y:.1}")
        })
        .collect();
    let style = if faint {
        r##"fill="none" stroke="#777" stroke-dasharray="4 3""##
    } else {
        r##"fill="#6b6b6b" fill-opacity="0.85" stroke="#333" stroke-width="1.5" stroke-linejoin="round""##
    };
    let _ = writeln!(
        s,
        r#"<polygon points="{}" {style}><title>gripper bracket</title></polygon>"#,
        corners.join(" ")
    );
}

/// A laser tracker at `(x, y)` px: its head, and in a side view its tripod.
fn tracker_symbol(s: &mut String, (x, y): (f64, f64), side: bool) {
    if side {
        let _ = write!(
            s,
            r##"<path d="M{x:.1},{y:.1} l-9,16 M{x:.1},{y:.1} l9,16 M{x:.1},{y:.1} l0,16" stroke="#333" stroke-width="1.5" fill="none"/>"##
        );
    }
    let _ = writeln!(
        s,
        r##"<circle cx="{x:.1}" cy="{y:.1}" r="6" fill="{BEAM}" stroke="#333" stroke-width="1.5"><title>laser tracker</title></circle>"##
    );
}

/// A scale bar in the bottom left corner of the panel at `x0`: a round length
/// (1, 2 or 5 × 10ⁿ m) near a quarter of the panel, at `scale` px per m.
fn scale_bar(s: &mut String, x0: f64, scale: f64) {
    let want = 0.25 * (PANEL - 2.0 * MARGIN) / scale;
    let decade = 10f64.powf(want.log10().floor());
    let length = [5.0, 2.0, 1.0]
        .iter()
        .map(|m| m * decade)
        .find(|l| *l <= want)
        .unwrap_or(decade);
    let (x, y, w) = (x0 + 14.0, TITLE + PANEL - 12.0, length * scale);
    let text = if length >= 1.0 {
        format!("{} m", length)
    } else {
        format!("{} mm", (length * 1e3).round())
    };
    let _ = writeln!(
        s,
        r##"<g><path d="M{x:.1},{:.1} v5 h{w:.1} v-5" stroke="#333" stroke-width="1.5" fill="none"/><text x="{:.1}" y="{:.1}" text-anchor="middle" font-size="11" fill="#333">{text}</text></g>"##,
        y - 5.0,
        x + w / 2.0,
        y - 8.0
    );
}

/// The picture: `poses` of the robot (parameters `x`) with their wires, the
/// structure and the nozzles, front and top views at one scale, and a legend
/// naming each pose and every wire that cannot measure, with why.
pub fn svg(title: &str, model: &Model, x: &DVector<f64>, poses: &[Posed]) -> String {
    // Faint poses first, so the others are painted over them.
    let mut order: Vec<&Posed> = poses.iter().collect();
    order.sort_by_key(|p| !p.faint);
    let shapes = scene_shapes(model, x, &order);
    let head = kinematics::points::tracker_frame(model, x);
    let nozzles: Vec<Vector3<f64>> = model
        .rig
        .sensors
        .iter()
        .map(|s| kinematics::ground_point(model, x, s.ground))
        .collect();
    let views: Vec<(View, Vec<Item>)> = VIEWS
        .iter()
        .map(|v| {
            let mut it = items(v, &shapes);
            // Far first; the faint (home) outline over everything, so a
            // pose that stands in front of home does not hide it.
            it.sort_by(|a, b| {
                (a.paint == Paint::Faint)
                    .cmp(&(b.paint == Paint::Faint))
                    .then(b.depth.total_cmp(&a.depth))
            });
            (*v, it)
        })
        .collect();
    let (scale, boxes) = one_scale(&views, poses, &nozzles);
    let legend_lines = poses.len()
        + poses.iter().map(|p| p.reasons.len()).sum::<usize>()
        + if head.is_some() { 3 } else { 2 };
    let width = PANEL * views.len() as f64;
    let height = TITLE + PANEL + LINE * legend_lines as f64 + 12.0;
    let mut s = String::new();
    super::plot::header(&mut s, width, height, title);
    for (k, ((v, it), e)) in views.iter().zip(&boxes).enumerate() {
        let x0 = PANEL * k as f64;
        // Centre the drawing in its panel.
        let cx = x0 + PANEL / 2.0 - scale * (e[0] + e[2]) / 2.0;
        let cy = TITLE + PANEL / 2.0 + scale * (e[1] + e[3]) / 2.0;
        let at = |p: &[f64; 2]| (cx + scale * p[0], cy - scale * p[1]);
        let _ = writeln!(
            s,
            r##"<g><rect x="{:.1}" y="{TITLE}" width="{:.1}" height="{PANEL}" fill="none" stroke="#ccc"/><text x="{:.1}" y="{:.1}" text-anchor="middle" fill="#555">{}</text>"##,
            x0 + 4.0,
            PANEL - 8.0,
            x0 + PANEL / 2.0,
            TITLE - 6.0,
            v.name
        );
        for i in it {
            draw_item(&mut s, i, scale, &at);
        }
        for p in &order {
            let pts: Vec<[f64; 2]> = bracket_points(model, x, p)
                .iter()
                .map(|q| v.flat(q))
                .collect();
            bracket(&mut s, &pts, p.faint, &at);
        }
        if let Some(head) = &head {
            tracker_symbol(&mut s, at(&v.flat(&head.p)), v.up == 2);
        }
        // Wires over everything: they are what the picture is about.
        draw_wires(&mut s, &order, v, head.is_some(), &at);
        name_wires(&mut s, order.last().copied(), v, head.is_some(), &at);
        scale_bar(&mut s, x0, scale);
        for (n, sensor) in nozzles.iter().zip(&model.rig.sensors) {
            let (x, y) = at(&v.flat(n));
            let _ = writeln!(
                s,
                r#"<circle cx="{x:.1}" cy="{y:.1}" r="2.5" fill="black"><title>{} nozzle</title></circle>"#,
                escape(&sensor.name)
            );
        }
        s.push_str("</g>\n");
    }
    legend(&mut s, poses, head.is_some());
    s.push_str("</svg>\n");
    s
}

/// What the picture draws of the scene: the rig's structure and the robot's
/// base, then each pose's links, in `order`.
fn scene_shapes<'m>(
    model: &'m Model,
    x: &DVector<f64>,
    order: &[&Posed],
) -> Vec<(Paint, &'m Shape, Frame)> {
    let identity = Frame {
        r: nalgebra::Matrix3::identity(),
        p: Vector3::zeros(),
    };
    let mut shapes: Vec<(Paint, &Shape, Frame)> = Vec::new();
    shapes.extend(
        model
            .rig
            .structure
            .iter()
            .map(|s| (Paint::Structure, s, identity)),
    );
    shapes.extend(
        model
            .robot
            .base_shapes
            .iter()
            .map(|s| (Paint::Structure, s, identity)),
    );
    for p in order {
        let frames = kinematics::link_frames(model, x, &p.q);
        let paint = if p.faint { Paint::Faint } else { Paint::Robot };
        for (j, joint) in model.robot.joints.iter().enumerate() {
            shapes.extend(joint.link.shapes.iter().map(|s| (paint, s, frames[j])));
        }
    }
    shapes
}

/// One scale for both views, from everything drawn, and each view's extent
/// `[x_min, y_min, x_max, y_max]` (m).
fn one_scale(
    views: &[(View, Vec<Item>)],
    poses: &[Posed],
    nozzles: &[Vector3<f64>],
) -> (f64, Vec<[f64; 4]>) {
    let mut scale = f64::INFINITY;
    let mut boxes = Vec::new();
    for (v, it) in views {
        let mut e = [f64::INFINITY, f64::INFINITY, -f64::INFINITY, -f64::INFINITY];
        let wire_points = poses
            .iter()
            .flat_map(|p| p.wires.iter().flat_map(|w| w.points.iter()))
            .chain(nozzles);
        let extents = it
            .iter()
            .map(|i| i.flat.extent())
            .chain(wire_points.map(|p| Flat::Disc(v.flat(p), 0.0).extent()));
        for x in extents {
            e = [
                e[0].min(x[0]),
                e[1].min(x[1]),
                e[2].max(x[2]),
                e[3].max(x[3]),
            ];
        }
        if !e.iter().all(|c| c.is_finite()) {
            e = [-1.0, -1.0, 1.0, 1.0];
        }
        let span = (e[2] - e[0]).max(e[3] - e[1]).max(1e-3);
        scale = scale.min((PANEL - 2.0 * MARGIN) / span);
        boxes.push(e);
    }
    (scale, boxes)
}

/// One flattened shape, at `scale` (px/m), `at` placing view coordinates.
fn draw_item(s: &mut String, i: &Item, scale: f64, at: &dyn Fn(&[f64; 2]) -> (f64, f64)) {
    let paint = i.paint.attributes();
    match &i.flat {
        Flat::Stadium(a, b, r) => {
            let ((x1, y1), (x2, y2)) = (at(a), at(b));
            let w = 2.0 * r * scale;
            // Outline then body: a thick line with round caps is the capsule's outline.
            let (stroke, fill) = i.paint.colours();
            if i.paint == Paint::Faint {
                // Its outline only: drawn over the posed robot, it must not hide it.
                polygon(s, &stadium_outline(a, b, *r), &paint, at);
            } else {
                let _ = writeln!(
                    s,
                    r#"<line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{stroke}" stroke-width="{:.1}" stroke-linecap="round"/><line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{fill}" stroke-width="{:.1}" stroke-linecap="round"/>"#,
                    w.max(1.0) + 2.0,
                    w.max(1.0)
                );
            }
        }
        Flat::Disc(c, r) => {
            let (x, y) = at(c);
            let _ = writeln!(
                s,
                r#"<circle cx="{x:.1}" cy="{y:.1}" r="{:.1}" {paint}/>"#,
                (r * scale).max(0.5)
            );
        }
        Flat::Polygon(ps) => polygon(s, ps, &paint, at),
    }
}

/// A polygon through `ps` (view coordinates) with `paint`'s attributes.
fn polygon(s: &mut String, ps: &[[f64; 2]], paint: &str, at: &dyn Fn(&[f64; 2]) -> (f64, f64)) {
    let pts: Vec<String> = ps
        .iter()
        .map(|p| {
            let (x, y) = at(p);
            format!("{x:.1},{y:.1}")
        })
        .collect();
    let _ = writeln!(s, r#"<polygon points="{}" {paint}/>"#, pts.join(" "));
}

/// Every pose's wires (a tracker's beams when `beams`) in view `v`, dashed red
/// where they cannot measure, each with its sensor and why as a tooltip.
fn draw_wires(
    s: &mut String,
    order: &[&Posed],
    v: &View,
    beams: bool,
    at: &dyn Fn(&[f64; 2]) -> (f64, f64),
) {
    for p in order {
        for w in &p.wires {
            let pts: Vec<String> = w
                .points
                .iter()
                .map(|q| {
                    let (x, y) = at(&v.flat(q));
                    format!("{x:.1},{y:.1}")
                })
                .collect();
            let style = match (&w.infeasible, p.faint) {
                (Some(_), _) => {
                    format!(r#"stroke="{BAD_WIRE}" stroke-width="2" stroke-dasharray="6 3""#)
                }
                (None, true) => format!(
                    r#"stroke="{}" stroke-width="1" stroke-opacity="0.35""#,
                    if beams { BEAM } else { WIRE }
                ),
                (None, false) if beams => {
                    format!(r#"stroke="{BEAM}" stroke-width="1.3" stroke-dasharray="2 2""#)
                }
                (None, false) => format!(r#"stroke="{WIRE}" stroke-width="1.3""#),
            };
            let tip = match &w.infeasible {
                Some(why) => format!("{}: {why}", w.sensor),
                None => w.sensor.clone(),
            };
            let _ = writeln!(
                s,
                r#"<polyline points="{}" fill="none" {style}><title>{}</title></polyline>"#,
                pts.join(" "),
                escape(&tip)
            );
        }
    }
}

/// Each wire named once, on the pose the picture is about (home if alone).
fn name_wires(
    s: &mut String,
    pose: Option<&Posed>,
    v: &View,
    beams: bool,
    at: &dyn Fn(&[f64; 2]) -> (f64, f64),
) {
    let Some(p) = pose else {
        return;
    };
    for w in &p.wires {
        let (a, b) = if beams {
            // Beams share their start: name each near its reflector.
            (w.points[w.points.len() - 1], w.points[0])
        } else {
            (w.points[0], w.points[w.points.len() - 1])
        };
        let (x, y) = at(&v.flat(&(a + (b - a) * 0.3)));
        let colour = if w.infeasible.is_some() {
            BAD_WIRE
        } else {
            WIRE
        };
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" font-size="11" fill="{colour}" stroke="white" stroke-width="3" paint-order="stroke">{}</text>"#,
            x + 3.0,
            y - 3.0,
            escape(&w.sensor)
        );
    }
}

/// The legend below the panels: each pose and what stops its wires (a
/// tracker's beams when `tracker`), then the wires and the bracket.
fn legend(s: &mut String, poses: &[Posed], tracker: bool) {
    // The legend: a swatch (drawn at the line's baseline `y`) and its text per line.
    let faint_line = |y: f64| {
        format!(
            r##"<line x1="10" y1="{0:.1}" x2="36" y2="{0:.1}" stroke="#777" stroke-dasharray="4 3"/>"##,
            y - 4.0
        )
    };
    let robot_box = |y: f64| {
        format!(
            r##"<rect x="10" y="{:.1}" width="26" height="9" fill="#f4b46b" stroke="#8a4b0f"/>"##,
            y - 9.0
        )
    };
    let wire_line = |y: f64| {
        format!(
            r#"<line x1="10" y1="{0:.1}" x2="36" y2="{0:.1}" stroke="{WIRE}" stroke-width="1.3"/>"#,
            y - 4.0
        )
    };
    let beam_line = |y: f64| {
        format!(
            r#"<line x1="10" y1="{0:.1}" x2="36" y2="{0:.1}" stroke="{BEAM}" stroke-width="1.3" stroke-dasharray="2 2"/>"#,
            y - 4.0
        )
    };
    let bad_line = |y: f64| {
        format!(
            r#"<line x1="10" y1="{0:.1}" x2="36" y2="{0:.1}" stroke="{BAD_WIRE}" stroke-width="2" stroke-dasharray="6 3"/>"#,
            y - 4.0
        )
    };
    type Swatch<'a> = &'a dyn Fn(f64) -> String;
    let cross = |y: f64| {
        format!(
            r#"<text x="23" y="{y:.1}" text-anchor="middle" fill="{BAD_WIRE}" font-weight="bold">×</text>"#
        )
    };
    let bad = poses
        .iter()
        .flat_map(|p| &p.wires)
        .filter(|w| w.infeasible.is_some())
        .count();
    let mut legend: Vec<(Swatch<'_>, String)> = Vec::new();
    for p in poses {
        let swatch: Swatch<'_> = if p.faint { &faint_line } else { &robot_box };
        legend.push((swatch, format!("robot at {}", p.label)));
        for why in &p.reasons {
            // A reason about wires is drawn on them; any other only said.
            let on_wire = p.wires.iter().any(|w| {
                w.infeasible
                    .as_deref()
                    .is_some_and(|t| t.contains(why.as_str()))
            });
            let swatch: Swatch<'_> = if on_wire { &bad_line } else { &cross };
            legend.push((swatch, why.clone()));
        }
    }
    let tracker_swatch = |y: f64| {
        let mut t = String::new();
        tracker_symbol(&mut t, (23.0, y - 6.0), true);
        t
    };
    let bracket_swatch = |y: f64| {
        format!(
            r##"<rect x="14" y="{:.1}" width="18" height="7" fill="#6b6b6b" stroke="#333"/>"##,
            y - 8.0
        )
    };
    if tracker {
        legend.push((&tracker_swatch, "laser tracker (head on its tripod)".into()));
        legend.push((
            &beam_line,
            format!("its beams to the reflectors R1 … on the gripper bracket; {bad} not sighted (red, dashed)"),
        ));
        legend.push((
            &bracket_swatch,
            "gripper bracket holding the reflectors".into(),
        ));
    } else {
        legend.push((
            &wire_line,
            format!("wires S1 … from their nozzle (black dot) to the gripper bracket; {bad} cannot measure (red, dashed)"),
        ));
        legend.push((
            &bracket_swatch,
            "gripper bracket where the wires end".into(),
        ));
    }
    for (i, (swatch, text)) in legend.iter().enumerate() {
        let y = TITLE + PANEL + LINE * (i + 1) as f64;
        let _ = writeln!(
            s,
            r#"<g>{}<text x="44" y="{y:.1}">{}</text></g>"#,
            swatch(y),
            escape(text)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::hull;

    #[test]
    fn the_hull_holds_every_point_on_its_inner_side_and_only_input_corners() {
        // A fixed scatter (a linear congruential sequence) with repeats and collinear points.
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 33) % 1000) as f64 / 10.0
        };
        let mut ps: Vec<[f64; 2]> = (0..200).map(|_| [next(), next()]).collect();
        ps.extend([[0.0, 0.0], [50.0, 0.0], [100.0, 0.0], [0.0, 0.0]]);
        let h = hull(ps.clone());
        assert!(h.len() >= 3);
        for (i, a) in h.iter().enumerate() {
            let b = h[(i + 1) % h.len()];
            assert!(ps.contains(a));
            for p in &ps {
                let cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
                assert!(cross >= 0.0, "{p:?} lies outside the edge {a:?}–{b:?}");
            }
        }
        // Collinear points on an edge are not corners.
        assert!(!h.contains(&[50.0, 0.0]));
    }
}
