//! A bench run's samples as columns: [`Recording::log_sample`] buffers each
//! sample's rows, and they go out as one chunk per entity through
//! [`rerun::RecordingStream::send_columns`] instead of twenty log calls per
//! sample, each serialised and batched on its own.
//!
//! The rows are those the per-sample calls would log: the same entities,
//! components, time points (`pose`, `sim_time`) and values. A buffer is sent
//! before anything else is logged (so row ids keep the order of the calls)
//! and whenever it holds [`BATCH`] samples (so memory stays flat).

use super::{Recording, Rigid, Variant, WireRows, paths};
use crate::error::{Error, Result};
use rerun::log::TimeColumn;
use std::time::Duration;

/// Samples held before they are sent: a few seconds of a run at 100 Hz,
/// about a megabyte.
const BATCH: usize = 1024;

/// Buffered sample rows, one entry per sample (the wires, one per sensor;
/// the tensions and readings, one per sensor each).
#[derive(Debug, Default)]
pub(super) struct SampleColumns {
    pose: Vec<i64>,
    sim_time_ns: Vec<i64>,
    placement: Vec<Vec<Rigid>>,
    wires: WireRows,
    tension: Vec<Vec<f64>>,
    reading: Vec<Vec<f64>>,
}

impl SampleColumns {
    fn len(&self) -> usize {
        self.pose.len()
    }
}

