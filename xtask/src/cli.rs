//! The command line of `cargo xtask`, parsed by lexopt into one [`Task`]: every subcommand
//! has its `--help`; an unknown option, a missing or malformed value, an extra argument and
//! two options that contradict each other are errors that say which.

use std::ffi::OsString;
use std::path::PathBuf;

use lexopt::prelude::*;
use msp_scenario::config::{self, Selection};

/// The task runner's overview (`cargo xtask --help`).
pub const USAGE: &str = "\
usage: cargo xtask <task> [OPTIONS]   (`cargo xtask <task> --help` for a task's options)

tasks:
  test              cargo fmt --check, cargo clippy --all-targets -D warnings, cargo test
                    --workspace, cargo doc --workspace --no-deps with warnings denied
  props [CASES]     property tests (test names starting with `prop_`) with
                    PROPTEST_CASES=CASES (default 10000)
  bench [FILTER]    criterion benchmarks (short timings), medians and least times
                    written to target/msp-bench.json; FILTER a benchmark id's part, or
                    `matrix`
  scenarios         run the scenario matrix; report in target/msp-report/
  fuzz [SECONDS]    every cargo-fuzz target of fuzz/ for SECONDS each (default 60;
                    needs cargo-fuzz: `cargo install cargo-fuzz`)
  merge             join shards' runs.jsonl into one report
  convergence       compare two runs of one matrix at two plant steps
  ur3-sim           a simulated UR3 controller (RTDE, dashboard, script port) on loopback
  ur3               the MSP insertion on a UR3 controller (real or simulated); a dry run
                    unless --enable-motion; --replay a recorded run offline
";

/// `cargo xtask test --help`.
pub const TEST_USAGE: &str = "\
usage: cargo xtask test

  cargo fmt --check, cargo clippy --workspace --all-targets -D warnings, cargo test
  --workspace (unit, integration and doc tests), cargo doc --workspace --no-deps with
  warnings denied. No options.
";

/// `cargo xtask props --help`.
pub const PROPS_USAGE: &str = "\
usage: cargo xtask props [CASES]

  the property tests (test names starting with `prop_`), CASES cases each (default 10000)
";

