//! The calibrated and nominal robots as modified DH tables
//! ([`crate::model::dh`]): `calibrated-dh.csv`, `nominal-dh.csv` and a
//! section of report.md.

use crate::model::dh::{self, Table};
use crate::model::frame::{Frame, rpy_of};
use crate::model::robot::Robot;
use crate::report::table;
use std::f64::consts::TAU;
use std::fmt::Write as _;

/// The calibrated robot's file.
pub(crate) const CALIBRATED: &str = "calibrated-dh.csv";
/// The nominal robot's file.
pub(crate) const NOMINAL: &str = "nominal-dh.csv";

/// The nominal and the calibrated robot as DH tables, with the same rows
/// taking Hayati's `β` (those whose axes are parallel on the nominal robot).
#[derive(Debug, Clone)]
pub struct Tables {
    /// The nominal robot's table.
    pub nominal: Table,
    /// The calibrated robot's table.
    pub calibrated: Table,
    /// Joint names, base to wrist.
    pub joints: Vec<String>,
    /// The calibrated robot's name.
    pub name: String,
}

impl Tables {
    /// The tables of `nominal` and `calibrated` (the same chain, identified frames).
    pub fn new(nominal: &Robot, calibrated: &Robot) -> Tables {
        let parallel = dh::parallel_pairs(nominal);
        let nominal_table = dh::table(nominal, &parallel);
        let mut calibrated_table = dh::table(calibrated, &parallel);
        // Each angle on the nominal's turn: a nominal 180° stays near 180°, not −180°.
        let near = |c: &mut f64, n: f64| *c += TAU * ((n - *c) / TAU).round();
        for (c, n) in calibrated_table.rows.iter_mut().zip(&nominal_table.rows) {
            near(&mut c.alpha, n.alpha);
            near(&mut c.theta, n.theta);
        }
        Tables {
            nominal: nominal_table,
            calibrated: calibrated_table,
            joints: nominal.joints.iter().map(|j| j.name.clone()).collect(),
            name: calibrated.name.clone(),
        }
    }

