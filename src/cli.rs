//! The command line: parse, call the library, print.

use crate::bench::{bench_cpu, bench_experiment};
use crate::conceal::{predict_after, Scheme};
use crate::error::{input, InputError};
use crate::model::Consts;
use crate::output::write_atomic;
use crate::real::{fmt_num, Precision, Real};
use crate::runner::{run_experiment, RunOptions, DEFAULT_CHUNK};
use crate::spec::{check_alpha, check_trials, Backend, Experiment};
use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "swarmplc", version, about = "Packet loss concealment experiments for robot swarm pattern formation")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Run an experiment (the embedded default without FILE) into results/<name>/.
    Run {
        /// Experiment file (TOML); see experiments/.
        file: Option<PathBuf>,
        #[arg(long, value_enum)]
        backend: Option<Backend>,
        /// Number of trials (overrides the file).
        #[arg(long)]
        trials: Option<i128>,
        #[arg(long)]
        seed: Option<u64>,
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
        /// Worker threads (default: every core). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Trials per chunk. Results do not depend on it.
        #[arg(long, default_value_t = DEFAULT_CHUNK)]
        chunk: u64,
    },
    /// A scheme's next value after the samples X (oldest first).
    Predict {
        /// A scheme name, or "all".
        #[arg(long)]
        scheme: String,
        #[arg(long, value_enum, default_value = "f64")]
        precision: Precision,
        #[arg(required = true, allow_negative_numbers = true, value_parser = finite_number)]
        samples: Vec<f64>,
    },
    /// Every robot at every step of one trial and one (alpha, scheme) cell, as CSV.
    Trace {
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
    },
    /// Robot-steps per second on the paper configuration (n = 10, 210 steps, alpha = 0.2).
    Bench {
        #[arg(long, value_enum, default_value = "cpu")]
        backend: Backend,
        #[arg(long, default_value_t = 4096)]
        trials: i128,
        #[arg(long, default_value = "eef")]
        scheme: Scheme,
        #[arg(long, value_enum, default_value = "f32")]
        precision: Precision,
        #[arg(long)]
        threads: Option<usize>,
        /// Repetitions; the best and the median are printed.
        #[arg(long, default_value_t = 3)]
        repeat: usize,
    },
}

fn finite_number(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(format!("\"{s}\" is not a finite number")),
    }
}

pub fn main(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run { file, backend, trials, seed, out, force, quiet, precision, threads, chunk } => {
            let mut exp = Experiment::load_or_default(file.as_deref())?;
            if let Some(t) = trials {
                exp.trials = check_trials(t)?;
            }
            if let Some(s) = seed {
                exp.seed = s;
            }
            exp.backend = backend.unwrap_or(exp.backend);
            exp.precision = precision.unwrap_or(exp.precision);
            if chunk == 0 {
                return input("--chunk 0 is not allowed: a chunk holds at least 1 trial");
            }
            let target = out.unwrap_or_else(|| exp.out_dir());
            let opts = RunOptions { chunk, threads, quiet };
            let report = run_experiment(&exp, &target, force, &opts)?;
            if !quiet {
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
        Command::Predict { scheme, precision, samples } => {
            let schemes: Vec<Scheme> = if scheme == "all" {
                Scheme::ALL.to_vec()
            } else {
                vec![scheme.parse().map_err(|e: String| InputError(format!("--scheme: {e}, or all")))?]
            };
            if schemes.len() == 1 && samples.len() < schemes[0].needs() {
                return input(format!(
                    "predict: scheme {} needs at least {} samples, got {}",
                    schemes[0],
                    schemes[0].needs(),
                    samples.len()
                ));
            }
            for s in schemes {
                let x = match precision {
                    Precision::F32 => predict_in::<f32>(s, &samples),
                    Precision::F64 => predict_in::<f64>(s, &samples),
                };
                println!("{}\t{}", s, x);
            }
            Ok(())
        }
        Command::Trace { file, trial, alpha, scheme, out, force, precision } => {
            let exp = Experiment::load_or_default(file.as_deref())?;
            if trial >= exp.trials {
                return input(format!(
                    "--trial {trial} is outside the experiment: allowed 0 ≤ trial < {} (its trials)",
                    exp.trials
                ));
            }
            check_alpha("--alpha", alpha)?;
            if out.is_dir() {
                return input(format!("--out {} is a folder: give a file path such as trace.csv", out.display()));
            }
            if out.exists() && !force {
                return input(format!("--out {} exists: pass --force to replace it", out.display()));
            }
            let p = precision.unwrap_or(exp.precision);
            write_atomic(&out, |w| crate::trace::write_trace(w, &exp, trial, alpha, scheme, p))
        }
        Command::Bench { backend, trials, scheme, precision, threads, repeat } => {
            if backend == Backend::Gpu {
                crate::runner::choose_engine(backend, false)?;
            }
            let exp = bench_experiment(check_trials(trials)?, scheme);
            let r = bench_cpu(&exp, precision, threads, repeat)?;
            println!(
                "cpu {} {}: {} trials x {} robots x 210 steps x 2 runs = {:.4e} robot-steps, {} threads",
                precision.name(),
                scheme,
                exp.trials,
                exp.swarm.robots,
                r.robot_steps as f64,
                r.threads
            );
            let secs: Vec<String> = r.seconds.iter().map(|s| format!("{s:.3}")).collect();
            println!("  wall s per repetition: {}", secs.join(" "));
            println!("  robot-steps/s: best {:.4e}, median {:.4e}", r.best_rate(), r.median_rate());
            Ok(())
        }
    }
}

fn predict_in<R: Real>(scheme: Scheme, samples: &[f64]) -> String {
    let k = Consts::<R>::new(&crate::model::SwarmParams::defaults(10));
    let xs: Vec<R> = samples.iter().map(|&x| R::c(x)).collect();
    fmt_num(predict_after(scheme, &xs, &k))
}

