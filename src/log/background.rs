//! A recorder on its own thread: the bench hands it each sample and each
//! visit as they happen, and the encoding and writing (JSON, zstd chunks)
//! run beside the physics instead of after it.
//!
//! It makes exactly the calls [`write_bench_run`](super::write_bench_run)
//! makes, in the same order (through [`RunWriter`]), so the log's bytes are
//! those of recording the finished run.

use super::writer::{Recorder, RunWriter, Sink};
use crate::bench::{Sample, Visit};
use crate::error::{Error, Result};
use nalgebra::DVector;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

/// Events in flight: enough for a few dwells of samples at 100 Hz, so the
/// bench never waits for the encoder unless it falls a long way behind.
const QUEUE: usize = 4096;

enum Event {
    Sample(Box<Sample>),
    Visit(Box<Visit>),
}

/// A [`Recorder`] running on its own thread; [`Background::finish`] gives
/// the sink's output and every sample it was handed.
pub(crate) struct Background<O> {
    events: SyncSender<Event>,
    thread: JoinHandle<Result<(O, Vec<Sample>)>>,
}

impl<O: Send + 'static> Background<O> {
    /// Starts recording into `rec`, the true parameters `truth` first.
    pub(crate) fn start<S>(rec: Recorder<S>, truth: DVector<f64>) -> Background<O>
    where
        S: Sink<Output = O> + Send + 'static,
    {
        let (events, rx) = sync_channel(QUEUE);
        let thread = std::thread::spawn(move || record(rec, &truth, rx));
        Background { events, thread }
    }

    /// Hands the recorder a sample (in the bench's order).
    pub(crate) fn sample(&self, s: &Sample) {
        // A send fails only when the thread has stopped on an error, which finish reports.
        let _ = self.events.send(Event::Sample(Box::new(s.clone())));
    }

    /// Hands the recorder a visit once it has ended (in the bench's order).
    pub(crate) fn visit(&self, v: &Visit) {
        let _ = self.events.send(Event::Visit(Box::new(v.clone())));
    }

    /// Ends the log: the samples after the last visit, then the sink's end.
    pub(crate) fn finish(self) -> Result<(O, Vec<Sample>)> {
        drop(self.events);
        self.thread
            .join()
            .map_err(|_| Error::usage("the recorder thread panicked"))?
    }
}

fn record<S: Sink>(
    mut rec: Recorder<S>,
    truth: &DVector<f64>,
    events: Receiver<Event>,
) -> Result<(S::Output, Vec<Sample>)> {
    rec.truth_params(truth)?;
    let mut samples = Vec::new();
    let mut run = RunWriter::default();
    for event in events {
        match event {
            Event::Sample(s) => samples.push(*s),
            Event::Visit(v) => run.visit(&mut rec, &samples, &v)?,
        }
    }
    run.rest(&mut rec, &samples)?;
    Ok((rec.finish()?, samples))
}
