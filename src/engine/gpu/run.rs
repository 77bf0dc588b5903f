//! Running a chunk of trials: the chunk's buffers, the dispatches of the swarm kernel
//! (shaders/swarm.wgsl: the ideal twin, then every cell, per window of steps), and the readback
//! into the CPU engine's `TrialResult`s.

use super::device::{Gpu, GpuTiming};
use super::shader::{binding_of, link_save_words, save_words, Params, Shape, BINDINGS};
use crate::engine::check_stop;
use crate::engine::reference::LinkState;
use crate::error::InputError;
use crate::model::channel::flags;
use crate::model::outcome::{CellRun, TrialResult};
use crate::model::params::Consts;
use crate::model::plan::Plan;
use crate::model::scheme::Scheme;
use crate::model::start::{initial_positions, TooDense};
use crate::model::step::V2;
use anyhow::Result;
use rayon::prelude::*;
use std::ops::Range;
use std::time::Instant;

/// Trials per chunk at most: the host holds a chunk's per-step series while it folds them, so
/// this bounds host memory too.
pub const MAX_CHUNK: u64 = 262_144;
/// Trials per workgroup: a warp's width on a hardware GPU, llvmpipe's vector width (8 lanes of
/// f32 in 256 bits) on the CPU, fewer where a workgroup cannot hold that many swarms.
const TRIALS_PER_GROUP_GPU: u32 = 32;
const TRIALS_PER_GROUP_CPU: u32 = 8;
/// llvmpipe ends every loop of an invocation after 65 535 iterations in all; a window of steps
/// stays below this.
const LLVMPIPE_LOOP_LIMIT: u64 = 65_535;

impl Gpu {
    /// The shape the kernel runs swarms of `robots` robots with `scheme` in.
    pub fn shape_of(&self, robots: usize, scheme: Scheme) -> Shape {
        let n = robots as u32;
        let want =
            if self.info.device_type == wgpu::DeviceType::Cpu { TRIALS_PER_GROUP_CPU } else { TRIALS_PER_GROUP_GPU };
        let most = self.limits.max_compute_invocations_per_workgroup.min(self.limits.max_compute_workgroup_size_x) / n;
        Shape { robots: n, trials_per_group: want.min(most).max(1), scheme }
    }

    /// Steps one dispatch may take for swarms of n robots: all of them on a hardware GPU; on
    /// llvmpipe as many as its loop limit allows. A step loops over the robots five times
    /// (the receive step, both neighbor scans, the form_err term, the reduction), a dispatch
    /// three more (loading, saving, the last reduction); measured, llvmpipe stops a little
    /// earlier than that count (an exit test per loop counts too), so the budget is 6n + 16
    /// per step and 4n + 256 per dispatch.
    fn window(&self, n: usize, steps: usize) -> usize {
        let cap = match self.window_cap.load(std::sync::atomic::Ordering::Relaxed) {
            0 => steps + 1,
            c => c,
        };
        if self.info.device_type != wgpu::DeviceType::Cpu {
            return cap.min(steps + 1);
        }
        let n = n as u64;
        (((LLVMPIPE_LOOP_LIMIT - 4 * n - 256) / (6 * n + 16)) as usize).clamp(1, steps + 1).min(cap)
    }

    /// Workgroups of one dispatch row: a dispatch of more folds into rows.
    pub fn dispatch_row(&self) -> u32 {
        self.limits.max_compute_workgroups_per_dimension
    }

    /// Trials one workgroup holds for swarms of n robots.
    pub fn trials_per_group(&self, robots: usize) -> u32 {
        self.shape_of(robots, Scheme::Zoh).trials_per_group
    }

    /// Bytes per trial of the plan's buffers.
    fn per_trial_bytes(&self, plan: &Plan) -> TrialBytes {
        let swarm = &plan.points[0].swarm;
        let (n, s1, c) = (swarm.robots as u64, swarm.steps as u64 + 1, plan.cells.len() as u64);
        let save = if self.window(swarm.robots, swarm.steps) <= swarm.steps {
            (c + 1) * n * save_words(n as u32) as u64 * 4
        } else {
            0
        };
        TrialBytes { start: n * 8, ideal: s1 * n * 8, series: c * s1 * 16, state: c * 16, save }
    }

