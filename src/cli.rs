//! The command line: one `Args` struct and one function per command; each parses what it was
//! given, calls the library and prints.
//!
//! The doc comments here are the `--help` text, where `<name>` is the usual placeholder, not
//! HTML.
#![allow(rustdoc::invalid_html_tags)]

use crate::bench::{
    bench, bench_experiment, bench_size, in_flight, scheme_costs, size_files, threads, trials_at, write_cost_plot,
    BenchRow, SizeRow, PAPER_ROBOTS, SIZE_FIGURE,
};
use crate::engine::gpu::{list_adapters, Gpu};
use crate::engine::{Backend, CpuEngine, Engine, EngineRequest, DEFAULT_GPU_MEMORY_MIB};
use crate::error::InputError;
use crate::model::conceal::predict_after;
use crate::model::params::{Consts, SwarmParams};
use crate::model::real::{fmt_num, Precision, Real};
use crate::model::scheme::Scheme;
use crate::report::plot::Look;
use crate::report::summary::MAX_BOOTSTRAP;
use crate::report::{Centre, ReportChoices, ReportOptions};
use crate::run::output::write_atomic;
use crate::run::runner::{run_experiment, with_threads, RunOptions, RunRequest};
use crate::run::shard::Shard;
use crate::spec::check::{check_alpha, check_seed, check_trials};
use crate::spec::document::{to_toml, Set};
use crate::spec::Experiment;
use anyhow::Result;
use clap::{Args, Parser, Subcommand};
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(
    name = "swarmplc",
    version,
    about = "Packet loss concealment experiments for robot swarm pattern formation",
    after_help = format!("Schemes: {}. Experiment files: experiments/; every key and default: swarmplc show.", Scheme::names())
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Run an experiment (the embedded default without FILE) into results/<name>/.
    Run(RunArgs),
    /// Print the resolved experiment (the embedded default without FILE) as an experiment file.
    Show(ShowArgs),
    /// A scheme's next value after the samples X (oldest first).
    Predict(PredictArgs),
    /// Every robot at every step of one trial and one (alpha, scheme) cell, as CSV.
    Trace(TraceArgs),
    /// Robot-steps per second on the paper configuration (n = 10, 210 steps, alpha = 0.2),
    /// for each batch size and engine.
    Bench(BenchArgs),
    /// Combines the shard folders of one experiment into the output of one unsharded run.
    Merge(MergeArgs),
    /// Rebuilds the statistics (summary.csv, pairs.csv), the figures and report.html of a
    /// finished run from its trials.csv and curves.csv.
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
        Command::Show(a) => show(a),
        Command::Predict(a) => predict(a),
        Command::Trace(a) => trace(a),
        Command::Bench(a) => bench_command(a),
        Command::Merge(a) => merge(a),
        Command::Report(a) => report(a),
        Command::Adapters => adapters(),
        Command::Validate(a) => validate(a),
    }
}

/// The experiment file and the keys the command line sets in it.
#[derive(Args, Clone, Debug)]
pub struct ExperimentArgs {
    /// Experiment file (TOML; see experiments/). Without one, the embedded default: α = 0.2 and
    /// 0.5, every scheme, 1000 trials.
    file: Option<PathBuf>,
    /// Set a key of the experiment file, as TOML (repeatable): --set swarm.robots=20,
    /// --set channel.alpha=[0.1,0.3], --set sweep.swarm.dt=[0.05,0.1], --set name=x.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<Set>,
}

impl ExperimentArgs {
    fn load(&self) -> Result<Experiment, InputError> {
        Experiment::load_or_default(self.file.as_deref(), &self.set)
    }
}

