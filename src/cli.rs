//! The command line: one `Args` struct and one function per command; each parses what it was
//! given, calls the library and prints.

use crate::bench::{bench, bench_experiment, scheme_costs, write_cost_plot, BenchRow};
use crate::engine::gpu::{list_adapters, Gpu};
use crate::engine::{Backend, Engine, EngineRequest, DEFAULT_GPU_MEMORY_MIB};
use crate::error::InputError;
use crate::model::conceal::predict_after;
use crate::model::params::{Consts, SwarmParams};
use crate::model::real::{Precision, Real};
use crate::model::scheme::Scheme;
use crate::report::summary::DEFAULT_BOOTSTRAP;
use crate::report::tables::fmt_num;
use crate::run::output::write_atomic;
use crate::run::runner::{run_experiment, with_threads, RunOptions, RunRequest};
use crate::run::shard::Shard;
use crate::spec::{check_alpha, check_seed, check_trials, Experiment};
use anyhow::Result;
use clap::{Args, Parser, Subcommand};
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(name = "swarmplc", version, about = "Packet loss concealment experiments for robot swarm pattern formation")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Run an experiment (the embedded default without FILE) into results/<name>/.
    Run(RunArgs),
    /// A scheme's next value after the samples X (oldest first).
    Predict(PredictArgs),
    /// Every robot at every step of one trial and one (alpha, scheme) cell, as CSV.
    Trace(TraceArgs),
    /// Robot-steps per second on the paper configuration (n = 10, 210 steps, alpha = 0.2),
    /// for each batch size and engine.
    Bench(BenchArgs),
    /// Combines the shard folders of one experiment into the output of one unsharded run.
    Merge(MergeArgs),
    /// Rebuilds summary.csv and pairs.csv of a finished run from its trials.csv.
    Report(ReportArgs),
    /// Every GPU adapter wgpu can see, with the limits that matter here.
    Adapters,
    /// Runs the GPU and the CPU engine on the same trials and prints their agreement, check by
    /// check; exit code 1 when a check fails.
    Validate(ValidateArgs),
}

pub fn main(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run(a) => run(a),
        Command::Predict(a) => predict(a),
        Command::Trace(a) => trace(a),
        Command::Bench(a) => bench_command(a),
        Command::Merge(a) => merge(a),
        Command::Report(a) => report(a),
        Command::Adapters => adapters(),
        Command::Validate(a) => validate(a),
    }
}

#[derive(Args, Clone, Debug)]
pub struct GpuArgs {
    /// GPU adapter to use: a case-insensitive part of its name (see `swarmplc adapters`;
    /// WGPU_ADAPTER_NAME does the same, WGPU_BACKEND picks the API).
    #[arg(long)]
    adapter: Option<String>,
    /// GPU memory a chunk of trials may use, MiB.
    #[arg(long, default_value_t = DEFAULT_GPU_MEMORY_MIB)]
    gpu_memory: u64,
}

/// The most GPU memory a chunk may be given, MiB (1 TiB).
const MAX_GPU_MEMORY_MIB: u64 = 1 << 20;

impl GpuArgs {
    fn options(&self) -> Result<RunOptions, InputError> {
        let bytes =
            self.gpu_memory.checked_mul(1 << 20).filter(|_| (1..=MAX_GPU_MEMORY_MIB).contains(&self.gpu_memory));
        let Some(gpu_memory) = bytes else {
            return Err(InputError::new(format!(
                "--gpu-memory {} is out of range: allowed 1 ≤ MiB ≤ {MAX_GPU_MEMORY_MIB}",
                self.gpu_memory
            )));
        };
        Ok(RunOptions { adapter: self.adapter.clone(), gpu_memory, ..RunOptions::default() })
    }
}