    /// The most trials one chunk of the plan may hold within the adapter's limits and
    /// `budget` bytes of GPU memory.
    pub fn max_chunk(&self, plan: &Plan, budget: u64) -> Result<u64> {
        (0..plan.points.len())
            .map(|p| self.max_point_chunk(&plan.at_point(p), budget))
            .try_fold(MAX_CHUNK, |a, b| Ok(a.min(b?)))
    }

    /// `max_chunk` of a plan of one point.
    fn max_point_chunk(&self, plan: &Plan, budget: u64) -> Result<u64> {
        let swarm = &plan.points[0].swarm;
        self.check_shape(self.shape_of(swarm.robots, Scheme::Zoh))?;
        let per = self.per_trial_bytes(plan);
        let binding = self.limits.max_storage_buffer_binding_size.min(self.limits.max_buffer_size);
        let widest = per.ideal.max(per.series).max(per.save);
        let mut t = (budget / per.total()).min(binding / widest).min(MAX_CHUNK);
        // Indices are u32: the ideal twin's (S + 1)·N per trial, the series' C·(S + 1), the
        // saved words' (C + 1)·N·save_words.
        let (n, s1, c) = (swarm.robots as u64, swarm.steps as u64 + 1, plan.cells.len() as u64);
        let saved = if per.save > 0 { (c + 1) * n * save_words(n as u32) as u64 } else { 0 };
        t = t.min(u32::MAX as u64 / (s1 * n).max(c * s1).max(saved));
        if t == 0 {
            return Err(InputError::new(format!(
                "one trial needs {:.1} MiB of GPU memory ({} robots, {} steps, {} cells), more than the budget or the adapter's buffer limit: raise --gpu-memory or run fewer cells at once",
                per.total() as f64 / (1 << 20) as f64,
                swarm.robots,
                swarm.steps,
                plan.cells.len()
            ))
            .into());
        }
        Ok(t)
    }

    /// Runs trials `range` (at most `max_chunk` of them) and returns their results in order.
    pub fn run_chunk(&self, plan: &Plan, range: Range<u64>) -> Result<(Vec<TrialResult>, GpuTiming)> {
        if plan.points.len() == 1 {
            return self.run_point(plan, range);
        }
        // One point at a time (its buffers and constants are its own), then each trial's cells
        // back in plan order.
        let mut slots: Vec<Vec<Option<CellRun>>> =
            vec![vec![None; plan.cells.len()]; (range.end - range.start) as usize];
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
        let results = range
            .zip(slots)
            .map(|(trial, slot)| TrialResult {
                trial,
                cells: slot.into_iter().map(|c| c.expect("every cell has a point")).collect(),
            })
            .collect();
        Ok((results, timing))
    }

    /// The chunk's buffers for `trials` trials of a plan of one point. The cell table lists
    /// the cells by scheme (each scheme is its own program and dispatch).
    fn chunk(&self, plan: &Plan, first_trial: u64, trials: u64) -> Chunk {
        let swarm = &plan.points[0].swarm;
        let shape = self.shape_of(swarm.robots, Scheme::Zoh);
        let mut order: Vec<usize> = (0..plan.cells.len()).collect();
        order.sort_by_key(|&c| plan.cells[c].scheme);
        let cell_words: Vec<[u32; 4]> = order
            .iter()
            .map(|&index| {
                let c = &plan.cells[index];
                let [t0, t1, t2] = plan.thresholds(c);
                [index as u32, t0, t1, t2]
            })
            .collect();
        let mut schemes: Vec<(Scheme, usize, usize)> = Vec::new();
        for (k, &c) in order.iter().enumerate() {
            match schemes.last_mut() {
                Some((s, _, count)) if *s == plan.cells[c].scheme => *count += 1,
                _ => schemes.push((plan.cells[c].scheme, k, 1)),
            }
        }
        let cells = self.storage("cells", 16 * cell_words.len() as u64);
        self.queue.write_buffer(&cells, 0, bytemuck::cast_slice(&cell_words));
        let per = self.per_trial_bytes(plan);
        let groups = trials.div_ceil(shape.trials_per_group as u64);
        let runs = plan.cells.len() as u64 + 1;
        let invocations = runs * groups * (shape.trials_per_group * shape.robots) as u64;
        let mut p = Params::new(plan);
        p.trials = trials as u32;
        p.trial_base = first_trial as u32;
        p.groups = groups as u32;
        p.save_stride = invocations as u32;
        p.dispatch_width = self.limits.max_compute_workgroups_per_dimension;
        let save_bytes = if per.save > 0 { invocations * save_words(shape.robots) as u64 * 4 } else { 0 };
        Chunk {
            shape,
            schemes,
            params: p,
            cells,
            state: self.storage("state", per.state * trials),
            start: self.storage("start", per.start * trials),
            ideal: self.storage("ideal", per.ideal * trials),
            series: self.storage("series", per.series * trials),
            save: self.storage("save", save_bytes),
        }
    }

