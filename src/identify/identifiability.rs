//! Identifiability of the parameters from a pose set: the scaled-Jacobian SVD,
//! the numerical rank, the null space as named parameter combinations, an
//! identifiable subset by QR with column pivoting in a priority order, and the
//! observability indices O1–O5.
//!
//! Columns are scaled to unit norm first, so metres and radians compare and
//! the spectrum says how well each direction is seen, not which unit it has.

use crate::error::{Error, Result};
use crate::kinematics::stacked_jacobian;
use crate::model::robot::MAX_JOINTS;
use crate::model::{Model, ParamKind, ParamLayout};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Default relative rank tolerance: `σ_i > RTOL·σ_1` counts as identifiable.
///
/// Exact structural null directions give `σ/σ_1 ≈ 1e-16` here; the weakest
/// identifiable directions of the shipped rigs sit above `1e-5`. `1e-9` leaves
/// several decades on either side.
pub const RTOL: f64 = 1e-9;

/// Parameter groups a priority order is written in.
pub(crate) const GROUPS: &[(&str, &str)] = &[
    ("robot", "joint-axis errors a1..beta6 (base and arm)"),
    (
        "gripper",
        "gripper points G*.x/y/z (a tracker's reflectors R*)",
    ),
    ("dl", "zero-setting errors dl*"),
    ("ground", "ground points B*.x/y/z (a tracker's pose T.*)"),
    ("tool", "gripper-frame errors a7 b7 c7 alpha7 beta7 gamma7"),
    (
        "base",
        "joints 1 and 2's axis errors a1..beta2 (where the robot stands)",
    ),
    (
        "arm",
        "joints 3 to N's axis errors a3..betaN, N the last joint (a3..beta6 on a 6R arm)",
    ),
    (
        "tracker",
        "a tracker rig's pose errors T.x T.y T.z T.alpha T.beta T.gamma",
    ),
    ("reflectors", "a tracker rig's reflectors R*.x/y/z"),
];

/// The default priority: the arm's axes first, then the rig, then the
/// robot's base and the tool last, so that the gauges the readings cannot
/// see are held in the base and the tool (the exported robot's base and tool
/// stay nominal, the rig absorbs the world and gripper frames;
/// docs/identifiability.md, "Choosing the subset").
pub const DEFAULT_PRIORITY: &str = "arm,gripper,dl,ground,base,tool";

/// A parameter group of a priority order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Group {
    /// `robot`: the joint-axis errors `a1 … beta6`.
    Robot,
    /// `gripper`: the gripper points' coordinates.
    Gripper,
    /// `dl`: the sensors' zero-setting errors.
    Dl,
    /// `ground`: the ground points' coordinates.
    Ground,
    /// `tool`: the gripper-frame errors `a7 b7 c7 alpha7 beta7 gamma7`.
    Tool,
    /// `base`: joints 1 and 2's axis errors `a1 … beta2`: joint 1's axis and
    /// what carries a rotation about it and a translation along it, the six
    /// directions of the world frame.
    Base,
    /// `arm`: joints 3 to N's axis errors `a3 … betaN`, N the last joint
    /// (`a3 … beta6` on a 6R arm).
    Arm,
    /// `tracker`: a tracker rig's pose errors `T.x … T.gamma` (in `ground` too).
    Tracker,
    /// `reflectors`: a tracker rig's reflectors `R1.x …` (in `gripper` too).
    Reflectors,
}

impl Group {
    /// Every group, in [`GROUPS`]' order.
    pub(crate) const ALL: [Group; 9] = [
        Group::Robot,
        Group::Gripper,
        Group::Dl,
        Group::Ground,
        Group::Tool,
        Group::Base,
        Group::Arm,
        Group::Tracker,
        Group::Reflectors,
    ];

