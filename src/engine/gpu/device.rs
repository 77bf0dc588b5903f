//! The device: adapters, opening one with explicit limits, the pipelines, and the plumbing of
//! buffers, dispatches and readbacks that the runs and probes share.

use super::run::swarm_layout;
use super::shader::{self, Params, Shape};
use crate::error::InputError;
use anyhow::{anyhow, bail, Context, Result};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Invocations per workgroup of the probes (`@workgroup_size(64)`).
pub const WORKGROUP: u32 = 64;
/// Workgroup memory of the swarm kernel per invocation: two positions and two term vectors.
const WORKGROUP_BYTES_PER_INVOCATION: u32 = 2 * 8 + 2 * 16;

/// What `swarmplc adapters` prints of an adapter.
#[derive(Clone, Debug, serde::Serialize)]
pub struct AdapterSummary {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    pub driver_info: String,
    pub max_storage_buffer_binding_size: u64,
    pub max_buffer_size: u64,
    pub max_compute_workgroups_per_dimension: u32,
    pub max_storage_buffers_per_shader_stage: u32,
    /// What bounds a swarm (one workgroup) and how kernels are timed.
    pub max_compute_invocations_per_workgroup: u32,
    pub max_compute_workgroup_storage_size: u32,
    pub timestamp_query: bool,
}

fn summary(a: &wgpu::Adapter) -> AdapterSummary {
    let (i, l) = (a.get_info(), a.limits());
    AdapterSummary {
        name: i.name,
        backend: format!("{:?}", i.backend),
        device_type: format!("{:?}", i.device_type),
        driver: i.driver,
        driver_info: i.driver_info,
        max_storage_buffer_binding_size: l.max_storage_buffer_binding_size,
        max_buffer_size: l.max_buffer_size,
        max_compute_workgroups_per_dimension: l.max_compute_workgroups_per_dimension,
        max_storage_buffers_per_shader_stage: l.max_storage_buffers_per_shader_stage,
        max_compute_invocations_per_workgroup: l.max_compute_invocations_per_workgroup,
        max_compute_workgroup_storage_size: l.max_compute_workgroup_storage_size,
        timestamp_query: a.features().contains(wgpu::Features::TIMESTAMP_QUERY),
    }
}

fn instance() -> wgpu::Instance {
    // Honours WGPU_BACKEND (and the other WGPU_* instance variables).
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
}

/// Refuses a WGPU_BACKEND that names no backend: wgpu would ignore the word and find no
/// adapter, which reads as missing drivers.
pub fn check_backend_env() -> Result<(), GpuUnavailable> {
    const NAMES: [&str; 11] =
        ["vulkan", "vk", "dx12", "d3d12", "metal", "mtl", "opengl", "gles", "gl", "webgpu", "noop"];
    let Ok(v) = std::env::var("WGPU_BACKEND") else { return Ok(()) };
    let words: Vec<String> = v.to_lowercase().split(',').map(|w| w.trim().to_string()).collect();
    match words.iter().find(|w| !NAMES.contains(&w.as_str())) {
        Some(w) => Err(GpuUnavailable::BadBackend(format!("WGPU_BACKEND={v}: \"{w}\" is not a backend wgpu knows (vulkan, gl, metal, dx12; comma-separated); unset it or fix it"))),
        None => Ok(()),
    }
}

fn adapters() -> Vec<wgpu::Adapter> {
    let inst = instance();
    pollster::block_on(inst.enumerate_adapters(wgpu::Backends::all()))
}

/// Every adapter wgpu can see, with the limits that matter here.
pub fn list_adapters() -> Vec<AdapterSummary> {
    adapters().iter().map(summary).collect()
}

fn is_hardware(t: wgpu::DeviceType) -> bool {
    matches!(t, wgpu::DeviceType::DiscreteGpu | wgpu::DeviceType::IntegratedGpu | wgpu::DeviceType::VirtualGpu)
}

fn rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    }
}

/// Why no GPU engine could be had.
#[derive(Debug, thiserror::Error)]
pub enum GpuUnavailable {
    #[error("no GPU adapter found (wgpu sees none; for a software adapter install Mesa's lavapipe: apt-get install mesa-vulkan-drivers libvulkan1)")]
    NoAdapter,
    #[error("{0}")]
    BadBackend(String),
    #[error("no hardware GPU adapter found (only software adapters: {0})")]
    NoHardware(String),
    #[error("no adapter matches \"{wanted}\"; adapters: {have}")]
    NoMatch { wanted: String, have: String },
    #[error("adapter {name}: cannot open a device: {reason}")]
    Device { name: String, reason: String },
}

