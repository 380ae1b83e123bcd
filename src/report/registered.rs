//! The section of `report.md` on the robot as a user gets it, and the line
//! the terminal shows of it.

use crate::bench::registered::{RegisteredFigure, SetErrors};
use crate::report::table::Table;
use crate::report::terminal::method;
use std::fmt::Write as _;

/// `share` of the excess over the floor as a percentage, or a dash.
fn percent(share: Option<f64>) -> String {
    share.map_or("—".into(), |g| format!("{:.0} %", g * 1e2))
}

/// What the touch-ups were, in a sentence.
fn procedure(f: &RegisteredFigure) -> String {
    let t = &f.touch;
    let misses: Vec<f64> = f.touches.misses().collect();
    let rms = (misses.iter().map(|m| m * m).sum::<f64>() / misses.len().max(1) as f64).sqrt();
    let largest = misses.iter().copied().fold(0.0, f64::max);
    let visits: usize = f
        .touches
        .tcp
        .iter()
        .chain(&f.touches.base)
        .chain(f.touches.orientation.iter().flat_map(|o| [&o.x, &o.z]))
        .map(|t| t.visits)
        .sum();
    let orientation = match &f.touches.orientation {
        Some(o) => format!(
            "its tool orientation taught by the 6-point method (the same point touched twice more, by the points {:.0} mm along the tool's x and z axes)",
            o.lever * 1e3
        ),
        // Points measured on the gripper turn with the tool frame: the
        // readings barely see its rotation, which the model holds at its prior.
        None => {
            "its tool orientation as the model has it (`registration.orientation_mm` teaches it)"
                .into()
        }
    };
    format!(
        "its base registered on {} touched-up points of known position and its tool centre \
         point taught by the 4-point method ({} touches of one point, the tool turned ±{:.0}° \
         about its x and y axes), {orientation}{}. The touch-ups \
         were made on the bench: the true robot jogged{} until its tool centre point touched \
         each point, {visits} visits in all; the true tool centre point missed the points by \
         {:.4} mm RMS, {:.4} mm at most (what the robot's repeatability{} leaves a jog)",
        t.points,
        f.touches.tcp.len(),
        t.tcp_angle.to_degrees(),
        if t.pointing > 0.0 {
            format!(
                ", a pointing error of σ {:.3} mm per axis",
                t.pointing * 1e3
            )
        } else {
            String::new()
        },
        if t.approach.is_some() {
            ", every visit approached one-sided,"
        } else {
            ""
        },
        rms * 1e3,
        largest * 1e3,
        if t.pointing > 0.0 {
            " and the pointing error"
        } else {
            ""
        }
    )
}