    /// The name it is written with.
    pub(crate) fn name(self) -> &'static str {
        GROUPS[self as usize].0
    }

    /// The indices of the group's parameters in `model`.
    fn members(self, model: &Model) -> Vec<usize> {
        let tool = model.layout.gripper_frame();
        let kind = |i: usize| model.layout.kind(i);
        (0..model.n_params())
            .filter(|&i| match self {
                Group::Robot => i < tool,
                Group::Base => i < ParamLayout::joint(2),
                Group::Arm => (ParamLayout::joint(2)..tool).contains(&i),
                Group::Tool => (tool..tool + 6).contains(&i),
                Group::Gripper => kind(i) == ParamKind::Gripper,
                Group::Ground => matches!(kind(i), ParamKind::Ground | ParamKind::GroundRotation),
                Group::Dl => kind(i) == ParamKind::ZeroOffset,
                Group::Tracker => {
                    model.layout.tracker
                        && (model.layout.tracker()..model.layout.tracker() + 6).contains(&i)
                }
                Group::Reflectors => model.layout.tracker && kind(i) == ParamKind::Gripper,
            })
            .collect()
    }
}

/// One entry of a priority order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PriorityEntry {
    /// Every parameter of a group.
    Group(Group),
    /// One parameter, by name (`a2`, `B1.x`, `dl3`).
    Parameter(String),
}

/// Which parameters the identifiable subset takes first where the readings
/// cannot tell them all apart: groups and parameter names, most wanted first.
/// Each entry is a tier; parameters not named go last.
///
/// Written as a comma-separated list (`arm,gripper,dl,ground,base,tool`, the
/// [`Default`]) in scenario files, on the command line and through serde.
/// Parsing checks the groups and the form of parameter names; whether the
/// model has each named parameter is checked by [`Priority::tiers`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Priority(pub Vec<PriorityEntry>);

impl Default for Priority {
    fn default() -> Self {
        Priority(
            [
                Group::Arm,
                Group::Gripper,
                Group::Dl,
                Group::Ground,
                Group::Base,
                Group::Tool,
            ]
            .map(PriorityEntry::Group)
            .to_vec(),
        )
    }
}

/// The error of an entry that names neither a group nor a parameter.
fn unknown_entry(entry: &str) -> Error {
    let groups: Vec<&str> = GROUPS.iter().map(|g| g.0).collect();
    Error::input(format!(
        "priority entry `{entry}`: expected a group ({}) or a parameter name such as a2, B1.x, dl3, T.alpha, R1.x",
        groups.join(", ")
    ))
}

/// Whether `name` has the form of a parameter name of some model: a robot
/// parameter, `dl` or `gain` and a sensor number, or a point name and `.x`, `.y`, `.z`.
fn is_parameter_name(name: &str) -> bool {
    // A joint's `a b alpha beta` and the gripper block's `a b c alpha beta
    // gamma`, numbered after the last joint (7 for a 6R arm).
    let robot_numbered = |prefixes: &[&str], most: usize| {
        prefixes.iter().any(|p| {
            name.strip_prefix(p)
                .and_then(|n| n.parse::<usize>().ok())
                .is_some_and(|n| (1..=most).contains(&n))
        })
    };
    let robot = robot_numbered(&["a", "b", "alpha", "beta"], MAX_JOINTS + 1);
    let tool = robot_numbered(&["c", "gamma"], MAX_JOINTS + 1);
    let numbered = |prefix: &str| {
        name.strip_prefix(prefix)
            .and_then(|n| n.parse::<usize>().ok())
            .is_some_and(|n| n >= 1)
    };
    let dl = numbered("dl") || numbered("gain");
    let point = name
        .rsplit_once('.')
        .is_some_and(|(p, c)| !p.is_empty() && ["x", "y", "z"].contains(&c));
    let tracker = ["T.alpha", "T.beta", "T.gamma"].contains(&name);
    robot || tool || dl || point || tracker
}

impl std::str::FromStr for Priority {
    type Err = Error;