/// `sim_time` as `set_duration_secs` stamps it: whole nanoseconds of
/// [`Duration::try_from_secs_f64`].
fn sim_time_ns(t: f64) -> Result<i64> {
    let d = Duration::try_from_secs_f64(t).map_err(|_| {
        Error::input(format!(
            "expected a sample time of zero or more seconds, found {t}"
        ))
    })?;
    Ok(i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}

impl Recording {
    /// Buffers one sample of the true robot at its time point (`pose` =
    /// `visit`, `sim_time` = `t`): its placement, wires (already drawn into
    /// rows) and per-sensor tensions and readings; sends the buffer when full.
    pub(super) fn push_sample(
        &self,
        visit: usize,
        t: f64,
        placement: Vec<Rigid>,
        wires: impl FnOnce(&mut WireRows) -> Result<()>,
        tension: &[f64],
        reading: &[f64],
    ) -> Result<()> {
        let n = self.model.n_sensors();
        for (what, values) in [("tensions", tension), ("readings", reading)] {
            if values.len() != n {
                return Err(Error::input(format!(
                    "expected {n} {what} (one per sensor of rig `{}`), found {}",
                    self.model.rig.name,
                    values.len()
                )));
            }
        }
        let full = {
            let mut p = self.pending.borrow_mut();
            let at = sim_time_ns(t)?;
            wires(&mut p.wires)?;
            p.pose.push(i64::try_from(visit).unwrap_or(i64::MAX));
            p.sim_time_ns.push(at);
            p.placement.push(placement);
            p.tension.push(tension.to_vec());
            p.reading.push(reading.to_vec());
            p.len() >= BATCH
        };
        if full { self.send_samples() } else { Ok(()) }
    }

    /// Sends the buffered samples, one chunk per entity.
    pub(super) fn send_samples(&self) -> Result<()> {
        let p = std::mem::take(&mut *self.pending.borrow_mut());
        let n = p.len();
        if n == 0 {
            return Ok(());
        }
        let times = [
            TimeColumn::new_sequence(paths::POSE, p.pose),
            TimeColumn::new_duration_nanos(paths::SIM_TIME, p.sim_time_ns),
        ];
        let root = Variant::Truth.root();
        let joints = self.model.n_joints();
        for j in 0..=joints {
            let entity = if j < joints {
                format!("{root}/link{}", j + 1)
            } else {
                format!("{root}/gripper")
            };
            // The columns of `Transform3D::from_translation_rotation`'s rows.
            let columns = rerun::Transform3D::update_fields()
                .with_many_translation(p.placement.iter().map(|r| r[j].0))
                .with_many_quaternion(p.placement.iter().map(|r| r[j].1))
                .columns_of_unit_batches()
                .map_err(|e| self.err(e))?;
            self.send(&entity, &times, columns)?;
        }
        let sensors = &self.model.rig.sensors;
        let w = p.wires;
        let columns = rerun::LineStrips3D::new(w.strips)
            .with_colors(w.colours)
            .with_radii(w.radii)
            .with_labels(w.labels)
            .columns(std::iter::repeat_n(sensors.len(), n))
            .map_err(|e| self.err(e))?;
        self.send(&format!("{root}/wires"), &times, columns)?;
        for (kind, rows) in [("tension", &p.tension), ("reading", &p.reading)] {
            for (i, s) in sensors.iter().enumerate() {
                let columns = rerun::Scalars::new(rows.iter().map(|r| r[i]))
                    .columns_of_unit_batches()
                    .map_err(|e| self.err(e))?;
                self.send(
                    &format!("{}/{kind}/{}", paths::SENSORS, s.name),
                    &times,
                    columns,
                )?;
            }
        }
        Ok(())
    }

    fn send(
        &self,
        entity: &str,
        times: &[TimeColumn; 2],
        columns: impl IntoIterator<Item = rerun::SerializedComponentColumn>,
    ) -> Result<()> {
        self.rec
            .send_columns(entity, times.iter().cloned(), columns)
            .map_err(|e| self.err(e))
    }
}

#[cfg(test)]
mod tests {
    //! The columns against Rerun's own row path: the same samples logged one
    //! `log` call per entity per sample (as before the columns) and through
    //! [`Recording::log_sample`], each into memory, hold the same rows.

    use super::super::{Recording, Variant, WireLine, tension_span};
    use crate::bench::{Bench, PhysicsConfig, Sample};
    use crate::kinematics;
    use crate::model::{Model, poses, rig::Rig, robot::Robot};
    use crate::truth::{Perturbation, Truth};
    use rerun::external::arrow::array::Array;
    use rerun::log::{Chunk, LogMsg};
    use std::cell::RefCell;

    fn in_memory(model: &Model) -> (Recording, rerun::sink::MemorySinkStorage) {
        let (rec, storage) = rerun::RecordingStreamBuilder::new("wirecal")
            .recording_id("test")
            .memory()
            .unwrap();
        rec.set_log_time_enabled(false);
        rec.set_log_tick_enabled(false);
        let r = Recording {
            rec,
            model: model.clone(),
            path: "memory".into(),
            spawned: false,
            static_logged: Vec::new(),
            tension: tension_span(model),
            truth: None,
            pending: RefCell::default(),
        };
        (r, storage)
    }

    /// Every row: entity, time points and non-null component values, sorted.
    fn rows(storage: &rerun::sink::MemorySinkStorage) -> Vec<String> {
        let mut out = Vec::new();
        for msg in storage.take() {
            let LogMsg::ArrowMsg(_, arrow) = msg else {
                continue;
            };
            let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
            let mut timelines: Vec<_> = chunk.timelines().iter().collect();
            timelines.sort_by_key(|(name, _)| name.as_str().to_string());
            let mut components: Vec<_> = chunk.components().iter().collect();
            components.sort_by_key(|(id, _)| id.as_str().to_string());
            for i in 0..chunk.num_rows() {
                let mut row = format!("{} static={}", chunk.entity_path(), chunk.is_static());
                for (name, t) in &timelines {
                    row += &format!(" {name}={}", t.times_raw()[i]);
                }
                for (id, column) in &components {
                    if column.list_array.is_valid(i) {
                        row += &format!(" {id}={:?}", column.list_array.value(i));
                    }
                }
                out.push(row);
            }
        }
        out.sort();
        out
    }

    #[test]
    fn columns_hold_the_rows_of_one_call_per_entity_per_sample() {
        let model = Model::new(
            Robot::load("doghi").unwrap(),
            Rig::load("isotropic").unwrap(),
        );
        let truth = Truth::draw(&model, &Perturbation::DEFAULT, 1);
        let mut bench = Bench::new(&model, &truth, &PhysicsConfig::default(), 1).unwrap();
        let q = poses::uniform(&model.rig.workspace, 1, 3)[0];
        let mut samples: Vec<Sample> = Vec::new();
        bench
            .visit_sampled(&q, &mut |s| samples.push(s.clone()))
            .unwrap();
        assert!(samples.len() > 50, "{} samples", samples.len());
        let x = &truth.params;

        let (mut columns, col_storage) = in_memory(&model);
        columns.log_bench(&bench, x).unwrap();
        for s in &samples {
            columns.log_sample(s).unwrap();
        }
        columns.send_samples().unwrap();
        columns.rec.flush_blocking().unwrap();

        // The rows as `log_sample` wrote them before it buffered columns.
        let (mut per_row, row_storage) = in_memory(&model);
        per_row.log_bench(&bench, x).unwrap();
        for s in &samples {
            per_row.set_time(s.visit, s.t);
            let frames = kinematics::link_frames(&model, x, &s.q_true);
            let root = Variant::Truth.root();
            for (j, f) in frames.iter().enumerate() {
                let f = if j < frames.len() - 1 { f } else { &s.tool };
                let (t, r) = super::super::rigid(f);
                let entity = if j < frames.len() - 1 {
                    format!("{root}/link{}", j + 1)
                } else {
                    format!("{root}/gripper")
                };
                per_row
                    .log(
                        &entity,
                        &rerun::Transform3D::from_translation_rotation(t, r),
                    )
                    .unwrap();
            }
            let wires: Vec<WireLine> = (0..model.n_sensors())
                .map(|i| WireLine {
                    points: vec![
                        kinematics::ground_point(&model, x, model.rig.sensors[i].ground),
                        s.tool.point(&kinematics::wire_end(&model, x, i)),
                    ],
                    value: s.tensions[i],
                    infeasible: None,
                })
                .collect();
            per_row
                .log_wires(Variant::Truth, &wires, per_row.tension)
                .unwrap();
            per_row.log_sensor_scalars("tension", &s.tensions).unwrap();
            per_row.log_sensor_scalars("reading", &s.readings).unwrap();
        }
        per_row.rec.flush_blocking().unwrap();

        let (a, b) = (rows(&col_storage), rows(&row_storage));
        // 20 temporal entities per sample, and the static scene.
        assert!(a.len() > 20 * samples.len(), "{} rows", a.len());
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x, y);
        }
    }
}