#[derive(Args, Clone, Debug)]
pub struct GpuArgs {
    /// GPU adapter to use: a case-insensitive part of its name (see `swarmplc adapters`;
    /// WGPU_ADAPTER_NAME does the same, WGPU_BACKEND picks the API). Default: the best one.
    #[arg(long)]
    adapter: Option<String>,
    /// GPU memory a chunk of trials may use, MiB (1 to 1048576).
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
    #[command(flatten)]
    experiment: ExperimentArgs,
    /// Engine: cpu, gpu (any adapter, software included), auto (a hardware GPU when there is
    /// one, else the CPU). Default: the file's, else auto.
    #[arg(long, value_enum)]
    backend: Option<Backend>,
    /// CPU engine: simd (trials in vector lanes) or reference (one trial at a time, the
    /// readable twin of MODEL.md). The same bytes either way.
    #[arg(long, value_enum, default_value = "simd")]
    engine: CpuEngine,
    /// Number of trials, 1 to 2^32. Default: the file's, else 1000.
    #[arg(long)]
    trials: Option<i128>,
    /// Seed of every random number, 0 to 2^63 − 1. Default: the file's, else 2015.
    #[arg(long)]
    seed: Option<i128>,
    /// Output folder. Default: results/<experiment name> (results/<name>.shard-K-of-N with
    /// --shard).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace an existing output folder (only a swarmplc result, or an empty folder).
    #[arg(long)]
    force: bool,
    /// No progress or notices on stderr.
    #[arg(long)]
    quiet: bool,
    /// Float type of the CPU engine (the GPU computes in f32). Default: the file's, else f32.
    #[arg(long, value_enum)]
    precision: Option<Precision>,
    /// Finish an interrupted run of the same command (its checkpointed chunks are kept).
    #[arg(long)]
    resume: bool,
    /// Run only shard K of N (trials ⌊K·T/N⌋ .. ⌊(K+1)·T/N⌋ − 1) into its own folder;
    /// `swarmplc merge` combines the shards.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// Worker threads, 1 to 4 × the cores. Default: every core. Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    #[command(flatten)]
    stats: StatsArgs,
    /// Trials per chunk, at least 1. Default: 256 on the CPU, what fits --gpu-memory on the GPU.
    /// Results do not depend on it.
    #[arg(long)]
    chunk: Option<u64>,
    #[command(flatten)]
    gpu: GpuArgs,
}

fn run(a: RunArgs) -> Result<()> {
    let mut exp = a.experiment.load()?;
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
    let threads = check_threads(a.threads)?;
    let opts = RunOptions {
        chunk: a.chunk,
        threads,
        quiet: a.quiet,
        report: a.stats.choices()?.over(ReportOptions::of(&exp)),
        cpu_engine: a.engine,
        ..a.gpu.options()?
    };
    let report =
        run_experiment(RunRequest { exp: &exp, target: &target, force: a.force, resume: a.resume, shard, opts })?;
    if report.reused && !a.quiet {
        eprintln!(
            "{} already holds this result whole (the same experiment and shard, every file as its manifest records): nothing was run; open {}",
            report.out.display(),
            report.out.join("report.html").display()
        );
    } else if !a.quiet {
        eprintln!(
            "wrote {}: {} trials, {:.3e} robot-steps simulated in {:.2} s ({:.3e} robot-steps/s), {:.2} s in all \
             with the statistics and figures; open {}",
            report.out.display(),
            exp.trials,
            report.robot_steps as f64,
            report.wall_s,
            report.robot_steps as f64 / report.wall_s,
            report.total_s,
            report.out.join("report.html").display()
        );
    }
    Ok(())
}

#[derive(Args)]
pub struct ShowArgs {
    #[command(flatten)]
    experiment: ExperimentArgs,
}

fn show(a: ShowArgs) -> Result<()> {
    print!("{}", to_toml(&a.experiment.load()?));
    Ok(())
}

#[derive(Args)]
pub struct PredictArgs {
    #[arg(long, help = format!("A scheme ({}, or one FILE defines), or \"all\"", Scheme::names()))]
    scheme: String,
    /// Float type of the prediction [default: the experiment file's precision, else f32, as
    /// a run's]; stderr says which.
    #[arg(long, value_enum)]
    precision: Option<Precision>,
    /// An experiment file first, where the scheme is one of its own (its swarm's dt and
    /// spacing are the program's); then the samples, oldest first (at least the scheme needs).
    #[arg(required = true, allow_negative_numbers = true, value_name = "[FILE] X")]
    values: Vec<String>,
}

fn finite_number(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(format!("\"{s}\" is not a finite number")),
    }
}