    fn from_str(spec: &str) -> Result<Priority> {
        spec.split(',')
            .map(str::trim)
            .filter(|e| !e.is_empty())
            .map(
                |entry| match Group::ALL.iter().find(|g| g.name() == entry) {
                    Some(&g) => Ok(PriorityEntry::Group(g)),
                    None if is_parameter_name(entry) => {
                        Ok(PriorityEntry::Parameter(entry.to_string()))
                    }
                    None => Err(unknown_entry(entry)),
                },
            )
            .collect::<Result<_>>()
            .map(Priority)
    }
}

impl std::fmt::Display for Priority {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, e) in self.0.iter().enumerate() {
            if i > 0 {
                write!(f, ",")?;
            }
            match e {
                PriorityEntry::Group(g) => write!(f, "{}", g.name())?,
                PriorityEntry::Parameter(p) => write!(f, "{p}")?,
            }
        }
        Ok(())
    }
}

impl Serialize for Priority {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Priority {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Priority, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

impl Priority {
    /// The order resolved against `model`: tiers of parameter indices, most
    /// wanted first, the parameters not named in a last tier. Fails on a
    /// parameter name the model does not have.
    pub fn tiers(&self, model: &Model) -> Result<Vec<Vec<usize>>> {
        let mut tiers: Vec<Vec<usize>> = Vec::new();
        let mut seen = vec![false; model.n_params()];
        for entry in &self.0 {
            let members = match entry {
                PriorityEntry::Group(g) => g.members(model),
                PriorityEntry::Parameter(name) => {
                    vec![model.index_of(name).ok_or_else(|| unknown_entry(name))?]
                }
            };
            let tier: Vec<usize> = members.into_iter().filter(|&i| !seen[i]).collect();
            for &i in &tier {
                seen[i] = true;
            }
            if !tier.is_empty() {
                tiers.push(tier);
            }
        }
        let rest: Vec<usize> = (0..model.n_params()).filter(|&i| !seen[i]).collect();
        if !rest.is_empty() {
            tiers.push(rest);
        }
        Ok(tiers)
    }
}

/// One named direction in parameter space that leaves every reading unchanged.
#[derive(Debug, Clone, Serialize)]
pub struct Combination {
    /// Which gauge the direction belongs to, judged by the parameters it moves.
    pub gauge: Gauge,
    /// `(parameter, coefficient)` in SI units; the first term has coefficient 1
    /// and is a parameter the subset leaves out.
    pub terms: Vec<(String, f64)>,
}

/// The physical reading of a null direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Gauge {
    /// Only gripper-frame errors and gripper points: redefining the gripper frame.
    GripperFrame,
    /// Only robot axes and ground points: moving the world frame.
    WorldFrame,
    /// A prismatic joint's travel offset `d_j` and the robot translations
    /// after it that carry it (a constant shift commutes with the travel):
    /// structural, whatever the poses and the rig.
    TravelOffset,
    /// Anything else: a dependency of the rig or pose set, not a gauge.
    Other,
}

impl std::fmt::Display for Combination {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, (name, c)) in self.terms.iter().enumerate() {
            if i == 0 {
                write!(f, "{name}")?;
            } else {
                let sign = if *c < 0.0 { '-' } else { '+' };
                write!(f, " {sign} {:.4}·{name}", c.abs())?;
            }
        }
        Ok(())
    }
}

/// Observability indices of a scaled Jacobian (Sun & Hollerbach's naming).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Observability {
    /// O1 = (σ_1⋯σ_L)^(1/L) / √poses (Borm & Menq).
    pub o1: f64,
    /// O2 = σ_L / σ_1, the inverse condition number (Driels & Pathre).
    pub o2: f64,
    /// O3 = σ_L, the smallest singular value (Nahvi).
    pub o3: f64,
    /// O4 = σ_L² / σ_1, the noise amplification index (Nahvi & Hollerbach).
    pub o4: f64,
    /// O5 = (Σ 1/σ_i)⁻¹ (Sun & Hollerbach).
    pub o5: f64,
    /// σ_1 / σ_L.
    pub condition: f64,
}