    /// `run_chunk` of a plan of one point.
    fn run_point(&self, plan: &Plan, range: Range<u64>) -> Result<(Vec<TrialResult>, GpuTiming)> {
        let mut timing = GpuTiming::default();
        let start = Instant::now();
        let trials = range.end - range.start;
        let ch = self.chunk(plan, range.start, trials);
        let swarm = &plan.points[0].swarm;
        let k = Consts::<f32>::new(swarm);
        let starts: Vec<Vec<V2<f32>>> = range
            .clone()
            .into_par_iter()
            .map(|t| initial_positions(plan.key, t as u32, swarm.robots, &k))
            .collect::<Result<_, TooDense>>()
            .map_err(|e| InputError::new(e.to_string()))?;
        let flat: Vec<[f32; 2]> = starts.into_iter().flatten().collect();
        self.queue.write_buffer(&ch.start, 0, bytemuck::cast_slice(&flat));
        timing.upload_s = start.elapsed().as_secs_f64();

        let start = Instant::now();
        let window = self.window(swarm.robots, swarm.steps);
        let mut dispatches = Vec::new();
        for first in (0..=swarm.steps).step_by(window) {
            let end = (first + window).min(swarm.steps + 1);
            // The twin runs in any program: the first scheme's.
            dispatches.push((ch.schemes[0].0, ch.dispatch(0, 0, first, end)));
            for &(scheme, at, count) in &ch.schemes {
                dispatches.push((scheme, ch.dispatch(1 + at, count, first, end)));
            }
        }
        check_stop()?;
        timing += self.submit(&ch, &dispatches)?;
        timing.compute_s = start.elapsed().as_secs_f64();

        let start = Instant::now();
        let series = self.read(&ch.series, ch.series.size())?;
        let state = self.read(&ch.state, ch.state.size())?;
        let results = unpack(plan, range, bytemuck::cast_slice(&series), bytemuck::cast_slice(&state));
        timing.readback_s = start.elapsed().as_secs_f64();
        Ok((results, timing))
    }