fn predict(a: PredictArgs) -> Result<()> {
    // A first value that is not a number is the experiment file.
    let (file, values) = match a.values.split_first() {
        Some((f, rest)) if f.parse::<f64>().is_err() => (Some(Path::new(f)), rest),
        _ => (None, &a.values[..]),
    };
    let exp = file.map(|f| Experiment::load(f, &[])).transpose()?;
    let samples: Vec<f64> =
        values.iter().map(|v| finite_number(v)).collect::<Result<_, _>>().map_err(InputError::new)?;
    if samples.is_empty() {
        return Err(InputError::new("predict: give the samples after the experiment file").into());
    }
    let swarm = exp.as_ref().map_or_else(|| SwarmParams::defaults(10), |e| e.swarm.clone());
    // The precision a run of the same experiment computes in, unless told otherwise.
    let precision = a.precision.unwrap_or_else(|| exp.as_ref().map_or(Precision::F32, |e| e.precision));
    let schemes: Vec<Scheme> = match (&exp, a.scheme.as_str()) {
        (None, "all") => Scheme::ALL.to_vec(),
        (Some(e), "all") => Scheme::ALL.iter().chain(&e.definitions).copied().collect(),
        (Some(e), name) => vec![e.scheme_named("--scheme", name)?],
        (None, name) => vec![name.parse().map_err(|e: String| {
            InputError::new(format!("--scheme: {e}, or all (a scheme of your own: give its experiment file first)"))
        })?],
    };
    if schemes.len() == 1 && samples.len() < schemes[0].needs() {
        return Err(InputError::new(format!(
            "predict: scheme {} needs at least {} samples, got {}",
            schemes[0],
            schemes[0].needs(),
            samples.len()
        ))
        .into());
    }
    if let Some(x) = samples.iter().find(|x| precision == Precision::F32 && x.abs() > f32::MAX as f64) {
        return Err(InputError::new(format!(
            "predict: sample {x:e} is outside f32's range (|x| ≤ {:e}): give --precision f64, or a smaller sample",
            f32::MAX
        ))
        .into());
    }
    fn predict_in<R: Real>(scheme: Scheme, swarm: &SwarmParams, samples: &[f64]) -> String {
        let k = Consts::<R>::new(swarm);
        let xs: Vec<R> = samples.iter().map(|&x| R::c(x)).collect();
        fmt_num(predict_after(scheme, &xs, &k))
    }
    eprintln!(
        "predict: in {}{}",
        precision.name(),
        if a.precision.is_some() { "" } else { " (a run's precision; --precision f32|f64 to choose)" }
    );
    for s in schemes {
        let x = match precision {
            Precision::F32 => predict_in::<f32>(s, &swarm, &samples),
            Precision::F64 => predict_in::<f64>(s, &swarm, &samples),
        };
        println!("{s}\t{x}");
    }
    Ok(())
}

#[derive(Args)]
pub struct TraceArgs {
    #[command(flatten)]
    experiment: ExperimentArgs,
    /// The trial, 0 to the experiment's trials − 1.
    #[arg(long)]
    trial: u64,
    /// Loss probability, 0 to 1 (any, not only the experiment's).
    #[arg(long)]
    alpha: f64,
    /// The concealment scheme of the lossy run: built-in, or one the experiment file defines.
    #[arg(long)]
    scheme: String,
    /// The sweep point, as `swarmplc show` numbers them (0: the first combination).
    #[arg(long, default_value_t = 0)]
    point: usize,
    /// The CSV file to write, or - for standard output.
    #[arg(long)]
    out: PathBuf,
    /// Replace existing files (regular files only: never a link, a device or a FIFO).
    #[arg(long)]
    force: bool,
    /// Float type. Default: the experiment's.
    #[arg(long, value_enum)]
    precision: Option<Precision>,
    /// Also draw the formation at these steps (comma-separated) into FILE.snapshots.svg and
    /// .png (FILE without its extension).
    #[arg(long, value_delimiter = ',')]
    snapshot: Vec<usize>,
    /// Also write FILE.html: a self-contained page that plays the trial (the lossless twin and
    /// the lossy swarm at every step, links of lost packets dashed, l_α(t)), with a slider.
    #[arg(long, value_name = "FILE.html")]
    animate: Option<PathBuf>,
}

/// Refuses a file `trace` may not write: a folder, anything but a regular file (a link, a
/// device such as /dev/null, a FIFO; --force included), or a file that exists without --force.
fn check_file_target(path: &Path, force: bool) -> Result<(), InputError> {
    let Ok(m) = path.symlink_metadata() else { return Ok(()) };
    let p = path.display();
    if m.is_dir() {
        return Err(InputError::new(format!("{p} is a folder: give --out a file path such as trace.csv")));
    }
    if !m.is_file() {
        return Err(InputError::new(format!(
            "{p} is not a regular file (a link, device or FIFO): trace replaces only regular files, --force included; give another path, or --out - for standard output"
        )));
    }
    if !force {
        return Err(InputError::new(format!("{p} exists: pass --force to replace it")));
    }
    Ok(())
}

