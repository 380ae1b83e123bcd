//! The target test's section of `report.md`: the true tool pose error at
//! target poses before and after correction, beside the robot's ISO 9283 RP.

use crate::bench::iso9283::Iso9283;
use crate::bench::targets::{Stats, TargetTest};
use crate::report::table::Table;
use std::fmt::Write as _;

/// The Markdown section (`iso`: the same robot's ISO 9283 test, if run).
pub(crate) fn markdown(t: &TargetTest, iso: Option<&Iso9283>) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "## Target poses on the bench: each robot commanded to reach them\n\n\
         The true robot sent to {} target poses drawn in the rig's workspace (not the \
         calibration poses). A target is where the registered nominal robot puts the tool at \
         the target's joint angles, what a program taught or planned on the nominal robot asks \
         for. Each robot registered on the same touch-ups (the section above) commands it in \
         turn: the nominal robot at those angles; the calibrated one ({} model of the {}-pose \
         split) at the angles `wirecal correct` gives on it, within its bound ({}° on any \
         joint, {} mm at the tool; {} refused); the floor at the angles the registered true \
         geometry gives. The true tool pose is read against the target. {} of {} targets \
         measured all three ways; the figures are over those.{}\n",
        t.count,
        t.method.label(),
        t.calibration_poses,
        t.bound.joint.to_degrees(),
        t.bound.tool * 1e3,
        t.refused,
        t.corrected,
        t.count,
        t.largest.map_or(String::new(), |l| format!(
            " The largest correction turned a joint by {:.3}° and moved the tool by {:.3} mm.",
            l.joint.to_degrees(),
            l.tool * 1e3
        ))
    );
    let mut table = Table::new([
        "",
        "mean [mm]",
        "RMS [mm]",
        "max [mm]",
        "mean [mrad]",
        "RMS [mrad]",
        "max [mrad]",
    ]);
    let cells = |p: &Stats| [p.mean, p.rms, p.max].map(|v| format!("{:.4}", v * 1e3));
    for (label, e) in [
        ("nominal, at the target's angles", &t.before),
        ("calibrated, corrected", &t.after),
        ("floor: the true geometry's angles", &t.floor),
    ] {
        let [a, b, c] = cells(&e.position);
        let [d, f, g] = cells(&e.rotation);
        table.row([label.to_string(), a, b, c, d, f, g]);
    }
    let _ = write!(s, "{table}");
    let _ = writeln!(
        s,
        "\nRMS position error corrected/nominal: {:.3}.",
        t.after.position.rms / t.before.position.rms
    );
    match iso {
        Some(iso) => {
            let w = &iso.worst;
            let _ = writeln!(
                s,
                "The same robot's ISO 9283 repeatability (worst of 5 poses, {} cycles): RP {:.3} mm, \
                 RP_rot ±{:.3} mrad; corrected RMS position error/RP {:.2}.",
                iso.cycles,
                w.rp_position * 1e3,
                w.rp_orientation * 1e3,
                t.after.position.rms / w.rp_position
            );
        }
        None => {
            let _ = writeln!(
                s,
                "The ISO 9283 RP of the same robot was not measured in this run \
                 (`outputs.iso9283 = true`, or `wirecal iso9283`)."
            );
        }
    }
    let missing: Vec<_> = t
        .targets
        .iter()
        .enumerate()
        .filter_map(|(i, r)| r.reason.as_ref().map(|why| (i, why)))
        .collect();
    if !missing.is_empty() {
        let _ = writeln!(s, "\nTargets not measured both ways ({}):\n", missing.len());
        for (i, why) in missing {
            let _ = writeln!(s, "- target {i}: {why}");
        }
    }
    s
}