impl Observability {
    /// Indices from singular values (any order) over `poses` poses.
    pub fn from_singular_values(sv: &[f64], poses: usize) -> Observability {
        let l = sv.len() as f64;
        let max = sv.iter().cloned().fold(0.0, f64::max);
        let min = sv.iter().cloned().fold(f64::INFINITY, f64::min);
        let log_mean = sv.iter().map(|s| s.ln()).sum::<f64>() / l;
        Observability {
            o1: log_mean.exp() / (poses as f64).sqrt(),
            o2: min / max,
            o3: min,
            o4: min * min / max,
            o5: 1.0 / sv.iter().map(|s| 1.0 / s).sum::<f64>(),
            condition: max / min,
        }
    }
}

/// The result of an identifiability analysis.
#[derive(Debug, Clone, Serialize)]
pub struct Analysis {
    /// Number of poses and of readings (rows).
    pub poses: usize,
    /// Rows of the Jacobian (poses × sensors).
    pub readings: usize,
    /// All parameter names, in vector order.
    pub names: Vec<String>,
    /// Singular values of the column-scaled Jacobian of all parameters, descending.
    pub singular_values: Vec<f64>,
    /// Relative tolerance used: σ_i > `rtol`·σ_1 counts.
    pub rtol: f64,
    /// Numerical rank.
    pub rank: usize,
    /// σ_rank / σ_(rank+1): how clear-cut the rank is (∞ at full rank).
    pub gap: f64,
    /// The null space, one combination per missing rank.
    pub null_space: Vec<Combination>,
    /// Indices of the identifiable subset chosen, in selection order.
    pub selected: Vec<usize>,
    /// Indices left at nominal (they fix the gauge).
    pub fixed: Vec<usize>,
    /// Observability of the selected subset.
    pub observability: Observability,
}

impl Analysis {
    /// Names of the selected parameters.
    pub fn selected_names(&self) -> Vec<&str> {
        self.selected
            .iter()
            .map(|&i| self.names[i].as_str())
            .collect()
    }

    /// Names of the parameters held at nominal.
    pub fn fixed_names(&self) -> Vec<&str> {
        self.fixed.iter().map(|&i| self.names[i].as_str()).collect()
    }
}

/// Scales each column to unit norm; returns the norms (zero columns keep norm 1).
pub fn scale_columns(jac: &mut DMatrix<f64>) -> DVector<f64> {
    let mut norms = DVector::zeros(jac.ncols());
    for (c, mut col) in jac.column_iter_mut().enumerate() {
        let n = col.norm();
        let n = if n > 0.0 { n } else { 1.0 };
        col /= n;
        norms[c] = n;
    }
    norms
}