/// Where `trace --out FILE --snapshot …` draws: FILE's stem with `.snapshots.svg` and `.png`.
fn snapshot_paths(out: &Path) -> [PathBuf; 2] {
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "trace".into());
    ["svg", "png"].map(|ext| out.with_file_name(format!("{stem}.snapshots.{ext}")))
}

fn trace(a: TraceArgs) -> Result<()> {
    let exp = a.experiment.load()?;
    if a.trial >= exp.trials {
        return Err(InputError::new(format!(
            "--trial {} is outside the experiment: allowed 0 ≤ trial < {} (its trials)",
            a.trial, exp.trials
        ))
        .into());
    }
    if a.point >= exp.points.len() {
        return Err(InputError::new(format!(
            "--point {} is outside the experiment: allowed 0 ≤ point < {} (its sweep points)",
            a.point,
            exp.points.len()
        ))
        .into());
    }
    check_alpha("--alpha", a.alpha)?;
    let to_stdout = a.out.as_os_str() == "-";
    if to_stdout && !a.snapshot.is_empty() {
        let msg = "--snapshot draws into files named after --out: give --out a file path, not -";
        return Err(InputError::new(msg).into());
    }
    let drawings = if a.snapshot.is_empty() { Vec::new() } else { snapshot_paths(&a.out).to_vec() };
    if a.animate.as_ref().is_some_and(|p| *p == a.out || drawings.contains(p)) {
        return Err(InputError::new("--animate: give a file of its own, not --out's or a snapshot's").into());
    }
    for path in std::iter::once(&a.out).filter(|_| !to_stdout).chain(&drawings).chain(&a.animate) {
        check_file_target(path, a.force)?;
    }
    let steps = exp.points[a.point].swarm.steps;
    if let Some(&s) = a.snapshot.iter().find(|&&s| s > steps) {
        return Err(InputError::new(format!("--snapshot {s} is outside the run: allowed 0 ≤ step ≤ {steps}")).into());
    }
    let p = a.precision.unwrap_or(exp.precision);
    let mut drawn = crate::trace::Drawings::default();
    let scheme = exp.scheme_named("--scheme", &a.scheme)?;
    let request = crate::trace::TraceRequest { exp: &exp, point: a.point, trial: a.trial, alpha: a.alpha, scheme };
    let animate = a.animate.is_some();
    if to_stdout {
        let mut w = std::io::BufWriter::new(std::io::stdout().lock());
        drawn = crate::trace::write_trace(&mut w, &request, p, &[], animate)?;
        std::io::Write::flush(&mut w)?;
    } else {
        write_atomic(&a.out, |w| {
            drawn = crate::trace::write_trace(w, &request, p, &a.snapshot, animate)?;
            Ok(())
        })?;
    }
    if let (Some(page), Some(path)) = (drawn.animation, &a.animate) {
        write_atomic(path, |w| Ok(w.write_all(page.as_bytes())?))?;
    }
    if let (Some(svg), [svg_path, png_path]) = (drawn.snapshots, drawings.as_slice()) {
        let png = crate::report::render::png(&svg, Look::Screen)?;
        write_atomic(svg_path, |w| Ok(w.write_all(svg.as_bytes())?))?;
        write_atomic(png_path, |w| Ok(w.write_all(&png)?))?;
    }
    Ok(())
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchBackend {
    Cpu,
    Gpu,
    Both,
}

#[derive(Args)]
pub struct BenchArgs {
    /// Engines to time, side by side: cpu (the simd and the reference engine), gpu, or both.
    #[arg(long, value_enum, default_value = "cpu")]
    backend: BenchBackend,
    /// Batch sizes, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "4096")]
    trials: Vec<i128>,
    /// The lossy cell's schemes, comma-separated, each timed in the same run (the second and
    /// later against the first): built-in, or defined in --file.
    #[arg(long, value_delimiter = ',', default_value = "eef")]
    scheme: Vec<String>,
    /// An experiment file whose [scheme.NAME] tables define the schemes --scheme may name.
    #[arg(long)]
    file: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "f32")]
    precision: Precision,
    /// Worker threads of the CPU engine, 1 to 4 × the cores. Default: every core.
    #[arg(long)]
    threads: Option<usize>,
    /// Repetitions, 1 to 1000; the best is printed.
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    /// Instead: what each scheme costs (ns per concealment and per arrival, memory per
    /// link) and its robot-steps per second on the simd CPU engine at the first --trials size.
    #[arg(long)]
    schemes: bool,
    /// With --schemes: a result folder whose summary.csv gives each scheme's accuracy;
    /// writes fig_cost_vs_accuracy.svg into it.
    #[arg(long, requires = "schemes")]
    accuracy: Option<PathBuf>,
    /// Instead: cost against swarm size, at these robot counts (comma-separated, 3 to 1024):
    /// robot-steps/s, ns per link update and memory per trial of each engine. The first
    /// --trials size is the trials at n = 10; other sizes run as many link updates (trials
    /// ∝ 1/n², at least one block per thread).
    #[arg(long, value_delimiter = ',', conflicts_with = "schemes")]
    robots: Vec<i128>,
    /// With --robots: a folder to write cost_vs_robots.csv and fig_cost_vs_robots (SVG, PNG,
    /// PDF) into (created if missing; files of those names there are replaced).
    #[arg(long, requires = "robots")]
    out: Option<PathBuf>,
    #[command(flatten)]
    gpu: GpuArgs,
}

