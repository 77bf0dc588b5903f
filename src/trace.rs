//! `swarmplc trace`: one trial of one (α, scheme) cell, every robot at every step.

use crate::engine::reference::{ideal_twin, lossy_run, Neighbors, Observer};
use crate::error::InputError;
use crate::model::params::Consts;
use crate::model::plan::{Cell, Plan};
use crate::model::real::{Precision, Real};
use crate::model::scheme::Scheme;
use crate::model::start::initial_positions;
use crate::model::step::V2;
use crate::report::animate::TraceStep;
use crate::report::plot::snapshots_svg;
use crate::report::tables::{write_table, TraceRow};
use crate::spec::Experiment;
use anyhow::Result;
use std::io::Write;

struct Recorder<'a, R> {
    ideal: &'a [V2<R>],
    /// The spacing d_u: positions are written in its units, as every length swarmplc reports.
    du: R,
    rows: Vec<TraceRow<R>>,
    /// Per row: whether the packets from its two neighbors were lost at its step.
    lost: Vec<[bool; 2]>,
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
            self.lost.push([false; 2]);
        }
    }

    fn lost(&mut self, s: usize, lost: &dyn Fn(usize, usize) -> bool) {
        let start = self.rows.len() - self.rows.iter().rev().take_while(|r| r.step == s).count();
        for (r, l) in self.rows[start..].iter().zip(&mut self.lost[start..]) {
            if let Some((a, b)) = r.neighbors {
                *l = [lost(r.robot, a), lost(r.robot, b)];
            }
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

/// A trace's rows, and per row whether the packets from its two neighbors were lost.
type Traced<R> = (Vec<TraceRow<R>>, Vec<[bool; 2]>);

/// Every robot of the requested trial and cell at every step, and per row whether the packets
/// from its two neighbors were lost at that step.
pub fn trace<R: Real>(req: &TraceRequest) -> Result<Traced<R>> {
    let plan = req.exp.plan().at_point(req.point);
    let plan = Plan { cells: vec![Cell::new(req.alpha, req.scheme)], ..plan };
    let (point, cell) = (&plan.points[0], &plan.cells[0]);
    let k = Consts::<R>::new(&point.swarm);
    let t = req.trial as u32;
    let pos0 = initial_positions(plan.key, t, point.swarm.robots, &k).map_err(|e| InputError::new(e.to_string()))?;
    let ideal = ideal_twin(point, &k, &pos0);
    let mut rec =
        Recorder { ideal: &ideal, du: R::c(point.swarm.spacing), rows: Vec::new(), lost: Vec::new(), freeze: None };
    lossy_run(&plan, &k, cell, t, &pos0, &ideal, &mut rec);
    Ok((rec.rows, rec.lost))
}

/// What `trace` draws beside its CSV: the snapshots' SVG and the animation's page, each where
/// asked for.
#[derive(Default)]
pub struct Drawings {
    pub snapshots: Option<String>,
    pub animation: Option<String>,
}

/// The trace as CSV in the precision asked for, the SVG snapshots of `snapshot_steps` (none
/// asked for: None) and, where `animate`, the page that plays the trial.
pub fn write_trace(
    out: &mut dyn Write,
    req: &TraceRequest,
    p: Precision,
    snapshot_steps: &[usize],
    animate: bool,
) -> Result<Drawings> {
    fn rows<R: Real>(out: &mut dyn Write, req: &TraceRequest, steps: &[usize], animate: bool) -> Result<Drawings> {
        let (trace, lost) = trace::<R>(req)?;
        write_table(out, &[], &trace)?;
        let what = format!("{} trial {}, alpha {}, {}", req.exp.name, req.trial, req.alpha, req.scheme);
        let frames = frames(&trace, &lost);
        let snapshots = (!steps.is_empty()).then(|| {
            // The formation at the steps asked for, in their order (steps beyond the run skipped).
            let shots: Vec<&TraceStep> = steps.iter().filter_map(|&s| frames.iter().find(|f| f.step == s)).collect();
            snapshots_svg(&format!("{what}: ideal (rings), lossy (dots), neighbors (lines)"), &shots)
        });
        let animation = animate.then(|| {
            let dt = req.exp.points[req.point].swarm.dt;
            crate::report::animate::page(&format!("{what}: the lossless twin and the lossy swarm"), &frames, dt)
        });
        Ok(Drawings { snapshots, animation })
    }
    match p {
        Precision::F32 => rows::<f32>(out, req, snapshot_steps, animate),
        Precision::F64 => rows::<f64>(out, req, snapshot_steps, animate),
    }
}

/// Every step of the trace as frames: what the animation plays and the snapshots draw.
fn frames<R: Real>(rows: &[TraceRow<R>], lost: &[[bool; 2]]) -> Vec<TraceStep> {
    let xy = |v: V2<R>| (v[0].f64(), v[1].f64());
    let mut out: Vec<TraceStep> = Vec::new();
    let mut k = 0;
    while k < rows.len() {
        let step = rows[k].step;
        let n = rows[k..].iter().take_while(|r| r.step == step).count();
        let at: Vec<&TraceRow<R>> = rows[k..k + n].iter().collect();
        out.push(TraceStep {
            step,
            // l_α: the mean distance of each lossy robot from its twin.
            l_alpha: at
                .iter()
                .map(|r| (r.ideal[0] - r.lossy[0]).f64().hypot((r.ideal[1] - r.lossy[1]).f64()))
                .sum::<f64>()
                / n as f64,
            ideal: at.iter().map(|r| xy(r.ideal)).collect(),
            lossy: at.iter().map(|r| xy(r.lossy)).collect(),
            links: at
                .iter()
                .zip(&lost[k..k + n])
                .filter_map(|(r, l)| r.neighbors.map(|(a, b)| [(r.robot, a, l[0]), (r.robot, b, l[1])]))
                .flatten()
                .collect(),
        });
        k += n;
    }
    out
}