/// `cargo xtask bench --help`.
pub const BENCH_USAGE: &str = "\
usage: cargo xtask bench [FILTER]

  the workspace's criterion benchmarks with short timings, their medians and least times
  (the least of criterion's samples) written to target/msp-bench.json with the wall times of
  the quick and default matrices; FILTER runs only the benchmarks whose id contains it
  (`matrix`: only the matrices)
";

/// `cargo xtask scenarios --help`.
pub const SCENARIOS_USAGE: &str = "\
usage: cargo xtask scenarios [OPTIONS]

  run the scenario matrix; report in target/msp-report/

options:
  --quick               the small CI matrix (scenarios/quick.toml) instead of the default
  --full                the full matrix: the default and the rows of scenarios/full.toml
  --config FILE         a TOML scenario file instead of the built-in matrix
  --filter TEXT         only scenarios whose name or study contains TEXT
  --seeds N             N seeds per grid point instead of the file's
  --shard I/N           only shard I of N (1-based), for job arrays; merge the shards after
  --shard auto/N        shard I of N with I from the scheduler: SLURM_ARRAY_TASK_ID (minus
                        SLURM_ARRAY_TASK_MIN) of a Slurm job array, or JOB_COMPLETION_INDEX
                        of a Kubernetes Indexed Job (both 0-based; docs/sharding.md)
  --resume              keep the runs the --out folder already holds for this same batch
                        (an interrupted run's) and run only the rest
  --threads N           worker threads (default: every core); results do not depend on it
  --plant-step-divisor D   every run's plant step divided by D (the convergence study of
                        docs/performance.md)
  --out DIR             report directory (default target/msp-report, or
                        target/msp-report/shard-I-of-N with --shard)
";

/// `cargo xtask fuzz --help`.
pub const FUZZ_USAGE: &str = "\
usage: cargo xtask fuzz [SECONDS]

  every cargo-fuzz target of fuzz/ (the scenario TOML, runs.jsonl, manifest.json, the combine
  example's lines, RTDE byte streams) for SECONDS each (default 60), from fuzz/seeds/; a crash
  stops with the input in fuzz/artifacts/. Needs cargo-fuzz (`cargo install cargo-fuzz`); the
  stable toolchain runs it with RUSTC_BOOTSTRAP=1, which this task sets.
";

/// `cargo xtask merge --help`.
pub const MERGE_USAGE: &str = "\
usage: cargo xtask merge [--out DIR] RUNS...

  join shards' runs.jsonl (files or report directories) into one report
  (default DIR: target/msp-report); each folder's manifest.json must show them
  every shard of one selection (the same config, each shard once, none missing,
  each complete; a runs.partial.jsonl may be short of runs)
";

/// `cargo xtask convergence --help`.
pub const CONVERGENCE_USAGE: &str = "\
usage: cargo xtask convergence COARSE FINE

  compare two runs of one matrix at two plant steps (report directories or runs.jsonl),
  scenario by scenario; fails when one diverges
";

/// `cargo xtask ur3-sim --help`.
pub const UR3_SIM_USAGE: &str = "\
usage: cargo xtask ur3-sim [OPTIONS]

  a simulated UR3 controller: RTDE (port 30004), the dashboard (29999) and the script
  port (30002), served from the UR3 model's world (workpiece 1, the platform moving at
  A = 1 mm, f = 1 Hz); prints `listening on HOST` once every port accepts and serves
  until Ctrl-C or SIGTERM

  --host IP              the address to bind (default 127.0.0.1; any 127.0.0.N)
  --robot cb3|e-series   the controller it answers as (default cb3: 125 Hz, as in the
                         paper's experiments; e-series: 500 Hz)
  --lock-step            one controller period per data package a client sends, instead
                         of one per period of the wall clock
  --running              start with the arm running (default: powered off, as after
                         booting; `power on` and `brake release` on the dashboard)
  --seed N               the world's seed (sensor noise; default 0)
  --netft                also serve a simulated ATI Net F/T on the flange: RDT on UDP
                         49152, its calibration page on HTTP 8080
  --netft-rdt-port P     the Net F/T's RDT port (implies --netft)
  --netft-http-port P    the Net F/T's web port (implies --netft)
  --camera-port P        also serve the world's camera as the project's camera stream
                         (UDP; the hardware loop's stand-in for a depth camera)
  --record FILE          write each period's served state (timestamp, actual_q,
                         actual_TCP_pose, actual_TCP_force, modes) to FILE as JSON lines
  --rtde-port P          (default 30004)
  --dashboard-port P     (default 29999)
  --script-port P        (default 30002)
";

/// `cargo xtask ur3 --help`.
pub const UR3_USAGE: &str = "\
usage: cargo xtask ur3 --host HOST [OPTIONS]
       cargo xtask ur3 --replay FILE [--robot R] [--seed N]

  the MSP insertion of workpiece 1 on the UR3 controller at HOST (a real arm, URSim, or
  `cargo xtask ur3-sim`): each cycle it reads the arm over RTDE and the contact force, runs
  the strategy behind the safety layer, and servoes the command through the project's
  control script. A dry run unless --enable-motion: it connects, reads, plans and prints,
  and sends nothing. Every cycle is recorded (default target/msp-ur3/last-run.jsonl).

  --host IP              the controller's address
  --robot cb3|e-series   the robot (default cb3; must match the controller's software)
  --enable-motion        move the arm (only while the controller says it is running
                         normally at 100 % speed)
  --bring-up             with --enable-motion: power on and release the brakes first
  --force rtde|netft     the contact force: RTDE's actual_TCP_force (default; a CB3 only
                         estimates it from motor currents) or an ATI Net F/T at HOST
  --netft-host IP        the Net F/T's address (default: HOST)
  --netft-rdt-port P     the Net F/T's RDT port (default 49152)
  --netft-http-port P    the Net F/T's web port (default 80; ur3-sim serves 8080)
  --camera-port P        the project's camera stream at HOST (ur3-sim --camera-port)
  --seed N               the run's seed (the strategy's particles; default 0)
  --dry-run-s S          how long a dry run reads and plans (default 1)
  --record FILE          where the cycles are written
  --replay FILE          replay a recorded run through the strategy offline and compare
                         each command with the recorded one (no connection)
";

/// What `cargo xtask ur3` does.
#[derive(Debug, Clone, PartialEq)]
pub struct Ur3Args {
    /// The controller's address (`None` only for a replay).
    pub host: Option<std::net::IpAddr>,
    /// An e-Series instead of a CB3.
    pub e_series: bool,
    /// Move the arm.
    pub enable_motion: bool,
    /// Power on and release the brakes first.
    pub bring_up: bool,
    /// The Net F/T's ports instead of RTDE's force.
    pub netft: Option<[u16; 2]>,
    /// The Net F/T's address, when not the controller's.
    pub netft_host: Option<std::net::IpAddr>,
    /// The camera stream's port.
    pub camera: Option<u16>,
    /// The run's seed.
    pub seed: u64,
    /// How long a dry run reads, s.
    pub dry_run_s: f64,
    /// Where the cycles are written.
    pub record: Option<PathBuf>,
    /// A record to replay instead of connecting.
    pub replay: Option<PathBuf>,
}

/// What `cargo xtask ur3-sim` serves.
#[derive(Debug, Clone, PartialEq)]
pub struct Ur3SimArgs {
    /// The address bound.
    pub host: std::net::IpAddr,
    /// An e-Series instead of a CB3.
    pub e_series: bool,
    /// Lock-step instead of real time.
    pub lock_step: bool,
    /// Running from the start.
    pub running: bool,
    /// The world's seed.
    pub seed: u64,
    /// RTDE, dashboard and script ports.
    pub ports: [u16; 3],
    /// Where each period's served state is written.
    pub record: Option<PathBuf>,
    /// A simulated Net F/T's RDT and web ports.
    pub netft: Option<[u16; 2]>,
    /// The camera stream's port.
    pub camera: Option<u16>,
}

impl Default for Ur3SimArgs {
    fn default() -> Self {
        Self {
            host: std::net::IpAddr::V4(std::net::Ipv4Addr::LOCALHOST),
            e_series: false,
            lock_step: false,
            running: false,
            seed: 0,
            ports: [30_004, 29_999, 30_002],
            record: None,
            netft: None,
            camera: None,
        }
    }
}

/// What `cargo xtask scenarios` runs.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenariosArgs {
    /// The small CI matrix.
    pub quick: bool,
    /// The full matrix (the default and `scenarios/full.toml`).
    pub full: bool,
    /// A scenario file instead of the built-in matrix.
    pub config: Option<PathBuf>,
    /// Filter, seeds, shard and plant-step divisor.
    pub selection: Selection,
    /// Worker threads (`None`: every core).
    pub threads: Option<usize>,
    /// The report directory (`None`: the default).
    pub out: Option<PathBuf>,
    /// Keep the runs the report directory already holds for this batch.
    pub resume: bool,
}

