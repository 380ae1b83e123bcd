//! The report's joint-compliance section: what a run that estimated joint
//! compliances (`identification.joint_compliance`) found.

use crate::identify::calibrate::Split;
use crate::report::table::Table;
use std::fmt::Write as _;

/// The section's Markdown, empty when no run estimated compliances.
pub(crate) fn markdown(splits: &[Split]) -> String {
    let runs: Vec<_> = splits
        .iter()
        .flat_map(|sp| sp.runs.iter().map(move |r| (sp.calibration_poses, r)))
        .filter(|(_, r)| !r.joint_compliance.is_empty())
        .collect();
    if runs.is_empty() {
        return String::new();
    }
    let mut s = String::from(
        "\n## Joint compliance (identified, ±1σ)\n\n\
         Each joint deflects by `c·τ` under the known loads (gravity on the asset's links, \
         the reels' tension along the wires); joints not listed were not identifiable on \
         these poses. The stiffness `1/c` is given where `c` exceeds twice its σ.\n\n",
    );
    // A prismatic joint's are m/N and N/m: the headers say so when there is one.
    let linear = runs
        .iter()
        .flat_map(|(_, r)| &r.joint_compliance)
        .any(|c| c.kind == crate::model::JointKind::Prismatic);
    let (c_head, k_head) = if linear {
        (
            "c [µrad/(N·m); µm/N prismatic]",
            "Stiffness [N·m/rad; N/m prismatic]",
        )
    } else {
        ("c [µrad/(N·m)]", "Stiffness [N·m/rad]")
    };
    let mut t = Table::new(["Cal. set", "Alg.", "Joint", c_head, k_head]);
    for (poses, r) in runs {
        for c in &r.joint_compliance {
            let stiffness = match (c.stiffness, c.stiffness_sigma) {
                (Some(k), Some(sk)) => format!("{k:.4e} ± {sk:.1e}"),
                _ => "-".to_string(),
            };
            t.row([
                poses.to_string(),
                r.method.label().to_string(),
                c.joint.to_string(),
                format!(
                    "{:.4} ± {:.4}",
                    c.compliance * 1e6,
                    c.compliance_sigma * 1e6
                ),
                stiffness,
            ]);
        }
    }
    let _ = write!(s, "{t}");
    s
}
