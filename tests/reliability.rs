//! What docs/guarantees.md promises, one test per class of the second red team: `--force`
//! touches only what a manifest lists, nothing finished is stranded at the end, links are
//! followed or refused, reads are bounded, state files are hashed or cross-checked, `report`
//! swaps whole, a late signal is honoured, a complete rerun is a no-op, bounds, words, a trace
//! that marks the freeze, and a panic that ends the process.

mod common;
use common::{bin, first_error_line, stderr, stdout, swarmplc, trials_of};

use std::fs;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};
use swarmplc::run::integrity::verify;
use swarmplc::run::rebuild::read_manifest;

const SWEEP: &str =
    "name = \"sw\"\ntrials = 12\nschemes = [\"zoh\", \"linear\", \"eef\"]\n[channel]\nalpha = [0.2, 0.9]\n";

fn setup() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("sw.toml"), SWEEP).unwrap();
    dir
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", stderr(o));
}

/// Exit 2 with one error line that says every one of `words`.
fn refused(o: &Output, words: &[&str]) {
    let line = first_error_line(o);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(o));
    for w in words {
        assert!(line.contains(w), "{line:?} should say {w:?}");
    }
    assert_eq!(stderr(o).lines().filter(|l| l.starts_with("error")).count(), 1, "one line: {}", stderr(o));
}

fn run(d: &Path, out: &str, extra: &[&str]) -> Output {
    let mut args = vec!["run", "sw.toml", "--quiet", "--backend", "cpu", "--out", out];
    args.extend(extra);
    swarmplc(d, &args)
}

/// A run into `out` in chunks of 4 trials that fails after chunk `k`, keeping its checkpoint.
fn fail_after_chunk(d: &Path, out: &str, k: usize) {
    let o = bin()
        .current_dir(d)
        .args(["run", "sw.toml", "--quiet", "--backend", "cpu", "--chunk", "4", "--out", out])
        .env("SWARMPLC_FAULT_AFTER_CHUNK", k.to_string())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
}

/// Every file of the result folder `dir` is as its manifest records.
fn whole(dir: &Path) {
    let m = read_manifest(dir).unwrap();
    let names: Vec<&str> = m.files.iter().map(|r| r.name.as_str()).collect();
    verify(dir, &m.files, &names, "its manifest").unwrap();
}

#[test]
fn force_replaces_only_what_the_manifest_lists() {
    let dir = setup();
    let d = dir.path();
    ok(&run(d, "r", &[]));
    for mine in [".git", "fig_drafts"] {
        fs::create_dir(d.join("r").join(mine)).unwrap();
        fs::write(d.join("r").join(mine).join("keep"), "mine").unwrap();
        refused(&run(d, "r", &["--force"]), &[mine, "its manifest.json does not list"]);
        assert_eq!(fs::read_to_string(d.join("r").join(mine).join("keep")).unwrap(), "mine");
        fs::remove_dir_all(d.join("r").join(mine)).unwrap();
    }
    fs::write(d.join("r/notes.txt"), "mine").unwrap();
    refused(&run(d, "r", &["--force"]), &["notes.txt"]);
    fs::remove_file(d.join("r/notes.txt")).unwrap();
    ok(&run(d, "r", &["--force", "--seed", "7"]));
    assert_eq!(read_manifest(&d.join("r")).unwrap().seed, 7);
}

