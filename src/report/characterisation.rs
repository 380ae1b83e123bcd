//! The characterisation's report: Markdown, plots and the files `wirecal characterise` writes.

use crate::bench::characterise::*;
use crate::error::{Error, Result};
use crate::report::table::Table;
use std::fmt::Write as _;
use std::path::Path;

/// A Markdown summary, in mm.
pub(crate) fn markdown(results: &[SensorResult], title: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Sensor characterisation: {title}\n");
    let _ = writeln!(
        s,
        "Linear slide with a 1 µm optical encoder; errors e = m_ref − m_sensor relative to the first reading; \
         polynomial degree chosen by backward nested F-tests.\n"
    );
    let mut t = Table::new([
        "sensor",
        "payouts [mm]",
        "degree",
        "p-values (top term, highest degree first)",
        "residual RMS [mm]",
        "hysteresis mean [mm]",
        "hysteresis worst [mm]",
        "largest |e| [mm]",
    ]);
    for r in results {
        let ps: Vec<String> = r
            .tests
            .iter()
            .map(|t| format!("d{}: {:.2e}", t.degree, t.p_value))
            .collect();
        let worst = r
            .points
            .iter()
            .fold(0.0, |a: f64, p| a.max(p.error_m.abs()));
        t.row([
            r.sensor.to_string(),
            format!("{:.1}–{:.1}", r.range_m[0] * 1e3, r.range_m[1] * 1e3),
            r.degree.to_string(),
            ps.join(", "),
            format!("{:.4}", r.residual_rms_m * 1e3),
            format!("{:+.4}", r.hysteresis_mean_m * 1e3),
            format!("{:.4}", r.hysteresis_worst_m * 1e3),
            format!("{:.4}", worst * 1e3),
        ]);
    }
    let _ = write!(s, "{t}");
    s
}

/// The errors of one sensor against payout, up and down passes, with the fit (mm).
pub(crate) fn plot(r: &SensorResult) -> String {
    let pts = |up: bool| -> Vec<(f64, f64)> {
        r.points
            .iter()
            .filter(|p| p.up == up)
            .map(|p| (p.payout_m * 1e3, p.error_m * 1e3))
            .collect()
    };
    let curve: Vec<(f64, f64)> = (0..=100)
        .map(|i| {
            let p = r.range_m[0] + (r.range_m[1] - r.range_m[0]) * f64::from(i) / 100.0;
            (p * 1e3, r.fit.eval(p) * 1e3)
        })
        .collect();
    crate::report::plot::xy(
        &format!("Sensor {}: e = m_ref − m_sensor", r.sensor),
        "payout [mm]",
        "error [mm]",
        &[("up passes", pts(true)), ("down passes", pts(false))],
        &[(&format!("degree-{} fit", r.degree), curve)],
    )
}

/// Writes `characterisation.json`, `characterisation.md`, `compensation.toml`
/// and one `characterisation-NAME.svg` per sensor into `dir`.
pub(crate) fn write(dir: &Path, results: &[SensorResult], title: &str) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let json = serde_json::to_string_pretty(&serde_json::json!({
        "schema": "wirecal.characterisation/1",
        "title": title,
        "sensors": results,
    }))
    .map_err(|e| Error::output("JSON encoding failed", e))?;
    let files = [
        ("characterisation.json", json + "\n"),
        ("characterisation.md", markdown(results, title)),
    ];
    for (name, text) in files {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| Error::io(&p, e))?;
    }
    compensation(results, title).write(&dir.join("compensation.toml"))?;
    for r in results {
        let p = dir.join(format!("characterisation-{}.svg", r.sensor));
        std::fs::write(&p, plot(r)).map_err(|e| Error::io(&p, e))?;
    }
    Ok(())
}