/// One task with its arguments.
#[derive(Debug, Clone, PartialEq)]
pub enum Task {
    /// Print this text (a `--help`).
    Help(&'static str),
    /// `cargo xtask test`.
    Test,
    /// `cargo xtask props [CASES]`.
    Props(Option<u64>),
    /// `cargo xtask bench [FILTER]`.
    Bench(Option<String>),
    /// `cargo xtask fuzz [SECONDS]`.
    Fuzz(Option<u64>),
    /// `cargo xtask scenarios ...`.
    Scenarios(ScenariosArgs),
    /// `cargo xtask merge [--out DIR] RUNS...`.
    Merge {
        /// The report directory (`None`: the default).
        out: Option<PathBuf>,
        /// The shards' runs.
        inputs: Vec<PathBuf>,
    },
    /// `cargo xtask ur3-sim ...`.
    Ur3Sim(Ur3SimArgs),
    /// `cargo xtask ur3 ...`.
    Ur3(Ur3Args),
    /// `cargo xtask convergence COARSE FINE`.
    Convergence {
        /// The matrix at the chosen step.
        coarse: PathBuf,
        /// The matrix at a finer step.
        fine: PathBuf,
    },
}

/// An argument's text, or an error naming it.
fn text(v: OsString, what: &str) -> Result<String, String> {
    v.into_string()
        .map_err(|v| format!("{what} is not valid UTF-8: {v:?}"))
}

/// A positive integer value of `flag`.
fn positive<T: std::str::FromStr + PartialOrd + Default>(
    v: OsString,
    flag: &str,
) -> Result<T, String> {
    let s = text(v, flag)?;
    s.parse::<T>()
        .ok()
        .filter(|n| *n > T::default())
        .ok_or_else(|| format!("{flag} expects a positive integer, got `{s}`"))
}

/// An error for an argument the task does not take, with the task's usage.
fn unexpected(arg: lexopt::Arg<'_>, usage: &str) -> String {
    let what = match arg {
        Long(l) => format!("unknown option `--{l}`"),
        Short(c) => format!("unknown option `-{c}`"),
        Value(v) => format!("unexpected argument `{}`", v.to_string_lossy()),
    };
    format!("{what}\n\n{usage}")
}

/// Parses the arguments after `cargo xtask`, with the process's environment for
/// `--shard auto/N`.
///
/// # Errors
/// A message naming the argument that is wrong, with the task's usage.
pub fn parse(args: impl IntoIterator<Item = OsString>) -> Result<Task, String> {
    parse_with_env(args, &|k| std::env::var(k).ok())
}

/// The shard index (0-based) of `--shard auto/N` from the scheduler's environment (`env`
/// looks a variable up): a Slurm job array's `SLURM_ARRAY_TASK_ID` less its
/// `SLURM_ARRAY_TASK_MIN` (0 when unset; `--array=1-4` and `--array=0-3` alike), or a
/// Kubernetes Indexed Job's `JOB_COMPLETION_INDEX`.
///
/// # Errors
/// Neither variable set, both set, a value that is not an index, an index outside `0..n`,
/// or a Slurm array whose `SLURM_ARRAY_TASK_COUNT` is not `n`: each named.
pub fn auto_shard(n: usize, env: &dyn Fn(&str) -> Option<String>) -> Result<usize, String> {
    let number = |name: &str| -> Result<Option<usize>, String> {
        env(name)
            .map(|v| {
                v.trim()
                    .parse::<usize>()
                    .map_err(|_| format!("--shard auto/{n}: {name} is `{v}`, not an index"))
            })
            .transpose()
    };
    let slurm = number("SLURM_ARRAY_TASK_ID")?;
    let k8s = number("JOB_COMPLETION_INDEX")?;
    let index = match (slurm, k8s) {
        (Some(id), None) => {
            let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            if let Some(count) = number("SLURM_ARRAY_TASK_COUNT")?
                && count != n
            {
                return Err(format!(
                    "--shard auto/{n}: the Slurm array has {count} tasks \
                     (SLURM_ARRAY_TASK_COUNT), not {n}"
                ));
            }
            id.checked_sub(min).ok_or_else(|| {
                format!(
                    "--shard auto/{n}: SLURM_ARRAY_TASK_ID {id} is below \
                     SLURM_ARRAY_TASK_MIN {min}"
                )
            })?
        }
        (None, Some(i)) => i,
        (Some(_), Some(_)) => {
            return Err(format!(
                "--shard auto/{n}: both SLURM_ARRAY_TASK_ID and JOB_COMPLETION_INDEX are set; \
                 give the shard as I/{n}"
            ));
        }
        (None, None) => {
            return Err(format!(
                "--shard auto/{n} takes the shard from SLURM_ARRAY_TASK_ID (a Slurm job \
                 array) or JOB_COMPLETION_INDEX (a Kubernetes Indexed Job); neither is set"
            ));
        }
    };
    if index >= n {
        return Err(format!(
            "--shard auto/{n}: the scheduler's index {index} (0-based) is not below {n}"
        ));
    }
    Ok(index)
}

/// [`parse`] with `env` for the environment.
///
/// # Errors
/// As [`parse`].
pub fn parse_with_env(
    args: impl IntoIterator<Item = OsString>,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<Task, String> {
    let mut p = lexopt::Parser::from_args(args);
    let task = match p.next().map_err(|e| e.to_string())? {
        None | Some(Long("help") | Short('h')) => return Ok(Task::Help(USAGE)),
        Some(Value(v)) => text(v, "the task")?,
        Some(other) => return Err(unexpected(other, USAGE)),
    };
    let e = |err: lexopt::Error| err.to_string();
    match task.as_str() {
        "help" => Ok(Task::Help(USAGE)),
        "test" => {
            if let Some(arg) = p.next().map_err(e)? {
                return match arg {
                    Long("help") | Short('h') => Ok(Task::Help(TEST_USAGE)),
                    other => Err(unexpected(other, TEST_USAGE)),
                };
            }
            Ok(Task::Test)
        }
        "props" => {
            let mut cases = None;
            while let Some(arg) = p.next().map_err(e)? {
                match arg {
                    Long("help") | Short('h') => return Ok(Task::Help(PROPS_USAGE)),
                    Value(v) if cases.is_none() => cases = Some(positive(v, "CASES")?),
                    other => return Err(unexpected(other, PROPS_USAGE)),
                }
            }
            Ok(Task::Props(cases))
        }
        "bench" => {
            let mut filter = None;
            while let Some(arg) = p.next().map_err(e)? {
                match arg {
                    Long("help") | Short('h') => return Ok(Task::Help(BENCH_USAGE)),
                    Value(v) if filter.is_none() => filter = Some(text(v, "FILTER")?),
                    other => return Err(unexpected(other, BENCH_USAGE)),
                }
            }
            Ok(Task::Bench(filter))
        }
        "fuzz" => {
            let mut seconds = None;
            while let Some(arg) = p.next().map_err(e)? {
                match arg {
                    Long("help") | Short('h') => return Ok(Task::Help(FUZZ_USAGE)),
                    Value(v) if seconds.is_none() => seconds = Some(positive(v, "SECONDS")?),
                    other => return Err(unexpected(other, FUZZ_USAGE)),
                }
            }
            Ok(Task::Fuzz(seconds))
        }
        "scenarios" => {
            scenarios(&mut p, env).map(|a| a.map_or(Task::Help(SCENARIOS_USAGE), Task::Scenarios))
        }
        "merge" => {
            let (mut out, mut inputs) = (None, Vec::new());
            while let Some(arg) = p.next().map_err(e)? {
                match arg {
                    Long("help") | Short('h') => return Ok(Task::Help(MERGE_USAGE)),
                    Long("out") => out = Some(PathBuf::from(p.value().map_err(e)?)),
                    Value(v) => inputs.push(PathBuf::from(v)),
                    other => return Err(unexpected(other, MERGE_USAGE)),
                }
            }
            if inputs.is_empty() {
                return Err(format!(
                    "merge needs at least one runs.jsonl\n\n{MERGE_USAGE}"
                ));
            }
            Ok(Task::Merge { out, inputs })
        }
        "convergence" => {
            let mut dirs = Vec::new();
            while let Some(arg) = p.next().map_err(e)? {
                match arg {
                    Long("help") | Short('h') => return Ok(Task::Help(CONVERGENCE_USAGE)),
                    Value(v) if dirs.len() < 2 => dirs.push(PathBuf::from(v)),
                    other => return Err(unexpected(other, CONVERGENCE_USAGE)),
                }
            }
            match <[PathBuf; 2]>::try_from(dirs) {
                Ok([coarse, fine]) => Ok(Task::Convergence { coarse, fine }),
                Err(_) => Err(format!(
                    "convergence needs two report directories\n\n{CONVERGENCE_USAGE}"
                )),
            }
        }
        "ur3-sim" => ur3_sim(&mut p).map(|a| a.map_or(Task::Help(UR3_SIM_USAGE), Task::Ur3Sim)),
        "ur3" => ur3(&mut p).map(|a| a.map_or(Task::Help(UR3_USAGE), Task::Ur3)),
        other => Err(format!("unknown task `{other}`\n\n{USAGE}")),
    }
}

/// A port number of `flag`.
fn port_of(v: OsString, flag: &str) -> Result<u16, String> {
    let s = text(v, flag)?;
    s.parse::<u16>()
        .map_err(|_| format!("{flag} expects a port (0 to 65535), got `{s}`"))
}

/// The robot of `--robot`: `true` for an e-Series.
fn robot_of(v: OsString, usage: &str) -> Result<bool, String> {
    match text(v, "--robot")?.as_str() {
        "cb3" => Ok(false),
        "e-series" => Ok(true),
        other => Err(format!(
            "--robot expects cb3 or e-series, got `{other}`\n\n{usage}"
        )),
    }
}

/// The options of `ur3` (`None` for `--help`).
fn ur3(p: &mut lexopt::Parser) -> Result<Option<Ur3Args>, String> {
    let e = |err: lexopt::Error| err.to_string();
    let mut a = Ur3Args {
        host: None,
        e_series: false,
        enable_motion: false,
        bring_up: false,
        netft: None,
        netft_host: None,
        camera: None,
        seed: 0,
        dry_run_s: 1.0,
        record: None,
        replay: None,
    };
    let mut netft = false;
    let mut netft_ports = [49_152, 80];
    while let Some(arg) = p.next().map_err(e)? {
        match arg {
            Long("help") | Short('h') => return Ok(None),
            Long("host") => {
                let s = text(p.value().map_err(e)?, "--host")?;
                a.host = Some(
                    s.parse()
                        .map_err(|_| format!("--host expects an IP address, got `{s}`"))?,
                );
            }
            Long("robot") => a.e_series = robot_of(p.value().map_err(e)?, UR3_USAGE)?,
            Long("enable-motion") => a.enable_motion = true,
            Long("bring-up") => a.bring_up = true,
            Long("force") => {
                netft = match text(p.value().map_err(e)?, "--force")?.as_str() {
                    "rtde" => false,
                    "netft" => true,
                    other => {
                        return Err(format!(
                            "--force expects rtde or netft, got `{other}`\n\n{UR3_USAGE}"
                        ));
                    }
                };
            }
            Long("netft-host") => {
                let s = text(p.value().map_err(e)?, "--netft-host")?;
                a.netft_host = Some(
                    s.parse()
                        .map_err(|_| format!("--netft-host expects an IP address, got `{s}`"))?,
                );
            }
            Long("netft-rdt-port") => {
                netft_ports[0] = port_of(p.value().map_err(e)?, "--netft-rdt-port")?;
            }
            Long("netft-http-port") => {
                netft_ports[1] = port_of(p.value().map_err(e)?, "--netft-http-port")?;
            }
            Long("camera-port") => {
                a.camera = Some(port_of(p.value().map_err(e)?, "--camera-port")?)
            }
            Long("seed") => {
                let s = text(p.value().map_err(e)?, "--seed")?;
                a.seed = s
                    .parse()
                    .map_err(|_| format!("--seed expects a whole number, got `{s}`"))?;
            }
            Long("dry-run-s") => {
                let s = text(p.value().map_err(e)?, "--dry-run-s")?;
                a.dry_run_s = s
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite() && *v > 0.0)
                    .ok_or_else(|| format!("--dry-run-s expects a positive number, got `{s}`"))?;
            }
            Long("record") => a.record = Some(PathBuf::from(p.value().map_err(e)?)),
            Long("replay") => a.replay = Some(PathBuf::from(p.value().map_err(e)?)),
            other => return Err(unexpected(other, UR3_USAGE)),
        }
    }
    if netft {
        a.netft = Some(netft_ports);
    }
    match (&a.host, &a.replay) {
        (None, None) => Err(format!("ur3 needs --host (or --replay)\n\n{UR3_USAGE}")),
        (Some(_), Some(_)) => Err(format!(
            "--host and --replay: a replay connects to nothing; give one\n\n{UR3_USAGE}"
        )),
        _ if a.bring_up && !a.enable_motion => Err(format!(
            "--bring-up powers the arm for motion: it needs --enable-motion\n\n{UR3_USAGE}"
        )),
        _ => Ok(Some(a)),
    }
}

/// The options of `ur3-sim` (`None` for `--help`).
fn ur3_sim(p: &mut lexopt::Parser) -> Result<Option<Ur3SimArgs>, String> {
    let e = |err: lexopt::Error| err.to_string();
    let mut a = Ur3SimArgs::default();
    let port = |v: OsString, flag: &str| -> Result<u16, String> {
        let s = text(v, flag)?;
        s.parse::<u16>()
            .map_err(|_| format!("{flag} expects a port (0 to 65535), got `{s}`"))
    };
    while let Some(arg) = p.next().map_err(e)? {
        match arg {
            Long("help") | Short('h') => return Ok(None),
            Long("host") => {
                let s = text(p.value().map_err(e)?, "--host")?;
                a.host = s
                    .parse()
                    .map_err(|_| format!("--host expects an IP address, got `{s}`"))?;
            }
            Long("robot") => {
                a.e_series = match text(p.value().map_err(e)?, "--robot")?.as_str() {
                    "cb3" => false,
                    "e-series" => true,
                    other => {
                        return Err(format!(
                            "--robot expects cb3 or e-series, got `{other}`\n\n{UR3_SIM_USAGE}"
                        ));
                    }
                };
            }
            Long("lock-step") => a.lock_step = true,
            Long("running") => a.running = true,
            Long("seed") => {
                let s = text(p.value().map_err(e)?, "--seed")?;
                a.seed = s
                    .parse()
                    .map_err(|_| format!("--seed expects a whole number, got `{s}`"))?;
            }
            Long("rtde-port") => a.ports[0] = port(p.value().map_err(e)?, "--rtde-port")?,
            Long("dashboard-port") => {
                a.ports[1] = port(p.value().map_err(e)?, "--dashboard-port")?;
            }
            Long("script-port") => a.ports[2] = port(p.value().map_err(e)?, "--script-port")?,
            Long("record") => a.record = Some(PathBuf::from(p.value().map_err(e)?)),
            Long("camera-port") => a.camera = Some(port(p.value().map_err(e)?, "--camera-port")?),
            Long("netft") => {
                a.netft.get_or_insert([49_152, 8_080]);
            }
            Long("netft-rdt-port") => {
                let v = port(p.value().map_err(e)?, "--netft-rdt-port")?;
                a.netft.get_or_insert([49_152, 8_080])[0] = v;
            }
            Long("netft-http-port") => {
                let v = port(p.value().map_err(e)?, "--netft-http-port")?;
                a.netft.get_or_insert([49_152, 8_080])[1] = v;
            }
            other => return Err(unexpected(other, UR3_SIM_USAGE)),
        }
    }
    Ok(Some(a))
}

/// The options of `scenarios` (`None` for `--help`).
fn scenarios(
    p: &mut lexopt::Parser,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<Option<ScenariosArgs>, String> {
    let e = |err: lexopt::Error| err.to_string();
    let mut a = ScenariosArgs {
        quick: false,
        full: false,
        config: None,
        selection: Selection::default(),
        threads: None,
        out: None,
        resume: false,
    };
    while let Some(arg) = p.next().map_err(e)? {
        match arg {
            Long("help") | Short('h') => return Ok(None),
            Long("quick") => a.quick = true,
            Long("full") => a.full = true,
            Long("config") => a.config = Some(PathBuf::from(p.value().map_err(e)?)),
            Long("filter") => a.selection.filter = Some(text(p.value().map_err(e)?, "--filter")?),
            Long("seeds") => a.selection.seeds = Some(positive(p.value().map_err(e)?, "--seeds")?),
            Long("shard") => {
                let v = text(p.value().map_err(e)?, "--shard")?;
                a.selection.shard = Some(match v.strip_prefix("auto/") {
                    Some(n) => {
                        let n: usize = n.parse().ok().filter(|n| *n > 0).ok_or_else(|| {
                            format!("--shard auto/N expects a positive N, got `{v}`")
                        })?;
                        (auto_shard(n, env)?, n)
                    }
                    None => config::parse_shard(&v).map_err(|e| e.to_string())?,
                });
            }
            Long("threads") => a.threads = Some(positive(p.value().map_err(e)?, "--threads")?),
            Long("plant-step-divisor") => {
                a.selection.plant_step_divisor =
                    Some(positive(p.value().map_err(e)?, "--plant-step-divisor")?);
            }
            Long("out") => a.out = Some(PathBuf::from(p.value().map_err(e)?)),
            Long("resume") => a.resume = true,
            other => return Err(unexpected(other, SCENARIOS_USAGE)),
        }
    }
    let named: Vec<&str> = [
        (a.quick, "--quick"),
        (a.full, "--full"),
        (a.config.is_some(), "--config"),
    ]
    .iter()
    .filter(|(on, _)| *on)
    .map(|(_, flag)| *flag)
    .collect();
    if named.len() > 1 {
        return Err(format!(
            "{} name {} matrices: give one\n\n{SCENARIOS_USAGE}",
            named.join(" and "),
            if named.len() == 2 { "two" } else { "three" }
        ));
    }
    Ok(Some(a))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_str(args: &str) -> Result<Task, String> {
        parse(args.split_whitespace().map(OsString::from))
    }

    #[test]
    fn every_task_has_its_help() {
        assert_eq!(parse_str(""), Ok(Task::Help(USAGE)));
        assert_eq!(parse_str("--help"), Ok(Task::Help(USAGE)));
        for (task, usage) in [
            ("test", TEST_USAGE),
            ("props", PROPS_USAGE),
            ("bench", BENCH_USAGE),
            ("fuzz", FUZZ_USAGE),
            ("scenarios", SCENARIOS_USAGE),
            ("merge", MERGE_USAGE),
            ("convergence", CONVERGENCE_USAGE),
            ("ur3-sim", UR3_SIM_USAGE),
            ("ur3", UR3_USAGE),
        ] {
            assert_eq!(
                parse_str(&format!("{task} --help")),
                Ok(Task::Help(usage)),
                "{task}"
            );
            assert_eq!(
                parse_str(&format!("{task} -h")),
                Ok(Task::Help(usage)),
                "{task}"
            );
            assert!(usage.contains(&format!("cargo xtask {task}")), "{task}");
        }
        // Every option of scenarios is in its help.
        for flag in [
            "--quick",
            "--full",
            "--config",
            "--filter",
            "--seeds",
            "--shard",
            "--threads",
            "--plant-step-divisor",
            "--out",
            "--resume",
            "auto/N",
        ] {
            assert!(SCENARIOS_USAGE.contains(flag), "{flag}");
        }
    }

    #[test]
    fn ur3_sim_options_parse_and_bad_values_are_named() {
        assert_eq!(
            parse_str("ur3-sim"),
            Ok(Task::Ur3Sim(Ur3SimArgs::default()))
        );
        let Task::Ur3Sim(a) = parse_str(
            "ur3-sim --host 127.0.0.7 --robot e-series --lock-step --running --seed 9 \
             --rtde-port 0 --dashboard-port 1 --script-port 2 --record /tmp/r.jsonl",
        )
        .unwrap() else {
            panic!()
        };
        assert_eq!(a.host.to_string(), "127.0.0.7");
        assert!(a.e_series && a.lock_step && a.running);
        assert_eq!((a.seed, a.ports), (9, [0, 1, 2]));
        assert_eq!(a.record, Some(PathBuf::from("/tmp/r.jsonl")));
        assert_eq!(a.netft, None);
        let Task::Ur3Sim(a) = parse_str("ur3-sim --netft").unwrap() else {
            panic!()
        };
        assert_eq!(a.netft, Some([49_152, 8_080]));
        let Task::Ur3Sim(a) = parse_str("ur3-sim --netft-http-port 9000").unwrap() else {
            panic!()
        };
        assert_eq!(a.netft, Some([49_152, 9_000]));
        for (args, named) in [
            ("ur3-sim --host nowhere", "--host"),
            ("ur3-sim --robot ur5", "--robot"),
            ("ur3-sim --seed -1", "--seed"),
            ("ur3-sim --rtde-port 70000", "--rtde-port"),
            ("ur3-sim --fast", "--fast"),
        ] {
            let e = parse_str(args).unwrap_err();
            assert!(e.contains(named), "{args}: {e}");
        }
        for flag in [
            "--host",
            "--robot",
            "--lock-step",
            "--running",
            "--seed",
            "--rtde-port",
            "--dashboard-port",
            "--script-port",
            "--record",
            "--netft",
            "--netft-rdt-port",
            "--netft-http-port",
            "--camera-port",
        ] {
            assert!(UR3_SIM_USAGE.contains(flag), "{flag}");
        }
    }

    #[test]
    fn ur3_options_parse_and_contradictions_are_refused() {
        let Task::Ur3(a) = parse_str(
            "ur3 --host 10.0.0.5 --robot e-series --enable-motion --bring-up --force netft \
             --netft-host 10.0.0.9 --netft-http-port 8080 --camera-port 50000 --seed 4 \
             --dry-run-s 0.5 --record r.jsonl",
        )
        .unwrap() else {
            panic!()
        };
        assert_eq!(a.host.unwrap().to_string(), "10.0.0.5");
        assert!(a.e_series && a.enable_motion && a.bring_up);
        assert_eq!(a.netft, Some([49_152, 8_080]));
        assert_eq!(a.netft_host.unwrap().to_string(), "10.0.0.9");
        assert_eq!((a.camera, a.seed, a.dry_run_s), (Some(50_000), 4, 0.5));
        let Task::Ur3(a) = parse_str("ur3 --replay r.jsonl").unwrap() else {
            panic!()
        };
        assert_eq!((a.host, a.replay), (None, Some(PathBuf::from("r.jsonl"))));
        for (args, named) in [
            ("ur3", "--host"),
            ("ur3 --host 127.0.0.1 --replay r.jsonl", "--replay"),
            ("ur3 --host 127.0.0.1 --bring-up", "--enable-motion"),
            ("ur3 --host 127.0.0.1 --force strain", "--force"),
            ("ur3 --host 127.0.0.1 --dry-run-s -1", "--dry-run-s"),
            ("ur3 --host x", "--host"),
        ] {
            let e = parse_str(args).unwrap_err();
            assert!(e.contains(named), "{args}: {e}");
        }
        for flag in [
            "--host",
            "--robot",
            "--enable-motion",
            "--bring-up",
            "--force",
            "--netft-host",
            "--netft-rdt-port",
            "--netft-http-port",
            "--camera-port",
            "--seed",
            "--dry-run-s",
            "--record",
            "--replay",
        ] {
            assert!(UR3_USAGE.contains(flag), "{flag}");
        }
    }

    #[test]
    fn options_parse_into_their_fields() {
        let t = parse_str(
            "scenarios --filter ur3 --seeds 3 --shard 2/4 --threads 2 --plant-step-divisor 2 --out /tmp/x",
        )
        .unwrap();
        let Task::Scenarios(a) = t else {
            panic!("{t:?}")
        };
        assert_eq!(a.selection.filter.as_deref(), Some("ur3"));
        assert_eq!(a.selection.seeds, Some(3));
        assert_eq!(a.selection.shard, Some((1, 4)));
        assert_eq!(a.selection.plant_step_divisor, Some(2));
        assert_eq!(a.threads, Some(2));
        assert_eq!(a.out, Some(PathBuf::from("/tmp/x")));
        // `--flag=value` works as lexopt reads it.
        let Task::Scenarios(a) = parse_str("scenarios --seeds=5 --quick").unwrap() else {
            panic!()
        };
        assert_eq!((a.selection.seeds, a.quick), (Some(5), true));
        assert_eq!(parse_str("props 500"), Ok(Task::Props(Some(500))));
        assert_eq!(parse_str("fuzz 30"), Ok(Task::Fuzz(Some(30))));
        assert_eq!(
            parse_str("bench matrix"),
            Ok(Task::Bench(Some("matrix".into())))
        );
        assert_eq!(
            parse_str("merge --out o a b"),
            Ok(Task::Merge {
                out: Some("o".into()),
                inputs: vec!["a".into(), "b".into()]
            })
        );
        assert_eq!(
            parse_str("convergence a b"),
            Ok(Task::Convergence {
                coarse: "a".into(),
                fine: "b".into()
            })
        );
    }

    #[test]
    fn an_auto_shard_comes_from_the_scheduler() {
        let with = |vars: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                vars.iter()
                    .find(|(name, _)| *name == k)
                    .map(|(_, v)| (*v).to_owned())
            }
        };
        let shard = |args: &str, vars: &'static [(&'static str, &'static str)]| match parse_with_env(
            args.split_whitespace().map(OsString::from),
            &with(vars),
        ) {
            Ok(Task::Scenarios(a)) => Ok(a.selection.shard),
            Ok(t) => panic!("{t:?}"),
            Err(e) => Err(e),
        };
        let a = "scenarios --shard auto/4";
        assert_eq!(shard(a, &[("JOB_COMPLETION_INDEX", "2")]), Ok(Some((2, 4))));
        assert_eq!(shard(a, &[("SLURM_ARRAY_TASK_ID", "0")]), Ok(Some((0, 4))));
        // `--array=1-4`: the first task is shard 1.
        assert_eq!(
            shard(
                a,
                &[
                    ("SLURM_ARRAY_TASK_ID", "4"),
                    ("SLURM_ARRAY_TASK_MIN", "1"),
                    ("SLURM_ARRAY_TASK_COUNT", "4")
                ]
            ),
            Ok(Some((3, 4)))
        );
        for (vars, says) in [
            (&[][..], "neither is set"),
            (
                &[("JOB_COMPLETION_INDEX", "4")][..],
                "index 4 (0-based) is not below 4",
            ),
            (&[("JOB_COMPLETION_INDEX", "x")][..], "`x`, not an index"),
            (
                &[("SLURM_ARRAY_TASK_ID", "1"), ("JOB_COMPLETION_INDEX", "1")][..],
                "both",
            ),
            (
                &[
                    ("SLURM_ARRAY_TASK_ID", "1"),
                    ("SLURM_ARRAY_TASK_COUNT", "3"),
                ][..],
                "has 3 tasks",
            ),
            (
                &[("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_ARRAY_TASK_MIN", "1")][..],
                "below SLURM_ARRAY_TASK_MIN",
            ),
        ] {
            let e = shard(a, vars).unwrap_err();
            assert!(e.contains(says), "{vars:?}: {e}");
        }
        let e = shard("scenarios --shard auto/0", &[("JOB_COMPLETION_INDEX", "0")]).unwrap_err();
        assert!(e.contains("positive N"), "{e}");
    }

    #[test]
    fn wrong_arguments_are_named() {
        for (args, says) in [
            ("scenarios --bogus", "unknown option `--bogus`"),
            ("scenarios extra", "unexpected argument `extra`"),
            ("scenarios --seeds", "--seeds"),
            (
                "scenarios --seeds 0",
                "--seeds expects a positive integer, got `0`",
            ),
            (
                "scenarios --threads two",
                "--threads expects a positive integer",
            ),
            ("scenarios --shard 3/2", "--shard"),
            ("scenarios --quick --config f.toml", "--quick and --config"),
            ("scenarios --full --quick", "--quick and --full name two"),
            ("test now", "unexpected argument `now`"),
            ("props 10 20", "unexpected argument `20`"),
            ("props -5", "unknown option `-5`"),
            ("bench a b", "unexpected argument `b`"),
            ("bench --quick", "unknown option `--quick`"),
            ("merge", "at least one runs.jsonl"),
            ("merge --in x", "unknown option `--in`"),
            ("convergence a", "two report directories"),
            ("convergence a b c", "unexpected argument `c`"),
            ("deploy", "unknown task `deploy`"),
        ] {
            let err = parse_str(args).unwrap_err();
            assert!(err.contains(says), "`{args}`: {err}");
        }
    }
}