/// Analyses identifiability at parameters `x` over `poses`.
pub fn analyse(
    model: &Model,
    x: &DVector<f64>,
    poses: &[impl AsRef<[f64]>],
    priority: &Priority,
    rtol: f64,
) -> Result<Analysis> {
    if poses.is_empty() {
        return Err(Error::unidentifiable(
            "identifiability needs at least one pose",
        ));
    }
    if !(rtol > 0.0 && rtol < 1.0) {
        return Err(Error::usage(format!(
            "rank tolerance: expected a number in (0, 1), found {rtol}"
        )));
    }
    let (_, mut jac) = stacked_jacobian(model, x, poses);
    // nalgebra's SVD never ends on a NaN: refuse it instead.
    if let Some(i) = jac.iter().position(|v| !v.is_finite()) {
        return Err(Error::input(format!(
            "the reading Jacobian at pose {} is not finite (parameter `{}`): expected finite joint angles and parameters",
            i % jac.nrows() / model.n_readings() + 1,
            model.names()[i / jac.nrows()]
        )));
    }
    let norms = scale_columns(&mut jac);
    let n = jac.ncols();
    let svd = crate::linalg::svd(jac.clone(), false, true)
        .ok_or_else(|| Error::unidentifiable("the Jacobian's SVD did not converge"))?;
    let v_t = svd
        .v_t
        .ok_or_else(|| Error::unidentifiable("the Jacobian's SVD did not converge"))?;
    let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
    order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    let mut sv: Vec<f64> = order.iter().map(|&i| svd.singular_values[i]).collect();
    sv.resize(n, 0.0);
    // Below ε·max(m, n)·σ_1 a singular value is rounding noise whatever `rtol` asks.
    let floor = f64::EPSILON * jac.nrows().max(n) as f64;
    let threshold = rtol.max(floor) * sv[0];
    let rank = sv.iter().filter(|&&s| s > threshold).count();
    if rank == 0 {
        return Err(Error::unidentifiable(format!(
            "the {} poses identify no parameter at all (numerical rank 0 at tolerance {rtol})",
            poses.len()
        )));
    }
    let gap = if rank < n {
        sv[rank - 1] / sv[rank].max(f64::MIN_POSITIVE)
    } else {
        f64::INFINITY
    };

    let selected = pivoted_selection(&jac, &priority.tiers(model)?, rank, threshold);
    let fixed: Vec<usize> = (0..n).filter(|i| !selected.contains(i)).collect();

    // Null space: right singular vectors beyond the rank (plus any missing rows when m < n).
    let null_basis = null_vectors(&jac, &v_t, &order, rank);
    let null_space = name_null_space(model, &null_basis, &norms, &fixed);

    let sub = jac.select_columns(&selected);
    let sub_sv = crate::linalg::singular_values(sub)
        .ok_or_else(|| Error::unidentifiable("the subset's SVD did not converge"))?;
    let observability = Observability::from_singular_values(sub_sv.as_slice(), poses.len());
    Ok(Analysis {
        poses: poses.len(),
        readings: jac.nrows(),
        names: model.names().to_vec(),
        singular_values: sv,
        rtol,
        rank,
        gap,
        null_space,
        selected,
        fixed,
        observability,
    })
}

/// An orthonormal basis (columns, scaled coordinates) of the numerical null space.
fn null_vectors(
    jac: &DMatrix<f64>,
    v_t: &DMatrix<f64>,
    order: &[usize],
    rank: usize,
) -> DMatrix<f64> {
    let n = jac.ncols();
    // Range of the kept right singular vectors; complete it to R^n by Gram–Schmidt.
    let kept: Vec<DVector<f64>> = order[..rank]
        .iter()
        .map(|&i| v_t.row(i).transpose())
        .collect();
    let mut basis: Vec<DVector<f64>> = Vec::new();
    let mut candidates: Vec<DVector<f64>> = order[rank..]
        .iter()
        .map(|&i| v_t.row(i).transpose())
        .collect();
    candidates.extend((0..n).map(|i| DVector::from_fn(n, |r, _| if r == i { 1.0 } else { 0.0 })));
    for mut c in candidates {
        if basis.len() == n - rank {
            break;
        }
        for _ in 0..2 {
            for b in kept.iter().chain(basis.iter()) {
                let d = b.dot(&c);
                c -= b * d;
            }
        }
        let norm = c.norm();
        if norm > 1e-6 {
            basis.push(c / norm);
        }
    }
    DMatrix::from_columns(&basis)
}

/// Greedy QR with column pivoting inside each priority tier.
///
/// Within a tier the column with the largest component orthogonal to those
/// already chosen enters next; a tier ends when that component falls to the
/// rank threshold (a column with less would make the subset rank-deficient by
/// the same criterion as the SVD). Selection stops at the numerical rank.
fn pivoted_selection(
    jac: &DMatrix<f64>,
    tiers: &[Vec<usize>],
    rank: usize,
    threshold: f64,
) -> Vec<usize> {
    let mut resid = jac.clone();
    let mut selected = Vec::with_capacity(rank);
    for tier in tiers {
        let mut open: Vec<usize> = tier.clone();
        while selected.len() < rank && !open.is_empty() {
            let (pos, best, norm) = open
                .iter()
                .enumerate()
                .map(|(p, &c)| (p, c, resid.column(c).norm()))
                .fold((0, 0, -1.0), |a, b| if b.2 > a.2 { b } else { a });
            if norm <= threshold {
                break;
            }
            open.swap_remove(pos);
            selected.push(best);
            let q = resid.column(best) / norm;
            // Modified Gram–Schmidt twice: the tiny residuals of dependent columns must stay tiny.
            for _ in 0..2 {
                let proj = q.transpose() * &resid;
                resid -= &q * proj;
            }
        }
    }
    selected
}