/// Worker threads: 1 to 4 × the cores this process may use (more only thrash; far more
/// exhaust the system).
fn check_threads(threads: Option<usize>) -> Result<Option<usize>, InputError> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    match threads {
        Some(t) if t == 0 || t > 4 * cores => Err(InputError::new(format!(
            "--threads {t} is out of range: allowed 1 ≤ threads ≤ {} (4 × the {cores} cores available)",
            4 * cores
        ))),
        _ => Ok(threads),
    }
}

#[derive(Args)]
pub struct RunArgs {
    /// Experiment file (TOML); see experiments/.
    file: Option<PathBuf>,
    #[arg(long, value_enum)]
    backend: Option<Backend>,
    /// Number of trials (overrides the file).
    #[arg(long)]
    trials: Option<i128>,
    #[arg(long)]
    seed: Option<i128>,
    /// Output folder (default results/<experiment name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace an existing output folder.
    #[arg(long)]
    force: bool,
    /// No progress bar or notices.
    #[arg(long)]
    quiet: bool,
    #[arg(long, value_enum)]
    precision: Option<Precision>,
    /// Finish an interrupted run of the same command (its checkpointed chunks are kept).
    #[arg(long)]
    resume: bool,
    /// Run only shard K of N (trials ⌊K·T/N⌋ .. ⌊(K+1)·T/N⌋ − 1) into its own folder;
    /// `swarmplc merge` combines the shards.
    #[arg(long)]
    shard: Option<String>,
    /// Worker threads (default: every core). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Bootstrap resamples of the confidence intervals in summary.csv and pairs.csv.
    #[arg(long, default_value_t = DEFAULT_BOOTSTRAP)]
    bootstrap: usize,
    /// Trials per chunk (default: 256 on the CPU, what fits --gpu-memory on the GPU).
    /// Results do not depend on it.
    #[arg(long)]
    chunk: Option<u64>,
    #[command(flatten)]
    gpu: GpuArgs,
}

fn run(a: RunArgs) -> Result<()> {
    let mut exp = Experiment::load_or_default(a.file.as_deref())?;
    if let Some(t) = a.trials {
        exp.trials = check_trials(t)?;
    }
    if let Some(s) = a.seed {
        exp.seed = check_seed("--seed", s)?;
    }
    exp.backend = a.backend.unwrap_or(exp.backend);
    exp.precision = a.precision.unwrap_or(exp.precision);
    if a.chunk == Some(0) {
        return Err(InputError::new("--chunk 0 is not allowed: a chunk holds at least 1 trial").into());
    }
    let shard: Option<Shard> = a.shard.map(|s| s.parse().map_err(InputError::new)).transpose()?;
    let target = a.out.unwrap_or_else(|| match shard {
        Some(s) => exp.out_dir().with_file_name(format!("{}.shard-{}-of-{}", exp.name, s.index, s.count)),
        None => exp.out_dir(),
    });
    let opts = RunOptions {
        chunk: a.chunk,
        threads: check_threads(a.threads)?,
        quiet: a.quiet,
        bootstrap: a.bootstrap,
        ..a.gpu.options()?
    };
    let report =
        run_experiment(RunRequest { exp: &exp, target: &target, force: a.force, resume: a.resume, shard, opts })?;
    if !a.quiet {
        eprintln!(
            "wrote {}: {} trials, {:.3e} robot-steps in {:.2} s ({:.3e} robot-steps/s)",
            report.out.display(),
            exp.trials,
            report.robot_steps as f64,
            report.wall_s,
            report.robot_steps as f64 / report.wall_s
        );
    }
    Ok(())
}

#[derive(Args)]
pub struct PredictArgs {
    /// A scheme name, or "all".
    #[arg(long)]
    scheme: String,
    #[arg(long, value_enum, default_value = "f64")]
    precision: Precision,
    #[arg(required = true, allow_negative_numbers = true, value_parser = finite_number)]
    samples: Vec<f64>,
}

fn finite_number(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(format!("\"{s}\" is not a finite number")),
    }
}