    /// Encodes and submits the dispatches, each in its own compute pass (so each sees the
    /// last one's writes), timed by timestamp queries where the adapter has them; waits.
    fn submit(&self, ch: &Chunk, dispatches: &[(Scheme, Params)]) -> Result<GpuTiming> {
        let shapes: Vec<Shape> = dispatches.iter().map(|&(scheme, _)| Shape { scheme, ..ch.shape }).collect();
        let pipelines = self.swarm_pipelines(&shapes)?;
        let size = std::mem::size_of::<Params>() as u64;
        let stride = size.next_multiple_of(self.limits.min_storage_buffer_offset_alignment as u64);
        let params = self.storage("dispatch params", stride * dispatches.len() as u64);
        let mut bytes = vec![0u8; (stride * dispatches.len() as u64) as usize];
        for (k, (_, p)) in dispatches.iter().enumerate() {
            let at = (stride * k as u64) as usize;
            bytes[at..at + size as usize].copy_from_slice(bytemuck::bytes_of(p));
        }
        self.queue.write_buffer(&params, 0, &bytes);
        let group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("swarm"),
            layout: &self.layout_group,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: binding_of("P"),
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &params,
                        offset: 0,
                        size: std::num::NonZeroU64::new(size),
                    }),
                },
                entry(binding_of("cells"), &ch.cells),
                entry(binding_of("state"), &ch.state),
                entry(binding_of("start"), &ch.start),
                entry(binding_of("ideal"), &ch.ideal),
                entry(binding_of("series"), &ch.series),
                entry(binding_of("save"), &ch.save),
            ],
        });
        let clock = self.clock(dispatches.len() as u32);
        let mut enc = self.device.create_command_encoder(&Default::default());
        for (k, ((_, p), pipeline)) in dispatches.iter().zip(&pipelines).enumerate() {
            let writes = clock.as_ref().map(|c| c.writes(k as u32));
            let mut pass =
                enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: None, timestamp_writes: writes });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &group, &[(stride * k as u64) as u32]);
            let row = p.dispatch_width;
            pass.dispatch_workgroups(p.workgroups.min(row), p.workgroups.div_ceil(row), 1);
        }
        if let Some(c) = &clock {
            c.resolve(&mut enc);
        }
        self.queue.submit([enc.finish()]);
        self.wait()?;
        let mut timing = GpuTiming::default();
        if let Some(c) = &clock {
            timing.kernel_s = Some(self.elapsed(c)?);
        }
        Ok(timing)
    }

    /// One lossy step s → s + 1 of cell 0 of `plan` from given states (positions, link
    /// memories in `Memory::to_words` order, and the links' flags) of trials first_trial,
    /// first_trial + 1, ... . Returns the positions after the step.
    /// Isolates one step of the implementation from the chaos of whole runs.
    pub fn step_from(
        &self,
        plan: &Plan,
        first_trial: u32,
        states: &[StepState],
        s: usize,
    ) -> Result<Vec<Vec<V2<f32>>>> {
        let mut plan = plan.clone();
        plan.cells.truncate(1);
        plan.points[0].swarm.steps = plan.points[0].swarm.steps.max(s + 1);
        let (n, t) = (plan.points[0].swarm.robots, states.len());
        let mut ch = self.chunk(&plan, first_trial as u64, t as u64);
        // The chunk's save stride counts the twin's and the cell's invocations; its buffer is
        // only allocated where a run needs windows, so this one is.
        let stride = ch.params.save_stride as usize;
        ch.save = self.storage("save", (stride * save_words(n as u32) as usize * 4) as u64);
        let (groups, per_group) = (ch.params.groups as usize, ch.shape.trials_per_group as usize);
        // Run 1 (the cell), trial ti, robot i: invocation (groups + group)·WG + i·G + slot.
        let invocation =
            |ti: usize, i: usize| (groups + ti / per_group) * per_group * n + i * per_group + ti % per_group;
        let memory = plan.cells[0].scheme.memory_words();
        let mut save = vec![0u32; stride * save_words(n as u32) as usize];
        for (ti, st) in states.iter().enumerate() {
            for i in 0..n {
                let g = invocation(ti, i);
                save[g] = st.pos[i][0].to_bits();
                save[stride + g] = st.pos[i][1].to_bits();
                for j in 0..n {
                    let at = (4 + j * link_save_words()) * stride + g;
                    save[at] = st.links[i * n + j].flags();
                    for c in 0..2 {
                        for f in 0..memory {
                            let k = 1 + c * Scheme::max_memory_words() + f;
                            save[at + k * stride] = st.memories[((i * n + j) * 2 + c) * memory + f].to_bits();
                        }
                    }
                }
            }
        }
        self.queue.write_buffer(&ch.save, 0, bytemuck::cast_slice(&save));
        // At step 0 the kernel starts from `start` (and every link afresh).
        let flat: Vec<[f32; 2]> = states.iter().flat_map(|st| st.pos.iter().copied()).collect();
        self.queue.write_buffer(&ch.start, 0, bytemuck::cast_slice(&flat));
        self.submit(&ch, &[(plan.cells[0].scheme, ch.dispatch(1, 1, s, s + 1))])?;
        let bytes = self.read(&ch.save, (2 * stride * 4) as u64)?;
        let words: &[u32] = bytemuck::cast_slice(&bytes);
        Ok((0..t)
            .map(|ti| {
                (0..n)
                    .map(|i| {
                        let g = invocation(ti, i);
                        [f32::from_bits(words[g]), f32::from_bits(words[stride + g])]
                    })
                    .collect()
            })
            .collect())
    }
}