/// Writes the null space as combinations led by the fixed parameters.
///
/// The basis is brought to reduced row-echelon form with the fixed parameters
/// as pivots, so each combination moves exactly one of them by a unit.
fn name_null_space(
    model: &Model,
    basis: &DMatrix<f64>,
    norms: &DVector<f64>,
    fixed: &[usize],
) -> Vec<Combination> {
    let k = basis.ncols();
    if k == 0 {
        return Vec::new();
    }
    // Rows: null vectors in physical units (δλ = D⁻¹ v).
    let mut a = basis.transpose();
    for c in 0..a.ncols() {
        let s = 1.0 / norms[c];
        a.column_mut(c).scale_mut(s);
    }
    let mut pivots = Vec::new();
    let mut row = 0;
    let candidates: Vec<usize> = fixed.iter().cloned().chain(0..a.ncols()).collect();
    for &col in &candidates {
        if row == k {
            break;
        }
        if pivots.contains(&col) {
            continue;
        }
        let (best, val) =
            (row..k)
                .map(|r| (r, a[(r, col)] * norms[col]))
                .fold((row, 0.0f64), |acc, (r, v)| {
                    if v.abs() > acc.1.abs() { (r, v) } else { acc }
                });
        if val.abs() < 1e-6 {
            continue;
        }
        a.swap_rows(row, best);
        let p = a[(row, col)];
        a.row_mut(row).scale_mut(1.0 / p);
        for r in 0..k {
            if r != row {
                let f = a[(r, col)];
                if f != 0.0 {
                    for c in 0..a.ncols() {
                        let v = a[(row, c)];
                        a[(r, c)] -= f * v;
                    }
                }
            }
        }
        pivots.push(col);
        row += 1;
    }
    let names = model.names();
    (0..row)
        .map(|r| {
            let lead = pivots[r];
            let mut terms = vec![(names[lead].clone(), 1.0)];
            let mut rest: Vec<(usize, f64)> = (0..a.ncols())
                .filter(|&c| c != lead)
                .map(|c| (c, a[(r, c)]))
                .filter(|&(c, v)| (v * norms[c] / norms[lead]).abs() > 1e-7)
                .collect();
            rest.sort_by(|x, y| {
                (y.1 * norms[y.0])
                    .abs()
                    .total_cmp(&(x.1 * norms[x.0]).abs())
            });
            let all_idx: Vec<usize> = std::iter::once(lead)
                .chain(rest.iter().map(|&(c, _)| c))
                .collect();
            terms.extend(rest.into_iter().map(|(c, v)| (names[c].clone(), v)));
            let tool = model.layout.gripper_frame();
            let in_tool = |i: usize| (tool..tool + 6).contains(&i);
            let travel_offset =
                |i: usize| i < tool && i.is_multiple_of(4) && model.layout.is_prismatic(i / 4);
            let gauge = if all_idx.iter().any(|&i| travel_offset(i))
                && all_idx
                    .iter()
                    .all(|&i| model.layout.kind(i) == ParamKind::RobotTranslation)
            {
                Gauge::TravelOffset
            } else if all_idx
                .iter()
                .all(|&i| in_tool(i) || model.layout.kind(i) == ParamKind::Gripper)
            {
                Gauge::GripperFrame
            } else if all_idx.iter().all(|&i| {
                !in_tool(i)
                    && matches!(
                        model.layout.kind(i),
                        ParamKind::Ground
                            | ParamKind::GroundRotation
                            | ParamKind::RobotRotation
                            | ParamKind::RobotTranslation
                    )
            }) {
                Gauge::WorldFrame
            } else {
                Gauge::Other
            };
            Combination { gauge, terms }
        })
        .collect()
}