fn predict(a: PredictArgs) -> Result<()> {
    let schemes: Vec<Scheme> = if a.scheme == "all" {
        Scheme::ALL.to_vec()
    } else {
        vec![a.scheme.parse().map_err(|e: String| InputError::new(format!("--scheme: {e}, or all")))?]
    };
    if schemes.len() == 1 && a.samples.len() < schemes[0].needs() {
        return Err(InputError::new(format!(
            "predict: scheme {} needs at least {} samples, got {}",
            schemes[0],
            schemes[0].needs(),
            a.samples.len()
        ))
        .into());
    }
    fn predict_in<R: Real>(scheme: Scheme, samples: &[f64]) -> String {
        let k = Consts::<R>::new(&SwarmParams::defaults(10));
        let xs: Vec<R> = samples.iter().map(|&x| R::c(x)).collect();
        fmt_num(predict_after(scheme, &xs, &k))
    }
    for s in schemes {
        let x = match a.precision {
            Precision::F32 => predict_in::<f32>(s, &a.samples),
            Precision::F64 => predict_in::<f64>(s, &a.samples),
        };
        println!("{s}\t{x}");
    }
    Ok(())
}

#[derive(Args)]
pub struct TraceArgs {
    file: Option<PathBuf>,
    #[arg(long)]
    trial: u64,
    #[arg(long)]
    alpha: f64,
    #[arg(long)]
    scheme: Scheme,
    #[arg(long)]
    out: PathBuf,
    /// Replace an existing file.
    #[arg(long)]
    force: bool,
    #[arg(long, value_enum)]
    precision: Option<Precision>,
    /// Also draw the formation at these steps (comma-separated) into FILE.snapshots.svg
    /// (FILE without its extension).
    #[arg(long, value_delimiter = ',')]
    snapshot: Vec<usize>,
}

/// Where `trace --out FILE --snapshot …` draws: FILE's stem with `.snapshots.svg`.
pub fn snapshot_path(out: &Path) -> PathBuf {
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "trace".into());
    out.with_file_name(format!("{stem}.snapshots.svg"))
}

