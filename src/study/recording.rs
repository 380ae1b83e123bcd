//! A single run's Rerun recording, written on its own thread while the
//! bench runs (`viz::BenchRecorder`) and closed after the report.

use crate::error::Result;
use crate::model::Model;
use crate::report::Report;
use crate::study::pipeline::Observed;
use crate::study::run_folder::Viz;
use crate::study::scenario::Scenario;
use crate::study::show::Show;
use std::path::{Path, PathBuf};

/// Where a run's recording goes, and the recording once it has started.
pub(crate) struct Live {
    target: Option<Target>,
    #[cfg(feature = "viz")]
    recorder: Option<crate::viz::BenchRecorder>,
    /// Why the recording could not start, reported after the run.
    failed: Option<crate::Error>,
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
    pub(crate) fn plan(
        scenario: &Scenario,
        model: &Model,
        viz: &Viz,
        out: &Path,
        shown: &Path,
        show: &dyn Show,
    ) -> Live {
        let wanted = scenario.outputs.rrd || viz.rrd.is_some();
        let target = if wanted && model.rig.tracker.is_some() {
            // The recording draws wires and per-sensor scalars; a tracker's points are not drawn yet.
            show.note(
                "warning: the Rerun recording does not draw a laser-tracker rig yet: none written",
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
    pub(crate) fn observe(&mut self, o: Observed<'_>) {
        match (o, &self.recorder) {
            (Observed::Start(model, truth), None) => {
                let Some(t) = &self.target else { return };
                let options = crate::viz::RecordingOptions {
                    recording_id: t.id.clone(),
                    spawn: t.spawn,
                    ..Default::default()
                };
                match crate::viz::BenchRecorder::start(&t.path, model, &truth.params, &options) {
                    Ok(r) => self.recorder = Some(r),
                    Err(e) => self.failed = Some(e),
                }
            }
            (Observed::Sample(s), Some(r)) => r.sample(s),
            (Observed::Visit(v), Some(r)) => r.visit(v),
            _ => {}
        }
    }

    /// Without the `viz` feature there is no Rerun SDK to write with.
    #[cfg(not(feature = "viz"))]
    pub(crate) fn observe(&mut self, _: Observed<'_>) {}

    /// Hands the recording the run's estimate, the N-R one on all measured
    /// poses, as soon as the report has it.
    #[cfg(feature = "viz")]
    pub(crate) fn identified(&mut self, sim: &crate::bench::Simulation, report: &Report) {
        let estimate = report
            .splits
            .last()
            .and_then(|sp| {
                sp.runs
                    .iter()
                    .find(|r| r.method == crate::identify::Estimator::NewtonRaphson)
            })
            .map(|r| &r.estimate);
        if let Some(r) = &mut self.recorder {
            r.identified(sim, estimate);
        }
    }

    #[cfg(not(feature = "viz"))]
    pub(crate) fn identified(&mut self, _: &crate::bench::Simulation, _: &Report) {}

    /// Waits for the recording to be written; the name it was written under, if any.
    pub(crate) fn finish(self, show: &dyn Show) -> Result<Option<PathBuf>> {
        if let Some(e) = self.failed {
            return Err(e);
        }
        let Some(t) = self.target else {
            return Ok(None);
        };
        #[cfg(feature = "viz")]
        {
            let r = self.recorder.ok_or_else(|| {
                crate::Error::new(
                    crate::ErrorKind::Usage,
                    "the Rerun recording was planned but never started",
                )
            })?;
            r.finish()?;
            show.note(&format!("wrote {}", t.named.display()));
            Ok(Some(t.named))
        }
        #[cfg(not(feature = "viz"))]
        {
            show.note(&format!(
                "warning: built without the `viz` feature: {} not written",
                t.named.display()
            ));
            Ok(None)
        }
    }
}
