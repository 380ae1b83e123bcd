//! A bench run's recording on its own thread: the bench hands it each sample
//! and each ended visit as they happen (through a bounded channel, so memory
//! stays flat however long the run), and Rerun's encoding and writing run
//! beside the physics instead of after the whole run.
//!
//! It makes exactly the calls [`record_simulation`](super::record_simulation)
//! makes of a finished run, in the same order, so the recording holds the
//! same rows.

use super::{RESIDUAL_SCALE, Recording, RecordingOptions, identify_all};
use crate::bench::{Sample, Simulation, Visit};
use crate::error::{Error, Result};
use crate::identify::{Estimate, Measurements};
use crate::model::Model;
use crate::model::poses::Pose;
use nalgebra::DVector;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

/// Events in flight: a few seconds of samples at 100 Hz, so the bench waits
/// for the recording only when it falls far behind.
const QUEUE: usize = 1024;

enum Event {
    Sample(Box<Sample>),
    Visit(Box<Visit>),
    Identified(Box<Ending>),
}

/// What the recording draws after the bench run: the measured poses, their
/// readings and time points, and the estimate (if `None`, [`identify_all`]'s).
struct Ending {
    poses: Vec<Pose>,
    readings: Vec<f64>,
    stamps: Vec<(usize, f64)>,
    estimate: Option<Estimate>,
}

/// A bench run's Rerun recording, encoded and written on its own thread.
///
/// [`BenchRecorder::sample`] and [`BenchRecorder::visit`] as the bench runs,
/// [`BenchRecorder::identified`] once the estimate is known, then
/// [`BenchRecorder::finish`]. Dropped without `finish` (a failed run), it
/// stops the thread and leaves no file behind.
pub struct BenchRecorder {
    events: Option<SyncSender<Event>>,
    thread: Option<JoinHandle<Result<()>>>,
    path: PathBuf,
    identified: bool,
}

impl BenchRecorder {
    /// Opens the recording at `path` (as [`Recording::create`] does, so a
    /// viewer that cannot start fails here), logs the true robot and rig
    /// with parameters `x_true` and starts the thread.
    pub fn start(
        path: &Path,
        model: &Model,
        x_true: &DVector<f64>,
        options: &RecordingOptions,
    ) -> Result<BenchRecorder> {
        let mut rec = Recording::create(path, model, options)?;
        rec.log_truth(x_true)?;
        let (events, rx) = sync_channel(QUEUE);
        let thread = std::thread::Builder::new()
            .name("wirecal-rrd".into())
            .spawn(move || record(rec, rx))
            .map_err(|e| Error::io(path, e))?;
        Ok(BenchRecorder {
            events: Some(events),
            thread: Some(thread),
            path: path.to_path_buf(),
            identified: false,
        })
    }

    fn send(&self, e: Event) {
        // A send fails only once the thread has stopped on an error, which finish reports.
        if let Some(events) = &self.events {
            let _ = events.send(e);
        }
    }

    /// Hands the recording a sample (in the bench's order).
    pub fn sample(&self, s: &Sample) {
        self.send(Event::Sample(Box::new(s.clone())));
    }

    /// Hands the recording a visit once it has ended (in the bench's order).
    pub fn visit(&self, v: &Visit) {
        self.send(Event::Visit(Box::new(v.clone())));
    }

    /// Hands the recording the identification from the measured poses of
    /// `sim`: `estimate`, or if `None`, [`identify_all`]'s (worked out on
    /// the recording's thread). Hand it every sample first.
    pub fn identified(&mut self, sim: &Simulation, estimate: Option<&Estimate>) {
        self.identified = true;
        let (poses, readings) = sim.measurements();
        let stamps = sim
            .visits
            .iter()
            .filter(|v| v.readings().is_some())
            .map(|v| (v.index, v.dwell_end))
            .collect();
        self.send(Event::Identified(Box::new(Ending {
            poses,
            readings,
            stamps,
            estimate: estimate.cloned(),
        })));
    }

    /// Waits for the thread to write everything out and close the file; its
    /// error, if any, names the file (and the unfinished file is removed).
    pub fn finish(mut self) -> Result<()> {
        if !self.identified {
            return Err(Error::usage(
                "BenchRecorder::finish before BenchRecorder::identified: the recording has no end",
            ));
        }
        let done = self.join();
        if done.is_err() {
            let _ = std::fs::remove_file(&self.path);
        }
        done
    }

    fn join(&mut self) -> Result<()> {
        drop(self.events.take());
        match self.thread.take().map(JoinHandle::join) {
            None => Ok(()),
            // Whatever went wrong there, it went wrong writing this file.
            Some(Ok(done)) => done.map_err(|e| e.in_file(&self.path)),
            Some(Err(_)) => Err(Error::output(
                "the Rerun recording's thread stopped unexpectedly",
                std::io::Error::other("thread panicked"),
            )
            .in_file(&self.path)),
        }
    }
}

impl Drop for BenchRecorder {
    fn drop(&mut self) {
        if self.thread.is_some() {
            // Not finished: the run failed, and half a recording is none.
            let _ = self.join();
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// The thread: every event in order, as `record_simulation` logs a finished run.
fn record(mut rec: Recording, events: Receiver<Event>) -> Result<()> {
    let mut ended = false;
    for event in events {
        match event {
            Event::Sample(s) => rec.log_sample(&s)?,
            Event::Visit(v) => rec.log_visit(&v)?,
            Event::Identified(end) => {
                let Ending {
                    poses,
                    readings,
                    stamps,
                    estimate,
                } = *end;
                let data = Measurements {
                    poses: &poses,
                    readings: &readings,
                };
                let estimate = match estimate {
                    Some(e) => Some(e),
                    None => identify_all(&rec.model, &data)?,
                };
                match estimate {
                    Some(e) => rec.log_identification(&e, &data, &stamps, RESIDUAL_SCALE)?,
                    None => rec.log_event("too few measured poses to identify the robot", true)?,
                }
                ended = true;
            }
        }
    }
    // Without its end (a failed run) the recording is dropped unfinished.
    if ended { rec.finish() } else { Ok(()) }
}
