//! Running a chunk of trials: the chunk's buffers, the dispatches of every step, and the
//! readback into the CPU engine's `TrialResult`s.

use super::device::{Gpu, GpuTiming};
use super::shader::{link_words, Params, PHASE_METRICS, PHASE_REDUCE, PHASE_STEP};
use crate::engine::check_stop;
use crate::error::InputError;
use crate::model::outcome::{CellRun, TrialResult};
use crate::model::params::Consts;
use crate::model::plan::Plan;
use crate::model::start::{initial_positions, TooDense};
use crate::model::step::V2;
use anyhow::Result;
use rayon::prelude::*;
use std::ops::Range;
use std::time::Instant;

/// Trials per chunk at most: the host holds a chunk's per-step series while it folds them, so
/// this bounds host memory too; 65 536 trials of 10 robots are 1.3 M invocations a dispatch.
pub const MAX_CHUNK: u64 = 65_536;
/// Steps encoded per submission, so a long run is not one command buffer.
const STEPS_PER_SUBMIT: usize = 64;

impl Gpu {
    /// Bytes of each chunk buffer per trial of the plan (pos, rel, links, series, robot,
    /// state); a chunk of T trials needs T times each.
    fn per_trial_bytes(plan: &Plan) -> [u64; 6] {
        let (n, s1, c, lw) = (
            plan.points[0].swarm.robots as u64,
            plan.points[0].swarm.steps as u64 + 1,
            plan.cells.len() as u64,
            link_words(plan) as u64,
        );
        [2 * (c + 1) * n * 8, (c + 1) * n * n * 8, c * n * n * 2 * lw * 4, c * s1 * 16, c * n * 16, c * 16]
    }

    /// The most trials one chunk of the plan may hold within the adapter's limits and
    /// `budget` bytes of GPU memory (the series and states are counted twice: buffer and
    /// readback copy).
    pub fn max_chunk(&self, plan: &Plan, budget: u64) -> Result<u64> {
        (0..plan.points.len())
            .map(|p| self.max_point_chunk(&plan.at_point(p), budget))
            .try_fold(MAX_CHUNK, |a, b| Ok(a.min(b?)))
    }

    /// `max_chunk` of a plan of one point.
    fn max_point_chunk(&self, plan: &Plan, budget: u64) -> Result<u64> {
        let per = Gpu::per_trial_bytes(plan);
        let binding = self.limits.max_storage_buffer_binding_size.min(self.limits.max_buffer_size);
        let total: u64 = per.iter().sum::<u64>() + per[3] + per[5];
        let mut t = (budget / total).min(binding / per.iter().max().unwrap()).min(MAX_CHUNK);
        // Invocation indices are u32.
        let invocations_per_trial = (plan.cells.len() as u64 + 1) * plan.points[0].swarm.robots as u64;
        t = t.min(u32::MAX as u64 / invocations_per_trial);
        if t == 0 {
            return Err(InputError::new(format!(
                "one trial needs {:.1} MiB of GPU memory ({} robots, {} steps, {} cells), more than the budget or the adapter's buffer limit: raise --gpu-memory or run fewer cells at once",
                total as f64 / (1 << 20) as f64,
                plan.points[0].swarm.robots,
                plan.points[0].swarm.steps,
                plan.cells.len()
            ))
            .into());
        }
        Ok(t)
    }

    /// The chunk's buffers.
    fn chunk_buffers(&self, plan: &Plan, trials: u64) -> Chunk {
        let per = Gpu::per_trial_bytes(plan);
        let cell_words: Vec<[u32; 4]> =
            plan.cells.iter().map(|c| [c.threshold, c.scheme.code() as u32, 0, 0]).collect();
        let cells = self.storage("cells", 16 * cell_words.len() as u64);
        self.queue.write_buffer(&cells, 0, bytemuck::cast_slice(&cell_words));
        let b: Vec<wgpu::Buffer> = ["pos", "rel", "links", "series", "robot", "state"]
            .iter()
            .zip(per)
            .map(|(name, bytes)| self.storage(name, bytes * trials))
            .collect();
        let [pos, rel, links, series, robot, state]: [wgpu::Buffer; 6] = b.try_into().expect("six buffers");
        Chunk { cells, pos, rel, links, series, robot, state, per }
    }