pub(super) fn entry(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry { binding, resource: buffer.as_entire_binding() }
}

/// The layout of `swarm`: Params (read-only storage) at a dynamic offset (one copy per
/// dispatch), the cell table and start positions (read-only), state, ideal, series and save.
pub(super) fn swarm_layout(device: &wgpu::Device) -> (wgpu::PipelineLayout, wgpu::BindGroupLayout) {
    let storage = |binding: u32, read_only: bool, has_dynamic_offset: bool| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset,
            min_binding_size: None,
        },
        count: None,
    };
    // The swarm kernel's bindings: all but the probes'; P's offset is per dispatch.
    let probes = [binding_of("probe_in"), binding_of("probe_out")];
    let entries: Vec<_> = BINDINGS
        .iter()
        .filter(|b| !probes.contains(&b.index))
        .map(|b| storage(b.index, b.read_only, b.index == binding_of("P")))
        .collect();
    let bgl =
        device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some("swarm"), entries: &entries });
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("swarm"),
        bind_group_layouts: &[Some(&bgl)],
        immediate_size: 0,
    });
    (layout, bgl)
}

/// Bytes per trial of a chunk's buffers (binding of the same name).
#[derive(Clone, Copy, Debug)]
struct TrialBytes {
    start: u64,
    ideal: u64,
    series: u64,
    state: u64,
    save: u64,
}

impl TrialBytes {
    /// GPU memory per trial: the series and states twice (their buffers and readback copies).
    fn total(self) -> u64 {
        self.start + self.ideal + 2 * self.series + 2 * self.state + self.save
    }
}

/// The buffers of one chunk of one point, and its constants.
struct Chunk {
    shape: Shape,
    /// (scheme, first entry in the cell table, entries) of each scheme of the plan.
    schemes: Vec<(Scheme, usize, usize)>,
    params: Params,
    cells: wgpu::Buffer,
    state: wgpu::Buffer,
    start: wgpu::Buffer,
    ideal: wgpu::Buffer,
    series: wgpu::Buffer,
    save: wgpu::Buffer,
}

impl Chunk {
    /// The dispatch of steps first..end of runs run_base.. (`count` of them; 0: the ideal
    /// twin, run 0).
    fn dispatch(&self, run_base: usize, count: usize, first: usize, end: usize) -> Params {
        Params {
            run_base: run_base as u32,
            workgroups: self.params.groups * count.max(1) as u32,
            step: first as u32,
            step_end: end as u32,
            ..self.params
        }
    }
}

/// A lossy state handed to `Gpu::step_from`.
#[derive(Clone, Debug)]
pub struct StepState {
    pub pos: Vec<V2<f32>>,
    /// n·n·2 link coordinates, each `Scheme::memory_words` floats.
    pub memories: Vec<f32>,
    /// n·n links, (i·n + j).
    pub links: Vec<StepLink>,
}

/// What a link carries besides its memory (`engine::reference::LinkState`, and the history's
/// sample count).
#[derive(Clone, Copy, Debug)]
pub struct StepLink {
    pub samples: u32,
    pub lost_run: u32,
    pub fresh: bool,
    /// The channel chain's state (0: not started).
    pub chain: u32,
}

impl From<LinkState> for StepLink {
    fn from(l: LinkState) -> StepLink {
        StepLink { samples: 0, lost_run: l.lost_run, fresh: l.fresh, chain: l.chain }
    }
}

impl StepLink {
    /// The link's flags word of shaders/swarm.wgsl: samples, FRESH, chain state, losses.
    fn flags(&self) -> u32 {
        let fresh = if self.fresh { flags::FRESH } else { 0 };
        self.samples.min(4) | fresh | (self.chain << flags::STATE_SHIFT) | (self.lost_run << flags::RUN_SHIFT)
    }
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
