//! `swarmplc trace`: one trial of one (α, scheme) cell, every robot at every step.

use crate::engine::reference::{ideal_twin, lossy_run, Neighbors, Observer};
use crate::error::InputError;
use crate::model::params::Consts;
use crate::model::plan::{Cell, Plan};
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
    /// The spacing d_u: positions are written in its units, as every length swarmplc reports.
    du: R,
    rows: Vec<TraceRow<R>>,
    /// The step the cell froze from and the step whose values it holds (MODEL.md §6).
    freeze: Option<(usize, usize)>,
}

impl<R: Real> Observer<R> for Recorder<'_, R> {
    fn step(&mut self, s: usize, pos: &[V2<R>], neighbors: Option<&[Neighbors]>) {
        let n = pos.len();
        let du = |v: V2<R>| [v[0] / self.du, v[1] / self.du];
        let frozen = self.freeze.filter(|&(from, _)| s >= from);
        let at = frozen.map_or(s, |(_, held)| held);
        for (i, p) in pos.iter().enumerate() {
            self.rows.push(TraceRow {
                step: s,
                robot: i,
                ideal: du(self.ideal[at * n + i]),
                lossy: du(*p),
                neighbors: neighbors.and_then(|nb| nb[i]),
                frozen: frozen.is_some(),
            });
        }
    }

    fn frozen(&mut self, from: usize, held: usize) {
        self.freeze = Some((from, held));
    }
}

/// One trial of one cell: the experiment, its sweep point, the trial, α (any) and the scheme.
pub struct TraceRequest<'a> {
    pub exp: &'a Experiment,
    pub point: usize,
    pub trial: u64,
    pub alpha: f64,
    pub scheme: Scheme,
}

/// Every robot of the requested trial and cell at every step.
pub fn trace<R: Real>(req: &TraceRequest) -> Result<Vec<TraceRow<R>>> {
    let plan = req.exp.plan().at_point(req.point);
    let plan = Plan { cells: vec![Cell::new(req.alpha, req.scheme)], ..plan };
    let (point, cell) = (&plan.points[0], &plan.cells[0]);
    let k = Consts::<R>::new(&point.swarm);
    let t = req.trial as u32;
    let pos0 = initial_positions(plan.key, t, point.swarm.robots, &k).map_err(|e| InputError::new(e.to_string()))?;
    let ideal = ideal_twin(point, &k, &pos0);
    let mut rec = Recorder { ideal: &ideal, du: R::c(point.swarm.spacing), rows: Vec::new(), freeze: None };
    lossy_run(&plan, &k, cell, t, &pos0, &ideal, &mut rec);
    Ok(rec.rows)
}

/// The trace as CSV in the precision asked for, and the SVG snapshots of `snapshot_steps`
/// (None when no steps are asked for).
pub fn write_trace(
    out: &mut dyn Write,
    req: &TraceRequest,
    p: Precision,
    snapshot_steps: &[usize],
) -> Result<Option<String>> {
    fn rows<R: Real>(out: &mut dyn Write, req: &TraceRequest, steps: &[usize]) -> Result<Option<String>> {
        let trace = trace::<R>(req)?;
        write_table(out, &[], &trace)?;
        let title = format!(
            "{} trial {}, alpha {}, {}: ideal (rings), lossy (dots), neighbors (lines)",
            req.exp.name, req.trial, req.alpha, req.scheme
        );
        Ok((!steps.is_empty()).then(|| snapshots_svg(&title, &snapshots(&trace, steps))))
    }
    match p {
        Precision::F32 => rows::<f32>(out, req, snapshot_steps),
        Precision::F64 => rows::<f64>(out, req, snapshot_steps),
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
                l_alpha: at
                    .iter()
                    .map(|r| (r.ideal[0] - r.lossy[0]).f64().hypot((r.ideal[1] - r.lossy[1]).f64()))
                    .sum::<f64>()
                    / at.len() as f64,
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