#[test]
fn what_fails_at_the_end_is_refused_at_the_start_or_kept_for_resume() {
    let dir = setup();
    let d = dir.path();
    std::os::unix::fs::symlink("nowhere", d.join("dangling")).unwrap();
    refused(&run(d, "dangling", &[]), &["dangling is a symbolic link to nowhere, which does not exist"]);
    // `.NAME.lock` fits in 255 bytes, `.NAME.old-PID` never does.
    let long = "x".repeat(249);
    let o = run(d, &long, &[]);
    refused(&o, &["beside it", "shorter"]);
    assert!(!d.join(format!(".{long}.partial")).exists());
    // A folder that appears while the run works is not replaced: the run says so and keeps
    // every trial for --resume, which then runs none again.
    let long_exp = "name = \"long\"\ntrials = 6000\nschemes = [\"eef\", \"ekf\"]\n[channel]\nalpha = [0.2]\n";
    fs::write(d.join("long.toml"), long_exp).unwrap();
    let child = bin()
        .current_dir(d)
        .args(["run", "long.toml", "--quiet", "--backend", "cpu", "--chunk", "20", "--out", "late"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !d.join(".late.partial/checkpoint.json").exists() {
        assert!(start.elapsed() < Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(5));
    }
    fs::create_dir(d.join("late")).unwrap();
    fs::write(d.join("late/thesis.tex"), "mine").unwrap();
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--resume") && stderr(&o).contains("thesis.tex"), "{}", stderr(&o));
    assert_eq!(fs::read_to_string(d.join("late/thesis.tex")).unwrap(), "mine");
    fs::rename(d.join("late"), d.join("thesis")).unwrap();
    let o = swarmplc(d, &["run", "long.toml", "--quiet", "--backend", "cpu", "--out", "late", "--resume"]);
    ok(&o);
    let m = read_manifest(&d.join("late")).unwrap();
    match m.origin {
        swarmplc::run::manifest::Origin::Run { resumed_at_trial, robot_steps, .. } => {
            assert_eq!((resumed_at_trial, robot_steps), (Some(6000), 0), "no trial rerun")
        }
        _ => panic!("a run"),
    }
    ok(&swarmplc(d, &["run", "long.toml", "--quiet", "--backend", "cpu", "--out", "clean"]));
    assert_eq!(fs::read(d.join("late/trials.csv")).unwrap(), fs::read(d.join("clean/trials.csv")).unwrap());
    assert!(!d.join("late/checkpoint.json").exists());
}

#[test]
fn links_are_followed_to_a_result_and_never_replaced() {
    let dir = setup();
    let d = dir.path();
    ok(&run(d, "r", &[]));
    std::os::unix::fs::symlink("r", d.join("latest")).unwrap();
    ok(&run(d, "latest", &["--force", "--seed", "9"]));
    assert!(fs::symlink_metadata(d.join("latest")).unwrap().file_type().is_symlink(), "still a link");
    assert_eq!(read_manifest(&d.join("r")).unwrap().seed, 9, "the result behind the link is new");
    let trace = ["trace", "sw.toml", "--trial", "0", "--alpha", "0.2", "--scheme", "eef"];
    std::os::unix::fs::symlink("sw.toml", d.join("t.csv")).unwrap();
    for out in ["t.csv", "/dev/null"] {
        let o = swarmplc(d, &[&trace[..], &["--out", out, "--force"]].concat());
        refused(&o, &["is not a regular file"]);
    }
    assert_eq!(fs::read_to_string(d.join("sw.toml")).unwrap(), SWEEP);
    let o = swarmplc(d, &[&trace[..], &["--out", "-"]].concat());
    ok(&o);
    let text = stdout(&o);
    assert!(text.starts_with("step,robot,x_ideal,y_ideal,x_lossy,y_lossy,n1,n2,frozen\n"), "{}", &text[..80]);
    assert_eq!(text.lines().count(), 1 + 211 * 10);
}

#[test]
fn reads_are_bounded_and_refuse_what_is_not_a_file() {
    let dir = setup();
    let d = dir.path();
    let fifo = d.join("fifo.toml");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a valid path; mkfifo only creates the node.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    for file in ["fifo.toml", "/dev/zero"] {
        let start = Instant::now();
        refused(&swarmplc(d, &["show", file]), &[file, "not a regular file"]);
        assert!(start.elapsed() < Duration::from_secs(5));
    }
    fs::write(d.join("big.toml"), "#".repeat(5 << 20)).unwrap();
    refused(
        &swarmplc(d, &["show", "big.toml"]),
        &["big.toml is larger than 4 MiB, the most an experiment file may be"],
    );
    // A checkpoint replaced by a FIFO.
    fail_after_chunk(d, "f", 1);
    fs::remove_file(d.join(".f.partial/checkpoint.json")).unwrap();
    let c = std::ffi::CString::new(d.join(".f.partial/checkpoint.json").to_str().unwrap()).unwrap();
    // SAFETY: as above.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    refused(&run(d, "f", &["--resume"]), &["checkpoint.json is not a regular file"]);
}

#[test]
fn state_files_are_hashed_or_cross_checked() {
    let dir = setup();
    let d = dir.path();
    fail_after_chunk(d, "c", 2);
    // One digit of an aggregate, the same size.
    let path = d.join(".c.partial/checkpoint.json");
    let text = fs::read_to_string(&path).unwrap();
    let at = text.find("\"curves\"").unwrap()
        + text[text.find("\"curves\"").unwrap()..].find(|c: char| c.is_ascii_digit() && c != '0').unwrap();
    let mut bytes = text.into_bytes();
    bytes[at] = if bytes[at] == b'9' { b'8' } else { bytes[at] + 1 };
    fs::write(&path, &bytes).unwrap();
    refused(&run(d, "c", &["--chunk", "4", "--resume"]), &["checkpoint.json changed after it was written"]);
    // The manifest's experiment edited: report and merge read it only with its accumulators.
    ok(&run(d, "r", &[]));
    let m = d.join("r/manifest.json");
    let text = fs::read_to_string(&m).unwrap();
    assert!(text.contains("\"dt\": 0.1"));
    fs::write(&m, text.replacen("\"dt\": 0.1", "\"dt\": 0.4", 1)).unwrap();
    refused(&swarmplc(d, &["report", "r"]), &["manifest.json disagrees with accumulators.json", "swarm.dt"]);
}

#[test]
fn report_replaces_the_folder_whole_and_keeps_the_users_files() {
    let dir = setup();
    let d = dir.path();
    ok(&run(d, "r", &["--bootstrap", "0"]));
    fs::write(d.join("r/notes.txt"), "mine").unwrap();
    // A report killed part way (here at once, or late: either way the folder must be whole).
    for delay_ms in [30, 150, 400] {
        let mut child =
            bin().current_dir(d).args(["report", "r", "--bootstrap", "3000"]).stderr(Stdio::null()).spawn().unwrap();
        std::thread::sleep(Duration::from_millis(delay_ms));
        let _ = child.kill();
        let _ = child.wait();
        whole(&d.join("r"));
    }
    ok(&swarmplc(d, &["report", "r", "--bootstrap", "100"]));
    whole(&d.join("r"));
    assert_eq!(read_manifest(&d.join("r")).unwrap().report.bootstrap, 100);
    assert_eq!(fs::read_to_string(d.join("r/notes.txt")).unwrap(), "mine");
    assert!(!d.join(".r.rebuild").exists());
    fs::create_dir(d.join("r/drafts")).unwrap();
    refused(&swarmplc(d, &["report", "r"]), &["drafts", "move them out"]);
}

#[test]
fn a_signal_after_the_last_chunk_keeps_every_trial() {
    let dir = setup();
    let d = dir.path();
    let mut child = bin()
        .current_dir(d)
        .args(["run", "sw.toml", "--backend", "cpu", "--out", "s", "--bootstrap", "100000"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    while !line.starts_with("report:") {
        line.clear();
        assert!(err.read_line(&mut line).unwrap() > 0, "the run ended before its statistics");
    }
    // SAFETY: signalling our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(143), "{rest}");
    assert!(rest.contains("interrupted by SIGTERM: all 12 trials are done"), "{rest}");
    assert!(!d.join("s").exists());
    ok(&run(d, "s", &["--bootstrap", "100", "--resume"]));
    ok(&run(d, "whole", &["--bootstrap", "100"]));
    assert_eq!(fs::read(d.join("s/summary.csv")).unwrap(), fs::read(d.join("whole/summary.csv")).unwrap());
}

#[test]
fn a_complete_rerun_does_nothing_and_a_dead_merge_restarts() {
    let dir = setup();
    let d = dir.path();
    for k in 0..2 {
        ok(&run(d, &format!("s{k}"), &["--shard", &format!("{k}/2")]));
    }
    let before = fs::read(d.join("s0/manifest.json")).unwrap();
    let o = swarmplc(d, &["run", "sw.toml", "--backend", "cpu", "--out", "s0", "--shard", "0/2"]);
    ok(&o);
    assert!(stderr(&o).contains("already holds this result whole"), "{}", stderr(&o));
    assert_eq!(fs::read(d.join("s0/manifest.json")).unwrap(), before, "nothing rewritten");
    refused(&run(d, "s0", &["--shard", "1/2"]), &["exists"]);
    std::os::unix::fs::symlink("nowhere", d.join("dangling")).unwrap();
    let o = swarmplc(d, &["merge", "s0", "s1", "--out", "dangling"]);
    refused(&o, &["dangling is a symbolic link to nowhere"]);
    // A merge killed after it began leaves its staging folder: the next merge clears it.
    fs::create_dir(d.join(".m.partial")).unwrap();
    fs::write(d.join(".m.partial/trials.csv"), "trial\n").unwrap();
    ok(&swarmplc(d, &["merge", "s0", "s1", "--out", "m"]));
    ok(&run(d, "whole", &[]));
    assert_eq!(fs::read(d.join("m/trials.csv")).unwrap(), fs::read(d.join("whole/trials.csv")).unwrap());
}

#[test]
fn bounds_the_first_red_team_missed() {
    let dir = setup();
    let d = dir.path();
    refused(&run(d, "b", &["--bootstrap", "4294967297"]), &["--bootstrap 4294967297 is out of range"]);
    refused(&swarmplc(d, &["bench", "--repeat", "0"]), &["--repeat = 0 is out of range"]);
    let deep = format!("{}b=1", "a.".repeat(30_000));
    let o = swarmplc(d, &["show", "--set", &deep]);
    assert_eq!(o.status.code(), Some(2), "no stack overflow");
    refused(&swarmplc(d, &["validate", "--trials", "120000"]), &["--trials = 120000 is out of range"]);
    refused(&swarmplc(d, &["predict", "--scheme", "zoh", "--precision", "f32", "1e308"]), &["outside f32's range"]);
    ok(&run(d, "z", &["--bootstrap", "0", "--set", "channel.alpha=[-0.0, 0.5]"]));
    let summary = fs::read_to_string(d.join("z/summary.csv")).unwrap();
    assert!(!summary.contains(",-0,") && summary.lines().nth(1).unwrap().starts_with("0,"), "{summary}");
    let page = fs::read_to_string(d.join("z/report.html")).unwrap();
    assert!(page.contains("no intervals (made with --bootstrap 0)") && !page.contains("95 % percentile"));
    assert_eq!(read_manifest(&d.join("z")).unwrap().report.bootstrap, 0);
}

#[test]
fn messages_speak_the_users_words() {
    let dir = setup();
    let d = dir.path();
    for (set, words) in [
        ("swarm=3", "--set swarm=3: got a whole number (3), expected a table"),
        ("swarm.robots=x", "got a string (\"x\"), expected a whole number"),
        ("nosuch=1", "unknown key `nosuch`"),
    ] {
        let line = first_error_line(&swarmplc(d, &["show", "--set", set]));
        assert!(line.contains(words) && !line.contains("File") && !line.contains("i64"), "{line}");
    }
    let o = swarmplc(d, &["show", "--set", "seed=9223372036854775808"]);
    assert!(stderr(&o).contains("out of range") && !stderr(&o).contains("invalid type"), "{}", stderr(&o));
    let o = bin().current_dir(d).args(["adapters"]).env("WGPU_BACKEND", "nosuch").output().unwrap();
    refused(&o, &["WGPU_BACKEND=nosuch", "not a backend wgpu knows"]);
}

#[test]
fn a_trace_marks_the_freeze_and_agrees_with_trials_csv() {
    let dir = setup();
    let d = dir.path();
    ok(&run(d, "r", &[]));
    let rows = trials_of(&d.join("r"));
    let t = rows
        .iter()
        .find(|r| r.summary.diverge_step.is_some() && r.cell.scheme.name() == "linear")
        .expect("a divergence");
    let at = t.summary.diverge_step.unwrap();
    let trial = t.trial.to_string();
    let o = swarmplc(d, &["trace", "sw.toml", "--trial", &trial, "--alpha", "0.9", "--scheme", "linear", "--out", "-"]);
    ok(&o);
    let mut l_by_step = std::collections::BTreeMap::<usize, (f64, bool)>::new();
    for line in stdout(&o).lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let v = |k: usize| f[k].parse::<f64>().unwrap();
        let e = l_by_step.entry(f[0].parse().unwrap()).or_insert((0.0, f[8] == "1"));
        e.0 += (v(2) - v(4)).hypot(v(3) - v(5)) / 10.0;
    }
    let frozen: Vec<usize> = l_by_step.iter().filter(|(_, v)| v.1).map(|(s, _)| *s).collect();
    assert_eq!(frozen.first(), Some(&at), "marked from diverge_step on");
    let held = l_by_step[&at].0;
    assert!(l_by_step.range(at..).all(|(_, v)| v.0 == held), "l_α frozen as trials.csv counts it");
}

#[test]
fn a_panic_while_progress_shows_ends_the_process() {
    let dir = setup();
    let d = dir.path();
    let mut child = bin()
        .current_dir(d)
        .args(["run", "sw.toml", "--backend", "cpu", "--chunk", "4", "--out", "p"])
        .env("SWARMPLC_FAULT_AFTER_CHUNK", "panic-1")
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        assert!(start.elapsed() < Duration::from_secs(30), "the process hangs after a panic");
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(child.wait().unwrap().code(), Some(101));
    assert!(d.join(".p.partial/checkpoint.json").is_file(), "the finished chunk is kept");
}

#[test]
fn a_mount_point_is_refused_and_a_full_disk_names_its_file() {
    // SAFETY: geteuid only reads.
    if unsafe { libc::geteuid() } != 0 {
        common::notice("a_mount_point_is_refused_and_a_full_disk_names_its_file: skipped: mounting a tmpfs needs root");
        return;
    }
    let dir = setup();
    let d = dir.path();
    let mnt = d.join("mnt");
    fs::create_dir(&mnt).unwrap();
    let mounted =
        std::process::Command::new("mount").args(["-t", "tmpfs", "-o", "size=128k", "tmpfs"]).arg(&mnt).status();
    assert!(mounted.is_ok_and(|s| s.success()), "root, yet no tmpfs could be mounted");
    struct Unmount<'a>(&'a Path);
    impl Drop for Unmount<'_> {
        fn drop(&mut self) {
            let _ = std::process::Command::new("umount").arg(self.0).status();
        }
    }
    let _unmount = Unmount(&mnt);
    let start = Instant::now();
    refused(&run(d, "mnt", &["--force"]), &["mnt is a mount point"]);
    assert!(start.elapsed() < Duration::from_secs(5), "refused before any trial");
    let o = run(d, "mnt/r", &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let line = first_error_line(&o);
    assert!(line.contains("mnt/") && line.contains("No space left"), "names the file: {line}");
    assert!(!line.contains(".partial-"), "not its temporary name: {line}");
}