    /// The two CSV files, by name.
    pub fn files(&self, nominal_name: &str) -> [(&'static str, String); 2] {
        [
            (CALIBRATED, csv(&self.calibrated, &self.joints, &self.name)),
            (NOMINAL, csv(&self.nominal, &self.joints, nominal_name)),
        ]
    }
}

/// Fixed decimals (10 in m: 0.1 nm, 12 in rad), no `-0`.
fn fixed(x: f64, decimals: usize) -> String {
    let s = format!("{x:.decimals$}");
    if s.trim_start_matches('-')
        .trim_matches(['0', '.'])
        .is_empty()
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

fn frame_cells(f: &Frame) -> String {
    let r = rpy_of(&f.r);
    format!(
        "{},{},{},{},{},{}",
        fixed(f.p.x, 10),
        fixed(f.p.y, 10),
        fixed(f.p.z, 10),
        fixed(r[0], 12),
        fixed(r[1], 12),
        fixed(r[2], 12)
    )
}

/// One table as CSV: a comment naming the convention, then
/// `row,alpha_rad,a_m,beta_rad,theta_rad,d_m,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad`:
/// the `base` row (frame 0 in the world) and the `tool` row (the gripper
/// frame in the last DH frame) fill the frame columns, each joint's row the DH ones.
pub(crate) fn csv(t: &Table, joints: &[String], name: &str) -> String {
    let mut s = format!(
        "# {name} as modified DH (Craig): joint row j is Rx(alpha)·Tx(a)·Ry(beta)·Rz(theta + q_j)·Tz(d), \
         frame j-1 to frame j, z_j the joint's axis; beta (Hayati) is zero except where axes j-1 and j are \
         parallel, where d_(j-1) is 0 instead. base: frame 0 in the world, tool: the gripper frame in \
         frame {n}, each x y z then roll pitch yaw (R = Rz(yaw)·Ry(pitch)·Rx(roll)).\n\
         row,alpha_rad,a_m,beta_rad,theta_rad,d_m,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad\n",
        n = t.rows.len()
    );
    let _ = writeln!(s, "base,,,,,,{}", frame_cells(&t.base));
    for (row, joint) in t.rows.iter().zip(joints) {
        let _ = writeln!(
            s,
            "{joint},{},{},{},{},{},,,,,,",
            fixed(row.alpha, 12),
            fixed(row.a, 10),
            fixed(row.beta, 12),
            fixed(row.theta, 12),
            fixed(row.d, 10)
        );
    }
    let _ = writeln!(s, "tool,,,,,,{}", frame_cells(&t.tool));
    s
}

/// The report.md section: each value calibrated / nominal, in mm and degrees.
pub(crate) fn markdown(t: &Tables) -> String {
    let mm = |c: f64, n: f64| format!("{} / {}", fixed(c * 1e3, 4), fixed(n * 1e3, 4));
    let deg = |c: f64, n: f64| {
        format!(
            "{} / {}",
            fixed(c.to_degrees(), 4),
            fixed(n.to_degrees(), 4)
        )
    };
    let parallel: Vec<String> = t
        .calibrated
        .rows
        .iter()
        .zip(&t.joints)
        .enumerate()
        .filter(|(_, (r, _))| r.parallel)
        .map(|(j, (_, name))| format!("{}–{name}", t.joints[j - 1]))
        .collect();
    let mut s = format!(
        "\n## The calibrated robot as a modified DH table\n\n\
         Craig's modified Denavit–Hartenberg convention, calibrated / nominal ({CALIBRATED}, {NOMINAL}, \
         in m and rad): joint row j is Rx(α)·Tx(a)·Ry(β)·Rz(θ + q_j)·Tz(d) from frame j−1 to \
         frame j, whose z is the joint's axis. {}Frame 0 is frame 1 at q = 0; the base places it \
         in the world, the tool is the gripper frame in frame {}.\n\n",
        if parallel.is_empty() {
            "No consecutive axes are parallel: β is zero throughout (plain modified DH). "
                .to_string()
        } else {
            format!(
                "Where consecutive axes are parallel ({}) DH's common normal is not unique and a \
                 calibrated axis a milliradian off parallel would put it metres away: that row \
                 takes Hayati's β (the paper's) and the previous row's d is 0 instead. ",
                parallel.join(", ")
            )
        },
        t.calibrated.rows.len()
    );
    let mut tab = table::Table::new(["Joint", "α [°]", "a [mm]", "β [°]", "θ [°]", "d [mm]"]);
    for ((c, n), name) in t.calibrated.rows.iter().zip(&t.nominal.rows).zip(&t.joints) {
        tab.row([
            name.clone(),
            deg(c.alpha, n.alpha),
            mm(c.a, n.a),
            if c.parallel {
                deg(c.beta, n.beta)
            } else {
                "-".into()
            },
            deg(c.theta, n.theta),
            mm(c.d, n.d),
        ]);
    }
    let _ = write!(s, "{tab}");
    let mut frames = table::Table::new(["Frame", "x y z [mm]", "roll pitch yaw [°]"]);
    for (what, c, n) in [
        ("base", &t.calibrated.base, &t.nominal.base),
        ("tool", &t.calibrated.tool, &t.nominal.tool),
    ] {
        let (rc, rn) = (rpy_of(&c.r), rpy_of(&n.r));
        frames.row([
            what.to_string(),
            (0..3)
                .map(|i| mm(c.p[i], n.p[i]))
                .collect::<Vec<_>>()
                .join(", "),
            (0..3)
                .map(|i| deg(rc[i], rn[i]))
                .collect::<Vec<_>>()
                .join(", "),
        ]);
    }
    let _ = write!(s, "\n{frames}");
    s
}