fn trace(a: TraceArgs) -> Result<()> {
    let exp = Experiment::load_or_default(a.file.as_deref())?;
    if a.trial >= exp.trials {
        return Err(InputError::new(format!(
            "--trial {} is outside the experiment: allowed 0 ≤ trial < {} (its trials)",
            a.trial, exp.trials
        ))
        .into());
    }
    check_alpha("--alpha", a.alpha)?;
    let svg_path = (!a.snapshot.is_empty()).then(|| snapshot_path(&a.out));
    for path in std::iter::once(&a.out).chain(&svg_path) {
        if path.is_dir() {
            let msg = format!("{} is a folder: give --out a file path such as trace.csv", path.display());
            return Err(InputError::new(msg).into());
        }
        if path.exists() && !a.force {
            return Err(InputError::new(format!("{} exists: pass --force to replace it", path.display())).into());
        }
    }
    if let Some(&s) = a.snapshot.iter().find(|&&s| s > exp.swarm.steps) {
        return Err(InputError::new(format!(
            "--snapshot {s} is outside the run: allowed 0 ≤ step ≤ {}",
            exp.swarm.steps
        ))
        .into());
    }
    let p = a.precision.unwrap_or(exp.precision);
    let mut svg = None;
    write_atomic(&a.out, |w| {
        svg = crate::trace::write_trace(w, &exp, a.trial, a.alpha, a.scheme, p, &a.snapshot)?;
        Ok(())
    })?;
    match (svg, svg_path) {
        (Some(svg), Some(path)) => write_atomic(&path, |w| Ok(w.write_all(svg.as_bytes())?)),
        _ => Ok(()),
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchBackend {
    Cpu,
    Gpu,
    Both,
}

#[derive(Args)]
pub struct BenchArgs {
    #[arg(long, value_enum, default_value = "cpu")]
    backend: BenchBackend,
    /// Batch sizes, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "4096")]
    trials: Vec<i128>,
    #[arg(long, default_value = "eef")]
    scheme: Scheme,
    #[arg(long, value_enum, default_value = "f32")]
    precision: Precision,
    #[arg(long)]
    threads: Option<usize>,
    /// Repetitions; the best is printed.
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    /// Instead: what each scheme costs (ns per concealment and per arrival, memory per
    /// link) and its robot-steps per second on the CPU engine at the first --trials size.
    #[arg(long)]
    schemes: bool,
    /// With --schemes: a result folder whose summary.csv gives each scheme's accuracy;
    /// writes fig_cost_vs_accuracy.svg into it.
    #[arg(long, requires = "schemes")]
    accuracy: Option<PathBuf>,
    #[command(flatten)]
    gpu: GpuArgs,
}

fn bench_command(a: BenchArgs) -> Result<()> {
    let sizes: Vec<u64> = a.trials.into_iter().map(check_trials).collect::<Result<_, _>>()?;
    let opts = RunOptions { threads: check_threads(a.threads)?, ..a.gpu.options()? };
    if a.schemes {
        return bench_schemes(sizes[0], a.precision, &opts, a.repeat, a.accuracy.as_deref());
    }
    let mut engines = Vec::new();
    if a.backend != BenchBackend::Gpu {
        engines.push(Engine::Cpu);
    }
    if a.backend != BenchBackend::Cpu {
        let req = EngineRequest {
            backend: Backend::Gpu,
            gpu_unsupported: None,
            adapter: opts.adapter.clone(),
            precision: a.precision,
            quiet: true,
        };
        engines.push(Engine::open(&req)?);
    }
    for e in &engines {
        println!("{}: {}", e.name(), with_threads(opts.threads, || e.device())?);
    }
    println!(
        "scheme {}, {}, alpha 0.2, 10 robots, 210 steps; a trial is 2 runs (ideal twin + lossy); best of {}",
        a.scheme,
        a.precision.name(),
        a.repeat
    );
    println!(
        "{:>7} {:>6} {:>12} {:>9} {:>14} {:>9} {:>10} {:>11}",
        "trials", "engine", "robot-steps", "wall_s", "robot-steps/s", "upload_s", "compute_s", "readback_s"
    );
    for &n in &sizes {
        let exp = bench_experiment(n, a.scheme);
        let rows: Vec<BenchRow> =
            engines.iter().map(|e| bench(e, &exp, a.precision, &opts, a.repeat)).collect::<Result<_>>()?;
        for r in &rows {
            let gpu_split = if r.engine == "gpu" {
                format!("{:>9.4} {:>10.4} {:>11.4}", r.upload_s, r.compute_s, r.readback_s)
            } else {
                format!("{:>9} {:>10} {:>11}", "-", "-", "-")
            };
            println!(
                "{:>7} {:>6} {:>12.4e} {:>9.4} {:>14.4e} {}",
                r.trials,
                r.engine,
                r.robot_steps as f64,
                r.best_s,
                r.rate(),
                gpu_split
            );
        }
        if rows.len() == 2 {
            println!("{:>7} gpu/cpu rate ratio {:.3}", n, rows[1].rate() / rows[0].rate());
        }
    }
    Ok(())
}

/// `bench --schemes`: the cost table of BENCHMARKS.md.
fn bench_schemes(
    trials: u64,
    precision: Precision,
    opts: &RunOptions,
    repeat: usize,
    accuracy: Option<&Path>,
) -> Result<()> {
    if let Some(dir) = accuracy.filter(|d| !d.join("summary.csv").is_file()) {
        return Err(InputError::new(format!(
            "--accuracy {}: no summary.csv there; give a result folder of swarmplc run",
            dir.display()
        ))
        .into());
    }
    let costs = scheme_costs(20_000_000);
    println!(
        "per scheme, f32, one thread; robot-steps/s on the CPU engine, {trials} trials, alpha 0.2, best of {repeat}"
    );
    println!(
        "{:>7} {:>13} {:>12} {:>15} {:>14} {:>16}",
        "scheme", "ns/conceal", "ns/arrival", "words/link", "robot-steps/s", "ns/robot-step"
    );
    if let Some(dir) = accuracy {
        println!("wrote {}", write_cost_plot(dir, &costs)?.display());
    }
    for c in costs {
        let row = bench(&Engine::Cpu, &bench_experiment(trials, c.scheme), precision, opts, repeat)?;
        let threads = opts.threads.unwrap_or_else(rayon::current_num_threads);
        println!(
            "{:>7} {:>13.2} {:>12.2} {:>15} {:>14.4e} {:>16.1}",
            c.scheme.name(),
            c.ns_conceal,
            c.ns_arrival,
            c.words_per_link,
            row.rate(),
            1e9 * threads as f64 / row.rate()
        );
    }
    Ok(())
}

#[derive(Args)]
pub struct MergeArgs {
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    #[arg(long)]
    out: PathBuf,
    /// Replace an existing output folder.
    #[arg(long)]
    force: bool,
    #[arg(long, default_value_t = DEFAULT_BOOTSTRAP)]
    bootstrap: usize,
}

fn merge(a: MergeArgs) -> Result<()> {
    let done = crate::run::merge::merge(&a.dirs, &a.out, a.force, a.bootstrap)?;
    eprintln!("merged {} shards into {}", a.dirs.len(), done.display());
    Ok(())
}

#[derive(Args)]
pub struct ReportArgs {
    dir: PathBuf,
    #[arg(long, default_value_t = DEFAULT_BOOTSTRAP)]
    bootstrap: usize,
}

fn report(a: ReportArgs) -> Result<()> {
    crate::run::rebuild::rebuild(&a.dir, a.bootstrap)?;
    eprintln!("rebuilt {}/summary.csv and pairs.csv", a.dir.display());
    Ok(())
}

fn adapters() -> Result<()> {
    let all = list_adapters();
    if all.is_empty() {
        println!("no adapters found (for a software adapter: apt-get install mesa-vulkan-drivers libvulkan1)");
    }
    for a in all {
        println!("{}\n  backend {}, type {}, driver {} {}", a.name, a.backend, a.device_type, a.driver, a.driver_info);
        println!(
            "  max_storage_buffer_binding_size {} MiB, max_buffer_size {} MiB, max_compute_workgroups_per_dimension {}, max_storage_buffers_per_shader_stage {}",
            a.max_storage_buffer_binding_size >> 20,
            a.max_buffer_size >> 20,
            a.max_compute_workgroups_per_dimension,
            a.max_storage_buffers_per_shader_stage
        );
    }
    Ok(())
}

#[derive(Args)]
pub struct ValidateArgs {
    file: Option<PathBuf>,
    #[arg(long, default_value_t = 256)]
    trials: i128,
    #[command(flatten)]
    gpu: GpuArgs,
}

fn validate(a: ValidateArgs) -> Result<()> {
    let exp = Experiment::load_or_default(a.file.as_deref())?;
    let trials = check_trials(a.trials)?;
    let g = Gpu::open(a.gpu.adapter.as_deref(), false)
        .map_err(|e| InputError::new(format!("validate needs a GPU adapter: {e}")))?;
    let v = crate::validate::validate(&g, &exp, trials)?;
    println!("GPU {} against the CPU f32 engine, {} ({trials} trials)", v.device, exp.name);
    for c in &v.checks {
        println!("{}  {}: {}", if c.passed { "PASS" } else { "FAIL" }, c.name, c.detail);
    }
    println!("full-run agreement (l_alpha within 1e-3 at every step; reported, not a check):");
    for (cell, frac) in &v.full_run {
        println!("  {cell}: {:.1} % of trials", 100.0 * frac);
    }
    if v.passed() {
        Ok(())
    } else {
        Err(anyhow::anyhow!("validation failed: see the FAIL lines above"))
    }
}