fn bench_command(a: BenchArgs) -> Result<()> {
    let sizes: Vec<u64> = a.trials.into_iter().map(check_trials).collect::<Result<_, _>>()?;
    crate::spec::check::int_in("--repeat", a.repeat as i128, 1, 1000)?;
    let opts = RunOptions { threads: check_threads(a.threads)?, ..a.gpu.options()? };
    let robots: Vec<usize> = a
        .robots
        .iter()
        .map(|&n| crate::spec::check::int_in("--robots", n, 3, 1024).map(|n| n as usize))
        .collect::<Result<_, _>>()?;
    if a.schemes {
        return bench_schemes(sizes[0], a.precision, &opts, a.repeat, a.accuracy.as_deref());
    }
    let mut engines = Vec::new();
    if a.backend != BenchBackend::Gpu {
        engines.extend([Engine::Cpu(CpuEngine::Simd), Engine::Cpu(CpuEngine::Reference)]);
    }
    if a.backend != BenchBackend::Cpu {
        let req = EngineRequest {
            backend: Backend::Gpu,
            adapter: opts.adapter.clone(),
            precision: a.precision,
            cpu: CpuEngine::default(),
            quiet: true,
        };
        engines.push(Engine::open(&req)?);
    }
    for e in &engines {
        let how = match e {
            Engine::Cpu(c) => format!(", {}", c.describe(a.precision)),
            Engine::Gpu(_) => String::new(),
        };
        println!("{}: {}{how}", e.label(), with_threads(opts.threads, || e.device())?);
    }
    let file = a.file.as_deref().map(|f| Experiment::load(f, &[])).transpose()?;
    let schemes: Vec<Scheme> = a
        .scheme
        .iter()
        .map(|name| match &file {
            Some(e) => e.scheme_named("--scheme", name),
            None => name.parse().map_err(|e: String| {
                InputError::new(format!("--scheme: {e} (a scheme of your own: give --file, its experiment file)"))
            }),
        })
        .collect::<Result<_, _>>()?;
    if !robots.is_empty() {
        return bench_robots(&engines, &robots, sizes[0], schemes[0], a.precision, &opts, a.repeat, a.out.as_deref());
    }
    println!(
        "scheme {}, {}, alpha 0.2, 10 robots, 210 steps; a trial is 2 runs (ideal twin + lossy); best of {}",
        schemes.iter().map(|s| s.name()).collect::<Vec<_>>().join(", "),
        a.precision.name(),
        a.repeat
    );
    if let Some(Engine::Gpu(g)) = engines.iter().find(|e| matches!(e, Engine::Gpu(_))) {
        println!("GPU {}: kernel_s by {}", g.describe(), g.timer());
    }
    println!(
        "{:>7} {:>9} {:>12} {:>9} {:>14} {:>9} {:>10} {:>11} {:>10} scheme",
        "trials", "engine", "robot-steps", "wall_s", "robot-steps/s", "upload_s", "compute_s", "readback_s", "kernel_s"
    );
    for &n in &sizes {
        let mut first: Vec<BenchRow> = Vec::new();
        for (k, &scheme) in schemes.iter().enumerate() {
            let exp = bench_experiment(n, scheme, PAPER_ROBOTS);
            let rows: Vec<BenchRow> =
                engines.iter().map(|e| bench(e, &exp, a.precision, &opts, a.repeat)).collect::<Result<_>>()?;
            print_bench_rows(n, scheme, &rows);
            if k == 0 {
                first = rows;
            } else {
                for (r, f) in rows.iter().zip(&first) {
                    println!("{:>7} {} {scheme}/{} rate ratio {:.3}", n, r.engine, schemes[0], r.rate() / f.rate());
                }
            }
        }
    }
    Ok(())
}