/// An open device with the engine's pipelines.
pub struct Gpu {
    pub(super) device: wgpu::Device,
    pub(super) queue: wgpu::Queue,
    pub(super) info: wgpu::AdapterInfo,
    pub(super) limits: wgpu::Limits,
    /// Swarm kernels by shape, compiled on first use (N and G are constants of the program).
    swarm: Mutex<HashMap<Shape, wgpu::ComputePipeline>>,
    layout: wgpu::PipelineLayout,
    pub(super) layout_group: wgpu::BindGroupLayout,
    /// Nanoseconds per timestamp tick, where the adapter has timestamp queries.
    timestamp_period: Option<f64>,
    pub(super) philox: wgpu::ComputePipeline,
    pub(super) conceal: wgpu::ComputePipeline,
    pub(super) errors: Arc<Mutex<Vec<String>>>,
    /// The most steps one dispatch may take (0: as the adapter allows; `cap_window`).
    pub(super) window_cap: AtomicUsize,
}

/// Seconds of one chunk: host wall time of upload, compute (submission to completion) and
/// readback, and the kernels' own time from timestamp queries where the adapter has them.
#[derive(Clone, Copy, Debug, Default)]
pub struct GpuTiming {
    pub upload_s: f64,
    pub compute_s: f64,
    pub readback_s: f64,
    pub kernel_s: Option<f64>,
}

impl std::ops::AddAssign for GpuTiming {
    fn add_assign(&mut self, o: GpuTiming) {
        self.upload_s += o.upload_s;
        self.compute_s += o.compute_s;
        self.readback_s += o.readback_s;
        self.kernel_s = match (self.kernel_s, o.kernel_s) {
            (None, None) => None,
            (a, b) => Some(a.unwrap_or(0.0) + b.unwrap_or(0.0)),
        };
    }
}

/// Timestamp queries around every pass of one submission.
pub(super) struct Clock {
    set: wgpu::QuerySet,
    resolved: wgpu::Buffer,
    count: u32,
}

impl Clock {
    /// The writes of pass k: its start and end.
    pub(super) fn writes(&self, k: u32) -> wgpu::ComputePassTimestampWrites<'_> {
        wgpu::ComputePassTimestampWrites {
            query_set: &self.set,
            beginning_of_pass_write_index: Some(2 * k),
            end_of_pass_write_index: Some(2 * k + 1),
        }
    }

    pub(super) fn resolve(&self, enc: &mut wgpu::CommandEncoder) {
        enc.resolve_query_set(&self.set, 0..self.count, &self.resolved, 0);
    }
}

impl Gpu {
    /// Opens the adapter named by `name` (or WGPU_ADAPTER_NAME; a case-insensitive substring),
    /// else the best one: discrete, integrated, virtual, then software. `hardware_only` refuses
    /// software adapters (for `--backend auto`).
    pub fn open(name: Option<&str>, hardware_only: bool) -> Result<Gpu, GpuUnavailable> {
        check_backend_env()?;
        let mut all = adapters();
        if all.is_empty() {
            return Err(GpuUnavailable::NoAdapter);
        }
        let names = |v: &[wgpu::Adapter]| v.iter().map(|a| a.get_info().name).collect::<Vec<_>>().join(", ");
        let wanted = name.map(str::to_string).or_else(|| std::env::var("WGPU_ADAPTER_NAME").ok());
        if let Some(w) = &wanted {
            let have = names(&all);
            all.retain(|a| a.get_info().name.to_lowercase().contains(&w.to_lowercase()));
            if all.is_empty() {
                return Err(GpuUnavailable::NoMatch { wanted: w.clone(), have });
            }
        }
        if hardware_only {
            let have = names(&all);
            all.retain(|a| is_hardware(a.get_info().device_type));
            if all.is_empty() {
                return Err(GpuUnavailable::NoHardware(have));
            }
        }
        all.sort_by_key(|a| rank(a.get_info().device_type));
        Gpu::with_adapter(&all[0])
    }

