//! The `run` command's Rerun recording, written on its own thread while the
//! bench runs ([`wirecal::viz::BenchRecorder`]) and closed after the report.

use crate::run::Viz;
use std::path::{Path, PathBuf};
use wirecal::error::Result;
use wirecal::model::Model;
use wirecal::report::Report;
use wirecal::study::pipeline::Observed;
use wirecal::study::scenario::Scenario;

/// Where a run's recording goes, and the recording once it has started.
pub struct Live {
    target: Option<Target>,
    #[cfg(feature = "viz")]
    recorder: Option<wirecal::viz::BenchRecorder>,
    /// Why the recording could not start, reported after the run.
    failed: Option<wirecal::Error>,
}

// Without `viz` only the name is used, in the warning that nothing was written.
#[cfg_attr(not(feature = "viz"), allow(dead_code))]
struct Target {
    path: PathBuf,
    /// Where it will be once the staged folder is in place.
    named: PathBuf,
    id: String,
    spawn: bool,
}

impl Live {
    /// What a single run of `scenario` on `model` records into `out`
    /// (shown as `shown`): `bench.rrd` when the scenario asks for it, or
    /// `viz.rrd`; none for a laser-tracker rig (with a warning).
    pub fn plan(scenario: &Scenario, model: &Model, viz: &Viz, out: &Path, shown: &Path) -> Live {
        let wanted = scenario.outputs.rrd || viz.rrd.is_some();
        let target = if wanted && model.rig.tracker.is_some() {
            // The recording draws wires and per-sensor scalars; a tracker's points are not drawn yet.
            eprintln!(
                "wirecal: warning: the Rerun recording does not draw a laser-tracker rig yet: none written"
            );
            None
        } else if wanted {
            let path = viz.rrd.clone().unwrap_or_else(|| out.join("bench.rrd"));
            let named = path
                .strip_prefix(out)
                .map_or_else(|_| path.clone(), |rel| shown.join(rel));
            Some(Target {
                path,
                named,
                id: format!("wirecal-{}-seed{}", scenario.name, scenario.seed),
                spawn: viz.spawn,
            })
        } else {
            None
        };
        Live {
            target,
            #[cfg(feature = "viz")]
            recorder: None,
            failed: None,
        }
    }

    /// Hands the recording what the bench does as it happens.
    #[cfg(feature = "viz")]
    pub fn observe(&mut self, o: Observed<'_>) {
        match (o, &self.recorder) {
            (Observed::Start(model, truth), None) => {
                let Some(t) = &self.target else { return };
                let options = wirecal::viz::RecordingOptions {
                    recording_id: t.id.clone(),
                    spawn: t.spawn,
                    ..Default::default()
                };
                match wirecal::viz::BenchRecorder::start(&t.path, model, &truth.params, &options) {
                    Ok(r) => self.recorder = Some(r),
                    Err(e) => self.failed = Some(e.relabel("spawn", "--spawn")),
                }
            }
            (Observed::Sample(s), Some(r)) => r.sample(s),
            (Observed::Visit(v), Some(r)) => r.visit(v),
            _ => {}
        }
    }

    /// Without the `viz` feature there is no Rerun SDK to write with.
    #[cfg(not(feature = "viz"))]
    pub fn observe(&mut self, _: Observed<'_>) {}

    /// Hands the recording the run's estimate, the N-R one on all measured
    /// poses, as soon as the report has it.
    #[cfg(feature = "viz")]
    pub fn identified(&mut self, sim: &wirecal::bench::Simulation, report: &Report) {
        let estimate = report
            .splits
            .last()
            .and_then(|sp| {
                sp.runs
                    .iter()
                    .find(|r| r.method == wirecal::identify::Estimator::NewtonRaphson)
            })
            .map(|r| &r.estimate);
        if let Some(r) = &mut self.recorder {
            r.identified(sim, estimate);
        }
    }

    #[cfg(not(feature = "viz"))]
    pub fn identified(&mut self, _: &wirecal::bench::Simulation, _: &Report) {}

    /// Waits for the recording to be written; the name it was written under, if any.
    pub fn finish(self) -> Result<Option<PathBuf>> {
        if let Some(e) = self.failed {
            return Err(e);
        }
        let Some(t) = self.target else {
            return Ok(None);
        };
        #[cfg(feature = "viz")]
        {
            let r = self.recorder.ok_or_else(|| {
                wirecal::Error::new(
                    wirecal::ErrorKind::Usage,
                    "the Rerun recording was planned but never started",
                )
            })?;
            r.finish().map_err(|e| e.relabel("spawn", "--spawn"))?;
            eprintln!("wirecal: wrote {}", t.named.display());
            Ok(Some(t.named))
        }
        #[cfg(not(feature = "viz"))]
        {
            eprintln!(
                "wirecal: warning: built without the `viz` feature: {} not written",
                t.named.display()
            );
            Ok(None)
        }
    }
}
