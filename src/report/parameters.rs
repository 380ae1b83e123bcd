//! The report's parameter section: every parameter of each calibration set,
//! estimated or held, with its prior, its predicted σ and each estimator's
//! estimate and σ (what `parameters.csv` holds for the exported model).

use crate::identify::calibrate::Split;
use crate::identify::identifiability::Gauge;
use crate::identify::selection::{NoiseSource, Status};
use crate::model::ParamKind;
use crate::report::table::Table;
use std::fmt::Write as _;

/// The display unit of a kind and its factor from SI.
fn unit(kind: ParamKind) -> (f64, &'static str) {
    match kind {
        ParamKind::Gain | ParamKind::JointScale => (1e6, "ppm"),
        ParamKind::Compliance => (1e6, "µrad/(N·m)"),
        ParamKind::LinearCompliance => (1e6, "µm/N"),
        k if k.is_angle() => (1e3, "mrad"),
        _ => (1e3, "mm"),
    }
}

/// At most `n` terms of a null direction, then an ellipsis.
fn shortened(direction: &str, n: usize) -> String {
    // Each term after the first starts at a " + " or " - ".
    let mut cuts: Vec<usize> = direction
        .match_indices(" + ")
        .chain(direction.match_indices(" - "))
        .map(|(i, _)| i)
        .collect();
    cuts.sort_unstable();
    match cuts.get(n.saturating_sub(1)) {
        Some(&i) if n > 0 => format!("{} …", &direction[..i]),
        _ => direction.to_string(),
    }
}

/// What a status says in a table.
fn status_text(status: Status, gauge: Option<Gauge>) -> String {
    match (status, gauge) {
        (Status::Identified, _) => "identified".into(),
        (Status::HeldWeak, _) => "held (weak: σ predicted > prior)".into(),
        (Status::HeldGauge, Some(Gauge::WorldFrame)) => "held (gauge: world frame)".into(),
        (Status::HeldGauge, Some(Gauge::GripperFrame)) => "held (gauge: gripper frame)".into(),
        (Status::HeldGauge, Some(Gauge::TravelOffset)) => {
            "held (a travel offset: the next joints carry it)".into()
        }
        (Status::HeldGauge, _) => "held (not seen by the readings)".into(),
    }
}

/// The section's Markdown, `kinds` the kind of each parameter in vector order.
pub(crate) fn markdown(splits: &[Split], kinds: &[ParamKind]) -> String {
    let mut s = String::from(
        "\n## Parameters (per calibration set)\n\n\
         Every parameter, in units of mm, mrad (ppm for gains, µrad/(N·m) for compliances), as \
         change from nominal. *Prior*: what is known of it before the readings. *σ predicted*: \
         what the readings would give it, the reading σ times √[(JᵀJ)⁻¹]. A parameter is \
         *held* at nominal where the readings cannot see it (a gauge: the null direction it \
         leads is given) or would determine it worse than its prior (*weak*); every estimator \
         estimates the same rest.\n",
    );
    for sp in splits {
        let sel = &sp.selection;
        let names = &sp.identifiability.names;
        let weak: Vec<&str> = sel.weak.iter().map(|&i| names[i].as_str()).collect();
        let _ = writeln!(
            s,
            "\n### {} calibration poses\n\nReading σ {:.4} mm ({}); {} estimated, {} held by the gauge, {} held as weak{}.\n",
            sp.calibration_poses,
            sel.noise_sigma * 1e3,
            match sel.noise_source {
                NoiseSource::Given => "given: identification.noise_mm",
                NoiseSource::Pilot => "the residual σ of a pilot Newton–Raphson fit",
            },
            sel.selected.len(),
            sp.identifiability.fixed.len(),
            weak.len(),
            if weak.is_empty() {
                String::new()
            } else {
                format!(" ({})", weak.join(" "))
            }
        );
        let mut header = vec![
            "Parameter".to_string(),
            "Unit".into(),
            "Status".into(),
            "Prior".into(),
            "σ predicted".into(),
        ];
        header.extend(sp.runs.iter().map(|r| format!("{} ± σ", r.method.label())));
        header.push("Null direction (held)".into());
        let mut t = Table::new(header);
        for (i, name) in names.iter().enumerate() {
            let c = &sel.parameters[i];
            let (f, u) = unit(kinds[i]);
            let mut row = vec![
                name.clone(),
                u.to_string(),
                status_text(c.status, c.held_by.as_ref().map(|h| h.gauge)),
                format!("{:.4}", c.prior * f),
                c.predicted_sigma
                    .map_or("-".into(), |v| format!("{:.4}", v * f)),
            ];
            for r in &sp.runs {
                let p = &r.parameters[i];
                let d = (p.estimate - p.nominal) * f;
                row.push(match p.sigma {
                    Some(sg) => format!("{d:+.4} ± {:.4}", sg * f),
                    None => format!("{d:+.4}"),
                });
            }
            row.push(
                c.held_by
                    .as_ref()
                    .map_or(String::new(), |h| shortened(&h.direction, 4)),
            );
            t.row(row);
        }
        let _ = write!(s, "{t}");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::shortened;

    #[test]
    fn a_null_direction_is_shortened_to_its_first_terms() {
        let d = "a1 - 1.0000·B1.x + 0.5000·B2.y - 0.2500·B3.z + 0.1000·G1.x";
        assert_eq!(
            shortened(d, 4),
            "a1 - 1.0000·B1.x + 0.5000·B2.y - 0.2500·B3.z …"
        );
        assert_eq!(shortened(d, 9), d);
        assert_eq!(shortened("a7", 4), "a7");
    }
}
