//! `swarmplc trace`: one trial of one (α, scheme) cell, every robot at every step.

use crate::engine::cpu::{ideal_twin, lossy_run, Neighbors, Observer};
use crate::error::InputError;
use crate::model::plan::Cell;
use crate::model::real::{Precision, Real};
use crate::model::scheme::Scheme;
use crate::model::start::initial_positions;
use crate::model::step::V2;
use crate::report::plot::{snapshots_svg, Snapshot};
use crate::report::tables::{write_table, TraceRow};
use crate::spec::Experiment;
use anyhow::Result;
use std::io::Write;

struct Recorder<'a, R> {
    ideal: &'a [V2<R>],
    rows: Vec<TraceRow<R>>,
}

impl<R: Real> Observer<R> for Recorder<'_, R> {
    fn step(&mut self, s: usize, pos: &[V2<R>], neighbors: Option<&[Neighbors]>) {
        let n = pos.len();
        for (i, p) in pos.iter().enumerate() {
            self.rows.push(TraceRow {
                step: s,
                robot: i,
                ideal: self.ideal[s * n + i],
                lossy: *p,
                neighbors: neighbors.and_then(|nb| nb[i]),
            });
        }
    }
}

/// Traces trial `trial` of the experiment at loss probability `alpha` with `scheme`.
pub fn trace<R: Real>(exp: &Experiment, trial: u64, alpha: f64, scheme: Scheme) -> Result<Vec<TraceRow<R>>> {
    let mut plan = exp.plan();
    let cell = Cell::new(alpha, scheme);
    plan.cells = vec![cell];
    let k = plan.consts::<R>();
    let t = trial as u32;
    let pos0 = initial_positions(plan.key, t, plan.swarm.robots, &k).map_err(|e| InputError::new(e.to_string()))?;
    let ideal = ideal_twin(&plan, &k, &pos0);
    let mut rec = Recorder { ideal: &ideal, rows: Vec::new() };
    lossy_run(&plan, &k, &cell, t, &pos0, &ideal, &mut rec);
    Ok(rec.rows)
}

/// The trace as CSV in the precision asked for, and the SVG snapshots of `snapshot_steps`
/// (None when no steps are asked for).
pub fn write_trace(
    out: &mut dyn Write,
    exp: &Experiment,
    trial: u64,
    alpha: f64,
    scheme: Scheme,
    p: Precision,
    snapshot_steps: &[usize],
) -> Result<Option<String>> {
    fn rows<R: Real>(
        out: &mut dyn Write,
        exp: &Experiment,
        trial: u64,
        alpha: f64,
        scheme: Scheme,
        steps: &[usize],
    ) -> Result<Option<String>> {
        let trace = trace::<R>(exp, trial, alpha, scheme)?;
        write_table(out, &trace)?;
        let title = format!(
            "{} trial {trial}, alpha {alpha}, {scheme}: ideal (rings), lossy (dots), neighbors (lines)",
            exp.name
        );
        Ok((!steps.is_empty()).then(|| snapshots_svg(&title, &snapshots(&trace, steps))))
    }
    match p {
        Precision::F32 => rows::<f32>(out, exp, trial, alpha, scheme, snapshot_steps),
        Precision::F64 => rows::<f64>(out, exp, trial, alpha, scheme, snapshot_steps),
    }
}

/// The formation at `steps` of the trace (steps beyond the run are skipped).
pub fn snapshots<R: Real>(rows: &[TraceRow<R>], steps: &[usize]) -> Vec<Snapshot> {
    let xy = |v: V2<R>| (v[0].f64(), v[1].f64());
    steps
        .iter()
        .filter_map(|&s| {
            let at: Vec<&TraceRow<R>> = rows.iter().filter(|r| r.step == s).collect();
            (!at.is_empty()).then(|| Snapshot {
                step: s,
                ideal: at.iter().map(|r| xy(r.ideal)).collect(),
                lossy: at.iter().map(|r| xy(r.lossy)).collect(),
                edges: at
                    .iter()
                    .filter_map(|r| r.neighbors.map(|(a, b)| [(r.robot, a), (r.robot, b)]))
                    .flatten()
                    .collect(),
            })
        })
        .collect()
}