    /// Encodes the dispatches `phases` (each a Params copy at its own dynamic offset).
    fn encode(&self, ch: &Chunk, phases: &[(Params, u64)]) -> wgpu::CommandBuffer {
        let size = std::mem::size_of::<Params>() as u64;
        let stride = size.next_multiple_of(self.limits.min_storage_buffer_offset_alignment as u64);
        let params = self.storage("phase params", stride * phases.len() as u64);
        let mut bytes = vec![0u8; (stride * phases.len() as u64) as usize];
        for (k, (p, _)) in phases.iter().enumerate() {
            let at = (stride * k as u64) as usize;
            bytes[at..at + size as usize].copy_from_slice(bytemuck::bytes_of(p));
        }
        self.queue.write_buffer(&params, 0, &bytes);
        let group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("advance"),
            layout: &self.advance.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &params,
                        offset: 0,
                        size: std::num::NonZeroU64::new(size),
                    }),
                },
                entry(1, &ch.cells),
                entry(2, &ch.state),
                entry(3, &ch.pos),
                entry(4, &ch.rel),
                entry(5, &ch.links),
                entry(6, &ch.series),
                entry(7, &ch.robot),
            ],
        });
        let mut enc = self.device.create_command_encoder(&Default::default());
        for (k, (_, invocations)) in phases.iter().enumerate() {
            self.dispatch(&mut enc, &self.advance, &group, &[(stride * k as u64) as u32], *invocations);
        }
        enc.finish()
    }

    fn params(&self, plan: &Plan, first_trial: u64, trials: u64) -> Params {
        let mut p = Params::new(plan);
        p.trials = trials as u32;
        p.trial_base = first_trial as u32;
        p.dispatch_width = self.dispatch_width();
        p
    }

    /// Runs trials `range` (at most `max_chunk` of them) and returns their results in order.
    pub fn run_chunk(&self, plan: &Plan, range: Range<u64>) -> Result<(Vec<TrialResult>, GpuTiming)> {
        if plan.points.len() == 1 {
            return self.run_point(plan, range);
        }
        // One point at a time (its buffers and constants are its own), then each trial's cells
        // back in plan order.
        let mut results: Vec<TrialResult> =
            range.clone().map(|trial| TrialResult { trial, cells: Vec::new() }).collect();
        let mut slots: Vec<Vec<Option<crate::model::outcome::CellRun>>> =
            vec![vec![None; plan.cells.len()]; results.len()];
        let mut timing = GpuTiming::default();
        for p in 0..plan.points.len() {
            let (part, t) = self.run_point(&plan.at_point(p), range.clone())?;
            timing += t;
            let at: Vec<usize> = (0..plan.cells.len()).filter(|&c| plan.cells[c].point == p).collect();
            for (slot, trial) in slots.iter_mut().zip(part) {
                for (&c, run) in at.iter().zip(trial.cells) {
                    slot[c] = Some(run);
                }
            }
        }
        for (r, slot) in results.iter_mut().zip(slots) {
            r.cells = slot.into_iter().map(|c| c.expect("every cell has a point")).collect();
        }
        Ok((results, timing))
    }

    /// `run_chunk` of a plan of one point.
    fn run_point(&self, plan: &Plan, range: Range<u64>) -> Result<(Vec<TrialResult>, GpuTiming)> {
        let mut timing = GpuTiming::default();
        let start = Instant::now();
        let trials = range.end - range.start;
        let p = self.params(plan, range.start, trials);
        let ch = self.chunk_buffers(plan, trials);
        let (n, runs) = (plan.points[0].swarm.robots, plan.cells.len() + 1);
        let k = Consts::<f32>::new(&plan.points[0].swarm);
        let starts: Vec<Vec<V2<f32>>> = range
            .clone()
            .into_par_iter()
            .map(|t| initial_positions(plan.key, t as u32, n, &k))
            .collect::<Result<_, TooDense>>()
            .map_err(|e| InputError::new(e.to_string()))?;
        // Every run of a trial starts where its ideal twin does.
        let mut pos = vec![[0f32; 2]; runs * n * trials as usize];
        for (t, p0) in starts.iter().enumerate() {
            for run in 0..runs {
                for (i, xy) in p0.iter().enumerate() {
                    pos[(run * n + i) * trials as usize + t] = *xy;
                }
            }
        }
        self.queue.write_buffer(&ch.pos, 0, bytemuck::cast_slice(&pos));
        timing.upload_s = start.elapsed().as_secs_f64();

        let start = Instant::now();
        let lossy = trials * plan.cells.len() as u64;
        let phase = |phase: u32, step: usize, invocations: u64| (Params { phase, step: step as u32, ..p }, invocations);
        let measure = |m: usize| [phase(PHASE_METRICS, m, lossy * n as u64), phase(PHASE_REDUCE, m, lossy)];
        let steps = plan.points[0].swarm.steps;
        let mut phases = measure(0).to_vec();
        for s in 0..steps {
            phases.push(phase(PHASE_STEP, s, trials * (runs * n) as u64));
            phases.extend(measure(s + 1));
            if phases.len() >= 3 * STEPS_PER_SUBMIT || s + 1 == steps {
                check_stop()?;
                self.queue.submit([self.encode(&ch, &phases)]);
                phases.clear();
            }
        }
        self.wait()?;
        timing.compute_s = start.elapsed().as_secs_f64();

        let start = Instant::now();
        let series = self.read(&ch.series, ch.per[3] * trials)?;
        let state = self.read(&ch.state, ch.per[5] * trials)?;
        let results = unpack(plan, range, bytemuck::cast_slice(&series), bytemuck::cast_slice(&state));
        timing.readback_s = start.elapsed().as_secs_f64();
        Ok((results, timing))
    }

    /// One lossy step s → s + 1 of cell 0 of `plan` from given states (positions and link
    /// memories, `LinkMemory::to_words` per link coordinate) of trials first_trial,
    /// first_trial + 1, ... . Returns the positions after the step. Isolates one step of the
    /// implementation from the chaos of whole runs.
    pub fn step_from(
        &self,
        plan: &Plan,
        first_trial: u32,
        states: &[StepState],
        s: usize,
    ) -> Result<Vec<Vec<V2<f32>>>> {
        let mut plan = plan.clone();
        plan.cells.truncate(1);
        let (n, t) = (plan.points[0].swarm.robots, states.len());
        let lw = link_words(&plan);
        let words = plan.cells[0].scheme.memory_words();
        let p = self.params(&plan, first_trial as u64, t as u64);
        let ch = self.chunk_buffers(&plan, t as u64);
        // Run 1 (the cell) in buffer s % 2; run 0 (the ideal twin) is not read back.
        let mut pos = vec![[0f32; 2]; 2 * 2 * n * t];
        let mut links = vec![0f32; n * n * 2 * lw * t];
        for (ti, st) in states.iter().enumerate() {
            for i in 0..n {
                pos[(((s % 2) * 2 + 1) * n + i) * t + ti] = st.pos[i];
            }
            for lc in 0..n * n * 2 {
                for f in 0..words {
                    links[(lc * lw + f) * t + ti] = st.links[lc * words + f];
                }
            }
        }
        self.queue.write_buffer(&ch.pos, 0, bytemuck::cast_slice(&pos));
        self.queue.write_buffer(&ch.links, 0, bytemuck::cast_slice(&links));
        let step = Params { phase: PHASE_STEP, step: s as u32, ..p };
        self.queue.submit([self.encode(&ch, &[(step, 2 * (n * t) as u64)])]);
        self.wait()?;
        let bytes = self.read(&ch.pos, ch.per[0] * t as u64)?;
        let all: &[[f32; 2]] = bytemuck::cast_slice(&bytes);
        let b = (s + 1) % 2;
        Ok((0..t).map(|ti| (0..n).map(|i| all[((b * 2 + 1) * n + i) * t + ti]).collect()).collect())
    }
}

