//! Drawing a bench run: the true robot and wires at every sample and visit,
//! the reels' nozzle guides, and why a pose is infeasible.

use super::{Guide, Recording, Variant, WireColour, WireLine};
use crate::bench::{Bench, Outcome, Reel, Sample, Visit};
use crate::error::{Error, Result};
use crate::kinematics;
use nalgebra::DVector;

impl Guide {
    /// The guide of a reel (its true nozzle, axis and angle limit).
    pub(crate) fn from_reel(r: &Reel) -> Guide {
        Guide {
            nozzle: r.nozzle,
            axis: r.axis,
            limit: r.guide_limit,
        }
    }
}

impl Recording {
    /// Logs the true robot and rig of a bench (parameters `x_true`) with its
    /// reels' guides, and colours wires by tension over the reels' span, from
    /// fully retracted to full scale. Call before [`Recording::log_sample`]
    /// and [`Recording::log_visit`].
    pub fn log_bench(&mut self, bench: &Bench, x_true: &DVector<f64>) -> Result<()> {
        let reels = bench.reels();
        let guides: Vec<Guide> = reels.iter().map(Guide::from_reel).collect();
        self.log_model(Variant::Truth, x_true, &guides)?;
        let low = reels.iter().map(|r| r.tension_at_zero).reduce(f64::min);
        let high = reels
            .iter()
            .map(|r| r.tension_at_zero + r.spring_rate * r.full_scale)
            .reduce(f64::max);
        if let (Some(low), Some(high)) = (low, high) {
            self.tension = WireColour::Tension { low, high };
        }
        self.truth = Some(x_true.clone());
        Ok(())
    }

    fn truth(&self) -> Result<&DVector<f64>> {
        self.truth.as_ref().ok_or_else(|| {
            Error::usage("the bench's truth was not logged: call Recording::log_bench first")
        })
    }

    /// Logs one bench sample at its time point (`pose` = the visit, `sim_time`
    /// = the sample's time): the true robot, the wires coloured by tension,
    /// and the tensions and readings as scalars.
    pub fn log_sample(&self, s: &Sample) -> Result<()> {
        let x = self.truth()?;
        // Later calls without a time of their own (an event) stay at this one.
        self.set_time(s.visit, s.t);
        let placement = self.robot_placement(x, &s.q_true, Some(&s.tool))?;
        let m = &self.model;
        let wires: Vec<WireLine> = m
            .rig
            .sensors
            .iter()
            .enumerate()
            .zip(&s.tensions)
            .map(|((i, sensor), t)| WireLine {
                points: vec![
                    kinematics::ground_point(m, x, sensor.ground),
                    s.tool.point(&kinematics::wire_end(m, x, i)),
                ],
                value: *t,
                infeasible: None,
            })
            .collect();
        self.push_sample(
            s.visit,
            s.t,
            placement,
            |rows| self.wire_rows_into(&wires, self.tension, rows),
            &s.tensions,
            &s.readings,
        )
    }

    /// Logs the end of a visit at its time point (`pose` = its index,
    /// `sim_time` = the end of the dwell): the settled true robot, its wires
    /// around the nozzle lips coloured by tension, and either the readings or
    /// every reason the pose is infeasible — on the wires concerned (red,
    /// labelled) and in the `events` log.
    pub fn log_visit(&self, v: &Visit) -> Result<()> {
        let x = self.truth()?.clone();
        self.set_time(v.index, v.dwell_end);
        self.log_robot_with_tool(Variant::Truth, &x, &v.truth.q, &v.truth.tool)?;
        let m = &self.model;
        let wires: Vec<WireLine> = m
            .rig
            .sensors
            .iter()
            .zip(&v.truth.wires)
            .map(|(sensor, w)| WireLine {
                points: vec![
                    kinematics::ground_point(m, &x, sensor.ground),
                    w.exit,
                    w.end,
                ],
                value: w.tension,
                infeasible: v.outcome.wire_trouble(&sensor.name),
            })
            .collect();
        self.log_wires(Variant::Truth, &wires, self.tension)?;
        self.log_sensor_scalars(
            "tension",
            &v.truth.wires.iter().map(|w| w.tension).collect::<Vec<_>>(),
        )?;
        match &v.outcome {
            Outcome::Measured(r) => {
                self.log_sensor_scalars("reading", &r.metres)?;
                self.log_event(&format!("visit {}: measured", v.index), false)
            }
            Outcome::Infeasible(_) => {
                let why = v.outcome.reasons().unwrap_or_default();
                self.log_event(
                    &format!("visit {}: infeasible: {}", v.index, why.join("; ")),
                    true,
                )
            }
        }
    }
}