/// The Markdown section.
pub(crate) fn markdown(f: &RegisteredFigure) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "## The robot as a user gets it (registered on the cell)\n\n\
         The exported robot ({} model of the {}-pose split) loaded as it is, {}. Then \
         commanded at its joint encoder angles, its tool pose held against the bench's true \
         one. Beside it the nominal robot registered on the same touch-ups, and the floor: \
         the true robot's own geometry registered the same way, which keeps what lost motion, \
         repeatability and compliance do to the tool (no geometric model removes them). \
         *Removed*: the share of the nominal robot's RMS position error above the floor that \
         the calibration takes away (100 %: down to the floor; negative: worse than nominal).\n",
        method(f.method),
        f.calibration_poses,
        procedure(f)
    );
    let mut t = Table::new([
        "poses",
        "n",
        "nominal [mm]",
        "calibrated [mm]",
        "floor [mm]",
        "removed",
        "nominal [mrad]",
        "calibrated [mrad]",
        "floor [mrad]",
    ]);
    let mut row = |label: &str, e: &SetErrors| {
        let p = e.errors.map(|s| format!("{:.4}", s.position.rms * 1e3));
        let r = e.errors.map(|s| format!("{:.3}", s.rotation.rms * 1e3));
        t.row([
            label.to_string(),
            e.poses.to_string(),
            p.nominal,
            p.calibrated,
            p.floor,
            percent(e.gain()),
            r.nominal,
            r.calibrated,
            r.floor,
        ]);
    };
    row("calibration", &f.calibration);
    if let Some(c) = &f.control {
        row("control", c);
    }
    if let Some(c) = &f.targets {
        row("targets, each model commanded to reach them", c);
    }
    row(
        "all measured, at the true joint angles (the geometry alone)",
        &f.true_angles,
    );
    let _ = write!(s, "{t}");
    let reg = &f.registrations;
    let _ = writeln!(
        s,
        "\nThe last row registers and judges each model at the bench's settled joint angles \
         instead of the encoders' (a bench-only diagnostic: what the geometry alone is worth; the \
         floor's is the touch-ups' own scatter). Registration residuals (RMS): the 4-point \
         method's {:.4} / {:.4} / {:.4} mm, the base fit's {:.4} / {:.4} / {:.4} mm \
         (nominal / calibrated / floor).",
        reg.nominal.tcp_residual * 1e3,
        reg.calibrated.tcp_residual * 1e3,
        reg.floor.tcp_residual * 1e3,
        reg.nominal.base_residual * 1e3,
        reg.calibrated.base_residual * 1e3,
        reg.floor.base_residual * 1e3
    );
    if let (Some(n), Some(c), Some(fl)) = (
        reg.nominal.orientation_residual,
        reg.calibrated.orientation_residual,
        reg.floor.orientation_residual,
    ) {
        let _ = writeln!(
            s,
            "The 6-point method's taught x and z axes are {:.2} / {:.2} / {:.2} mrad off a right angle (nominal / calibrated / floor).",
            n * 1e3,
            c * 1e3,
            fl * 1e3
        );
    }
    s
}

/// The terminal's lines: what the calibration buys a user against the
/// nominal robot and against the floor, on the [`RegisteredFigure::headline`] set.
pub(crate) fn answer(f: &RegisteredFigure) -> String {
    let (set, e) = f.headline();
    let p = e.errors.map(|s| s.position.rms * 1e3);
    let r = e.errors.map(|s| s.rotation.rms * 1e3);
    let bought = p.nominal - p.calibrated;
    let against_nominal = if bought >= 0.0 {
        format!(
            "The calibration buys {bought:.3} mm ({:.0} %) against the nominal robot",
            1e2 * bought / p.nominal
        )
    } else {
        format!(
            "The calibrated robot is {:.3} mm ({:.0} %) worse than the nominal one",
            -bought,
            -1e2 * bought / p.nominal
        )
    };
    let excess = p.nominal - p.floor;
    let against_floor = match e.gain() {
        Some(g) if g > 1.0 => format!(
            "it goes {:.3} mm below the floor the nominal robot is {excess:.3} mm above (within the registration's own scatter)",
            p.floor - p.calibrated
        ),
        Some(g) => format!(
            "of the {excess:.3} mm the nominal robot is above the floor it removes {:.0} %",
            g * 1e2
        ),
        None => format!(
            "the nominal robot is at the floor already ({:.3} mm below it, within the registration's own scatter): the joints' lost motion, repeatability and compliance, not the geometry, decide what the robot reaches",
            -excess
        ),
    };
    format!(
        "As a user gets it (the exported {} model of the {}-pose split, its base registered on {} touched-up points, its TCP by the 4-point method{}), \
         tool error on the {} {set}: nominal {:.3} mm / {:.2} mrad, calibrated {:.3} mm / {:.2} mrad, \
         floor {:.3} mm / {:.2} mrad (the true geometry registered the same way: what lost motion, repeatability and compliance leave).\n\
         {against_nominal}; {against_floor}.",
        method(f.method),
        f.calibration_poses,
        f.touch.points,
        if f.touches.orientation.is_some() {
            " and its orientation by the 6-point method"
        } else {
            ""
        },
        e.poses,
        p.nominal,
        r.nominal,
        p.calibrated,
        r.calibrated,
        p.floor,
        r.floor
    )
}