/// A batch size's rows of `bench`, then each engine's rate against the first's.
fn print_bench_rows(n: u64, scheme: Scheme, rows: &[BenchRow]) {
    for r in rows {
        let gpu_split = if r.engine == "gpu" {
            let kernel = r.kernel_s.map_or("-".to_string(), |k| format!("{k:.4}"));
            format!("{:>9.4} {:>10.4} {:>11.4} {:>10}", r.upload_s, r.compute_s, r.readback_s, kernel)
        } else {
            format!("{:>9} {:>10} {:>11} {:>10}", "-", "-", "-", "-")
        };
        println!(
            "{:>7} {:>9} {:>12.4e} {:>9.4} {:>14.4e} {} {scheme}",
            r.trials,
            r.engine,
            r.robot_steps as f64,
            r.best_s,
            r.rate(),
            gpu_split
        );
    }
    // Ratios of rates measured side by side, against the first engine (simd, or the GPU alone).
    for r in &rows[1..] {
        println!("{:>7} {}/{} rate ratio {:.3}", n, r.engine, rows[0].engine, r.rate() / rows[0].rate());
    }
}

/// `bench --robots`: each engine at each swarm size, side by side; the table and figure into
/// `out` when given.
#[allow(clippy::too_many_arguments)]
fn bench_robots(
    engines: &[Engine],
    robots: &[usize],
    trials: u64,
    scheme: crate::model::scheme::Scheme,
    precision: Precision,
    opts: &RunOptions,
    repeat: usize,
    out: Option<&Path>,
) -> Result<()> {
    let widest = engines.iter().map(|e| in_flight(e, precision, opts)).max().unwrap_or(1);
    println!(
        "scheme {scheme}, {}, alpha 0.2, 210 steps; {trials} trials at n = {PAPER_ROBOTS}, as many link updates at every n; best of {repeat}",
        precision.name()
    );
    println!(
        "{:>6} {:>7} {:>9} {:>12} {:>9} {:>14} {:>8} {:>9} {:>10}",
        "robots", "trials", "engine", "robot-steps", "wall_s", "robot-steps/s", "ns/link", "peak_MiB", "MiB/trial"
    );
    let mut rows: Vec<SizeRow> = Vec::new();
    for &n in robots {
        let exp = bench_experiment(trials_at(trials, n, widest), scheme, n);
        for e in engines {
            let r = bench_size(e, &exp, n, precision, opts, repeat)?;
            let mib = |b: Option<f64>| b.map_or("-".to_string(), |b| format!("{:.2}", b / 1048576.0));
            println!(
                "{:>6} {:>7} {:>9} {:>12.4e} {:>9.4} {:>14.4e} {:>8.3} {:>9} {:>10}",
                n,
                r.row.trials,
                r.row.engine,
                r.row.robot_steps as f64,
                r.row.best_s,
                r.row.rate(),
                r.ns_per_link(),
                mib(r.peak_bytes.map(|b| b as f64)),
                mib(r.bytes_per_trial())
            );
            rows.push(r);
        }
    }
    if let Some(dir) = out {
        std::fs::create_dir_all(dir).map_err(|e| InputError::new(format!("--out {}: {e}", dir.display())))?;
        let note = format!(
            "{scheme} at alpha 0.2, {}, {} threads on {}; memory: the most heap a run held, over the trials it ran at once.",
            precision.name(),
            threads(opts),
            crate::engine::cpu_name()
        );
        crate::run::output::write_files(dir, &size_files(&rows, &note)?)?;
        println!("wrote {}", dir.join(format!("{SIZE_FIGURE}.svg")).display());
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
        "per scheme, f32, one thread; robot-steps/s on the simd CPU engine, {trials} trials, alpha 0.2, best of {repeat}"
    );
    println!(
        "{:>7} {:>13} {:>12} {:>15} {:>14} {:>16}",
        "scheme", "ns/conceal", "ns/arrival", "words/link", "robot-steps/s", "ns/robot-step"
    );
    if let Some(dir) = accuracy {
        println!("wrote {}", write_cost_plot(dir, &costs)?.display());
    }
    for c in costs {
        let row = bench(
            &Engine::Cpu(CpuEngine::Simd),
            &bench_experiment(trials, c.scheme, PAPER_ROBOTS),
            precision,
            opts,
            repeat,
        )?;
        let threads = threads(opts);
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
    /// The shard folders (results/NAME.shard-K-of-N), in any order.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// The merged result folder.
    #[arg(long)]
    out: PathBuf,
    /// Replace an existing output folder (only a swarmplc result, or an empty folder).
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    stats: StatsArgs,
}

fn merge(a: MergeArgs) -> Result<()> {
    let done = crate::run::merge::merge(&a.dirs, &a.out, a.force, a.stats.choices()?)?;
    eprintln!("merged {} shards into {}; open {}", a.dirs.len(), done.display(), done.join("report.html").display());
    Ok(())
}

#[derive(Args)]
pub struct ReportArgs {
    /// A finished result folder.
    dir: PathBuf,
    #[command(flatten)]
    stats: StatsArgs,
}

/// How the statistics and figures are made (run, merge, report). Each defaults to what the
/// folder was made with (report, merge) or the experiment file's `[report]` (run).
#[derive(Args)]
pub struct StatsArgs {
    /// Bootstrap resamples of the intervals in summary.csv and pairs.csv, 0 to 100000 (0: no
    /// intervals). Default: 2000.
    #[arg(long)]
    bootstrap: Option<u64>,
    /// The centre the α and sweep figures draw, with its bootstrap interval. Default: iqm.
    #[arg(long, value_enum)]
    centre: Option<Centre>,
    /// Figures for a screen, or sized for an IEEE two-column paper (3.5 in panels, text of
    /// 7 pt or more, no titles, PNG at 300 dpi). Default: screen.
    #[arg(long, value_enum)]
    figures: Option<Look>,
}

impl StatsArgs {
    fn choices(&self) -> Result<ReportChoices, InputError> {
        if let Some(b) = self.bootstrap.filter(|&b| b > MAX_BOOTSTRAP as u64) {
            return Err(InputError::new(format!(
                "--bootstrap {b} is out of range: allowed 0 ≤ resamples ≤ {MAX_BOOTSTRAP} (0: no intervals)"
            )));
        }
        Ok(ReportChoices { bootstrap: self.bootstrap.map(|b| b as usize), centre: self.centre, look: self.figures })
    }
}

fn report(a: ReportArgs) -> Result<()> {
    crate::run::rebuild::rebuild(&a.dir, a.stats.choices()?)?;
    eprintln!(
        "rebuilt the statistics, figures and report of {}; open {}",
        a.dir.display(),
        a.dir.join("report.html").display()
    );
    Ok(())
}

fn adapters() -> Result<()> {
    crate::engine::gpu::check_backend_env().map_err(|e| InputError::new(e.to_string()))?;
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
        println!(
            "  max_compute_invocations_per_workgroup {}, max_compute_workgroup_storage_size {} bytes, timestamp queries {}",
            a.max_compute_invocations_per_workgroup,
            a.max_compute_workgroup_storage_size,
            if a.timestamp_query { "yes" } else { "no" }
        );
    }
    Ok(())
}

#[derive(Args)]
pub struct ValidateArgs {
    #[command(flatten)]
    experiment: ExperimentArgs,
    /// Trials to compare, 1 to 4096 (every trial of both engines is held at once).
    #[arg(long, default_value_t = 256)]
    trials: i128,
    #[command(flatten)]
    gpu: GpuArgs,
}

fn validate(a: ValidateArgs) -> Result<()> {
    let exp = a.experiment.load()?;
    let most = crate::validate::MAX_TRIALS;
    let trials = crate::spec::check::int_in("--trials", a.trials, 1, most.into())? as u64;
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