pub(super) fn entry(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry { binding, resource: buffer.as_entire_binding() }
}

/// The layout of `advance`: Params (read-only storage) at a dynamic offset (one copy per dispatch), the cell
/// table, and the six chunk buffers.
pub(super) fn advance_layout(device: &wgpu::Device) -> wgpu::PipelineLayout {
    let storage = |binding: u32, read_only: bool| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    let mut entries = vec![
        wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: true },
                has_dynamic_offset: true,
                min_binding_size: std::num::NonZeroU64::new(std::mem::size_of::<Params>() as u64),
            },
            count: None,
        },
        storage(1, true),
    ];
    entries.extend((2..=7).map(|b| storage(b, false)));
    let bgl =
        device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some("advance"), entries: &entries });
    device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("advance"),
        bind_group_layouts: &[Some(&bgl)],
        immediate_size: 0,
    })
}

/// The buffers of one chunk.
struct Chunk {
    cells: wgpu::Buffer,
    pos: wgpu::Buffer,
    rel: wgpu::Buffer,
    links: wgpu::Buffer,
    series: wgpu::Buffer,
    robot: wgpu::Buffer,
    /// Per cell and trial: (diverge step + 1 or 0 while live, frozen l_α bits, frozen form_err
    /// bits, packets drawn).
    state: wgpu::Buffer,
    per: [u64; 6],
}

/// A lossy state handed to `Gpu::step_from`.
#[derive(Clone, Debug)]
pub struct StepState {
    pub pos: Vec<V2<f32>>,
    /// n·n·2 link coordinates, each `Scheme::memory_words` floats.
    pub links: Vec<f32>,
}

/// The readback as `TrialResult`s, in the CPU engine's shape.
fn unpack(plan: &Plan, range: Range<u64>, series: &[[f32; 4]], state: &[[u32; 4]]) -> Vec<TrialResult> {
    let t_count = (range.end - range.start) as usize;
    let s1 = plan.points[0].swarm.steps + 1;
    range
        .enumerate()
        .map(|(ti, trial)| {
            let cells = (0..plan.cells.len())
                .map(|c| {
                    let at = |s: usize| series[(c * s1 + s) * t_count + ti];
                    let st = state[c * t_count + ti];
                    CellRun {
                        l: (0..s1).map(|s| at(s)[0] as f64).collect(),
                        est_err_sum: (0..s1).map(|s| at(s)[1] as f64).collect(),
                        lost: (0..s1).map(|s| at(s)[2].to_bits()).collect(),
                        form_err: (0..s1).map(|s| at(s)[3] as f64).collect(),
                        packets: st[3] as u64,
                        diverge_step: st[0].checked_sub(1).map(|d| d as usize),
                    }
                })
                .collect();
            TrialResult { trial, cells }
        })
        .collect()
}