    fn with_adapter(adapter: &wgpu::Adapter) -> Result<Gpu, GpuUnavailable> {
        let info = adapter.get_info();
        let have = adapter.limits();
        // Ask for what the engine uses: large storage buffers, seven bindings, workgroups as
        // large and workgroup memory as much as the adapter has (a swarm is one workgroup).
        let limits = wgpu::Limits {
            max_storage_buffer_binding_size: have.max_storage_buffer_binding_size,
            max_buffer_size: have.max_buffer_size,
            max_storage_buffers_per_shader_stage: 8.min(have.max_storage_buffers_per_shader_stage),
            max_compute_workgroup_size_x: have.max_compute_workgroup_size_x,
            max_compute_invocations_per_workgroup: have.max_compute_invocations_per_workgroup,
            max_compute_workgroup_storage_size: have.max_compute_workgroup_storage_size,
            max_compute_workgroups_per_dimension: have.max_compute_workgroups_per_dimension,
            ..wgpu::Limits::downlevel_defaults()
        };
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let desc = wgpu::DeviceDescriptor {
            label: Some("swarmplc"),
            required_features: if timestamps { wgpu::Features::TIMESTAMP_QUERY } else { wgpu::Features::empty() },
            required_limits: limits.clone(),
            memory_hints: wgpu::MemoryHints::Performance,
            ..Default::default()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&desc))
            .map_err(|e| GpuUnavailable::Device { name: info.name.clone(), reason: e.to_string() })?;
        let errors = Arc::new(Mutex::new(Vec::new()));
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| sink.lock().unwrap().push(e.to_string())));
        let probes = probe_shape(crate::model::scheme::Scheme::Zoh);
        let (layout, layout_group) = swarm_layout(&device);
        let timestamp_period = timestamps.then(|| queue.get_timestamp_period() as f64);
        let gpu = Gpu {
            philox: compute_pipeline(&device, probes, "philox_probe", None),
            conceal: compute_pipeline(&device, probes, "conceal_probe", None),
            swarm: Mutex::new(HashMap::new()),
            layout,
            layout_group,
            timestamp_period,
            device,
            queue,
            info,
            limits,
            errors,
            window_cap: AtomicUsize::new(0),
        };
        gpu.check().map_err(|e| GpuUnavailable::Device { name: gpu.info.name.clone(), reason: e.to_string() })?;
        Ok(gpu)
    }

    /// The swarm kernels for `shapes`, those not compiled yet compiled side by side (on
    /// llvmpipe a program takes seconds to compile, and each scheme is its own).
    pub(super) fn swarm_pipelines(&self, shapes: &[Shape]) -> Result<Vec<wgpu::ComputePipeline>> {
        for &s in shapes {
            self.check_shape(s)?;
        }
        let mut cache = self.swarm.lock().unwrap();
        let mut missing: Vec<Shape> = shapes.iter().copied().filter(|s| !cache.contains_key(s)).collect();
        missing.sort_by_key(|s| s.scheme);
        missing.dedup();
        let built: Vec<_> = std::thread::scope(|scope| {
            let jobs: Vec<_> = missing
                .iter()
                .map(|&s| scope.spawn(move || (s, compute_pipeline(&self.device, s, "swarm", Some(&self.layout)))))
                .collect();
            jobs.into_iter().map(|j| j.join().expect("pipeline compilation")).collect()
        });
        cache.extend(built);
        let out = shapes.iter().map(|s| cache[s].clone()).collect();
        drop(cache);
        self.check()?;
        Ok(out)
    }

    /// Whether a swarm of this shape fits one workgroup of the adapter.
    pub(super) fn check_shape(&self, shape: Shape) -> Result<(), InputError> {
        let invocations = shape.robots * shape.trials_per_group;
        let memory = invocations * WORKGROUP_BYTES_PER_INVOCATION;
        let l = &self.limits;
        if invocations > l.max_compute_invocations_per_workgroup.min(l.max_compute_workgroup_size_x)
            || memory > l.max_compute_workgroup_storage_size
        {
            return Err(InputError::new(format!(
                "robots = {}: the GPU engine holds a swarm in one workgroup, and {} allows at most {} invocations and {} bytes of workgroup memory ({} needed); use --backend cpu",
                shape.robots,
                self.info.name,
                l.max_compute_invocations_per_workgroup.min(l.max_compute_workgroup_size_x),
                l.max_compute_workgroup_storage_size,
                memory
            )));
        }
        Ok(())
    }

    /// Timestamp queries for `passes` passes, where the adapter has them.
    pub(super) fn clock(&self, passes: u32) -> Option<Clock> {
        self.timestamp_period?;
        let count = 2 * passes;
        let set = self.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("kernel time"),
            ty: wgpu::QueryType::Timestamp,
            count,
        });
        let resolved = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("kernel time"),
            size: 8 * count as u64,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        Some(Clock { set, resolved, count })
    }

    /// Seconds inside the passes a resolved clock timed.
    pub(super) fn elapsed(&self, c: &Clock) -> Result<f64> {
        let bytes = self.read(&c.resolved, 8 * c.count as u64)?;
        let ticks: &[u64] = bytemuck::cast_slice(&bytes);
        let total: u64 = ticks.chunks_exact(2).map(|p| p[1].saturating_sub(p[0])).sum();
        Ok(total as f64 * self.timestamp_period.unwrap_or(0.0) * 1e-9)
    }

    /// How this device times its kernels.
    pub fn timer(&self) -> &'static str {
        if self.timestamp_period.is_some() {
            "timestamp queries"
        } else {
            "wall clock (no timestamp queries on this adapter)"
        }
    }

    /// Whether the adapter computes on the CPU (lavapipe, llvmpipe, WARP): it rounds as the CPU
    /// engines do and contracts no a·b + c into an FMA, so its results are theirs, byte for
    /// byte. A hardware GPU may do both (WGSL allows it) and is held to `validate`'s
    /// tolerances instead.
    pub fn rounds_as_the_cpu(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// Cuts every later run into windows of at most `steps` steps, saving and restoring the
    /// swarm between them, whatever the adapter would allow: the tests exercise the windows
    /// on hardware GPUs too, which need none.
    pub fn cap_window(&self, steps: usize) {
        self.window_cap.store(steps, Ordering::Relaxed);
    }

    /// "name (backend, type, driver)".
    pub fn describe(&self) -> String {
        let i = &self.info;
        format!("{} ({:?}, {:?}, {} {})", i.name, i.backend, i.device_type, i.driver, i.driver_info)
    }

    /// Fails with the first validation or device error since the last check.
    pub(super) fn check(&self) -> Result<()> {
        let mut e = self.errors.lock().unwrap();
        if let Some(first) = e.first() {
            let msg = format!("GPU error on {}: {first}", self.info.name);
            e.clear();
            bail!(msg);
        }
        Ok(())
    }

    pub(super) fn storage(&self, label: &str, bytes: u64) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes.max(16).next_multiple_of(16),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    pub(super) fn params_buffer(&self, p: &Params) -> wgpu::Buffer {
        let b = self.storage("params", std::mem::size_of::<Params>() as u64);
        self.queue.write_buffer(&b, 0, bytemuck::bytes_of(p));
        b
    }

    /// Encodes one dispatch of `invocations` (rows of `dispatch_width`), with the bind group's
    /// dynamic offset if it has one.
    pub(super) fn dispatch(
        &self,
        enc: &mut wgpu::CommandEncoder,
        pipeline: &wgpu::ComputePipeline,
        group: &wgpu::BindGroup,
        offset: &[u32],
        invocations: u64,
    ) {
        let groups = invocations.div_ceil(WORKGROUP as u64);
        let row = self.limits.max_compute_workgroups_per_dimension as u64;
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: None, timestamp_writes: None });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, group, offset);
        pass.dispatch_workgroups(groups.min(row) as u32, groups.div_ceil(row) as u32, 1);
    }

    pub(super) fn wait(&self) -> Result<()> {
        self.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| anyhow!("GPU {}: {e}", self.info.name))?;
        self.check()
    }

    /// Copies `src` back to the host.
    pub(super) fn read(&self, src: &wgpu::Buffer, bytes: u64) -> Result<Vec<u8>> {
        let bytes = bytes.max(4).next_multiple_of(4);
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(src, 0, &staging, 0, bytes);
        self.queue.submit([enc.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        staging.map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = tx.send(r);
        });
        self.wait()?;
        rx.recv().context("readback callback lost")?.map_err(|e| anyhow!("GPU readback failed: {e}"))?;
        let data = staging.get_mapped_range(..).to_vec();
        staging.unmap();
        Ok(data)
    }
}

/// The probes live in the program of the smallest swarm; a user scheme's in its own program
/// (which holds its function).
pub(super) fn probe_shape(scheme: crate::model::scheme::Scheme) -> Shape {
    Shape { robots: 3, trials_per_group: 1, scheme }
}

/// A pipeline of the program compiled for `shape`.
pub(super) fn compute_pipeline(
    device: &wgpu::Device,
    shape: Shape,
    entry: &str,
    layout: Option<&wgpu::PipelineLayout>,
) -> wgpu::ComputePipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("swarmplc shaders"),
        source: wgpu::ShaderSource::Wgsl(shader::source(shape).into()),
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(entry),
        layout,
        module: &module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    })
}
