//! The wires' clashes along a move: each recorded sample of the move checked
//! by [`feasibility::clashes`], and each step between two for wires that
//! passed through each other ([`feasibility::crossed`]); each clash kept with
//! the time of its first sample and its deepest one (see
//! [`super::PhysicsConfig::check_moves`]).

use super::feasibility::{self, Infeasible, Placed, Slack};
use super::reel::Wire;
use super::scene::Owner;
use crate::model::rig::Sensor;

/// One clash seen on the way: what, its deepest sample, and when it began.
struct Seen {
    worst: Infeasible,
    depth: f64,
    first: f64,
}

/// The clashes of one move so far, in the order they first appeared.
pub(crate) struct MoveClashes {
    seen: Vec<Seen>,
    /// The wires at the last instant checked.
    last: Vec<Wire>,
    /// Their [`feasibility::crossings`], once the first sample knows the
    /// sensors, and the buffer of the next instant's.
    lines: Option<Vec<Option<(f64, f64, f64)>>>,
    next: Vec<Option<(f64, f64, f64)>>,
    /// What each pair has proven of its clearance, for skipping it.
    slack: Slack,
}

/// Whether `a` and `b` are the same clash (the same wire and body, or the
/// same pair of wires), whatever their distances.
fn same(a: &Infeasible, b: &Infeasible) -> bool {
    match (a, b) {
        (
            Infeasible::WireContact { sensor, what },
            Infeasible::WireContact { sensor: s, what: w },
        ) => sensor == s && what == w,
        (Infeasible::WiresTooClose { a, b, .. }, Infeasible::WiresTooClose { a: x, b: y, .. }) => {
            a == x && b == y
        }
        _ => false,
    }
}

impl MoveClashes {
    /// A move that starts with the wires at `start`.
    pub(crate) fn new(start: Vec<Wire>) -> MoveClashes {
        MoveClashes {
            seen: Vec::new(),
            last: start,
            lines: None,
            next: Vec::new(),
            slack: Slack::new(),
        }
    }

    /// Checks the wires at `time` into the move.
    pub(crate) fn sample(
        &mut self,
        time: f64,
        shapes: &[Placed<'_>],
        sensors: &[Sensor],
        wires: &[Wire],
        clearance: f64,
        gripper: Owner,
    ) {
        self.slack.advance(shapes, sensors, &self.last, wires);
        let mut found = feasibility::clashes(
            shapes,
            sensors,
            wires,
            clearance,
            &mut self.slack.gaps,
            gripper,
        );
        let before = self.lines.get_or_insert_with(|| {
            let mut lines = Vec::new();
            feasibility::crossings(sensors, &self.last, &mut lines);
            lines
        });
        feasibility::crossings(sensors, wires, &mut self.next);
        // Passed through each other since: their distance went to zero.
        for (i, k) in feasibility::crossed(wires.len(), before, &self.next) {
            let r = Infeasible::WiresTooClose {
                a: sensors[i].name.clone(),
                b: sensors[k].name.clone(),
                distance: 0.0,
                clearance,
            };
            found.retain(|(o, _)| !same(o, &r));
            found.push((r, clearance));
        }
        std::mem::swap(before, &mut self.next);
        self.last.clear();
        self.last.extend_from_slice(wires);
        for (clash, depth) in found {
            match self.seen.iter_mut().find(|s| same(&s.worst, &clash)) {
                Some(s) if depth > s.depth => {
                    s.worst = clash;
                    s.depth = depth;
                }
                Some(_) => {}
                None => self.seen.push(Seen {
                    worst: clash,
                    depth,
                    first: time,
                }),
            }
        }
    }

    /// The move's clashes as reasons for the pose it reached.
    pub(crate) fn reasons(self) -> Vec<Infeasible> {
        self.seen
            .into_iter()
            .map(|s| Infeasible::OnTheWay {
                clash: Box::new(s.worst),
                depth: s.depth,
                time: s.first,
            })
            .collect()
    }
}
