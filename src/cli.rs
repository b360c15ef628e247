//! The `grist` command line (`run`, `resume`, `check`), for the `grist` binary and for a
//! binary of a library user's that adds system kinds of its own:
//!
//! ```no_run
//! fn main() -> std::process::ExitCode {
//!     let kinds = grist::scenario::Kinds::bundled(); // .with::<MyDef>("MyKind")?
//!     grist::cli::main(&kinds)
//! }
//! ```

use std::{
    io::IsTerminal,
    path::PathBuf,
    process::ExitCode,
    time::{Duration, Instant},
};

use clap::{Parser, Subcommand};
use grist_scenario::{Kinds, Progress, RunError, Runner};
use indicatif::{ProgressBar, ProgressStyle};

/// Granular-flow simulation: DEM, Euler-cell steady states, steady-state extrapolation.
#[derive(Parser)]
#[command(name = "grist", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Memory cap, bytes (`8e9`, or with a suffix: `8G`, `500M`): grids, packings and input
    /// files estimated above it are refused before they are allocated. Default: the
    /// machine's available memory (`GRIST_MAX_MEMORY` also lowers it).
    #[arg(long, global = true, value_parser = parse_bytes)]
    max_memory: Option<u64>,
}

/// `8e9`, `8G`, `500M`, `64K` as bytes.
fn parse_bytes(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let (number, scale) = match t.char_indices().last() {
        Some((k, 'K' | 'k')) => (&t[..k], 1e3),
        Some((k, 'M' | 'm')) => (&t[..k], 1e6),
        Some((k, 'G' | 'g')) => (&t[..k], 1e9),
        Some((k, 'T' | 't')) => (&t[..k], 1e12),
        _ => (t, 1.0),
    };
    match number.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v * scale >= 1.0 => Ok((v * scale) as u64),
        _ => Err(format!(
            "`{text}` is not a positive number of bytes (8e9, 8G, 500M)"
        )),
    }
}

/// The options `run` and `resume` share.
#[derive(clap::Args)]
struct RunOptions {
    /// Threads of the inner loops (results do not depend on it). Default: all cores.
    #[arg(long)]
    threads: Option<usize>,
    /// Plain log lines instead of a progress bar.
    #[arg(long)]
    quiet: bool,
    /// Bricks of the decomposition over MPI processes along x, y and z (`2x1x1`; their
    /// product is the process count). Default: chosen from the domain's shape. Alone, on one
    /// process, it runs the decomposed code path there (`1x1x1`).
    #[arg(long)]
    procs: Option<String>,
}

#[derive(Subcommand)]
enum Command {
    /// Runs every stage of a scenario.
    Run {
        /// The scenario file (RON).
        scenario: PathBuf,
        /// Output folder. Default `out/<scenario name>`.
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        options: RunOptions,
    },
    /// Continues a run from a restart file, exactly as if it had never stopped.
    Resume {
        /// The restart file (`WriteRestart` or `Restart`).
        restart: PathBuf,
        /// Output folder. Default: the folder the original run wrote into.
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        options: RunOptions,
    },
    /// Parses and validates a scenario, prints its ordered schedule, runs nothing.
    Check {
        /// The scenario file (RON).
        scenario: PathBuf,
    },
}

/// Runs the command the process's arguments give, with the system kinds `kinds`; returns
/// the exit code (0, or the error's: 2 for bad input).
pub fn main(kinds: &Kinds) -> ExitCode {
    let cli = Cli::parse();
    if let Some(cap) = cli.max_memory {
        grist_core::memory::set_cap(cap);
    }
    // Whether this process prints the error (a decomposed run's rank 0 printed it already).
    let mut root = true;
    let result = match cli.command {
        Command::Check { scenario } => check(&scenario, kinds),
        Command::Run {
            scenario,
            out,
            options,
        } => threads_of(options.threads).and_then(|t| {
            let session = session_for(&scenario, options.procs.as_deref())?;
            root = session.ranks.as_ref().is_none_or(|r| r.is_root());
            let loaded = grist_scenario::load_with(&scenario, out.as_deref(), kinds)?;
            let runner = match session.ranks.clone() {
                Some(ranks) => Runner::with_ranks(loaded, t, ranks)?,
                None => Runner::new(loaded, t)?,
            };
            finish(run(runner, options.quiet, root), &session, &mut root)
        }),
        Command::Resume {
            restart,
            out,
            options,
        } => threads_of(options.threads).and_then(|t| {
            let session = session_for(&restart, options.procs.as_deref())?;
            root = session.ranks.as_ref().is_none_or(|r| r.is_root());
            let ranks = session.ranks.clone();
            let runner = Runner::resume_on(&restart, out.as_deref(), t, kinds, ranks)?;
            finish(run(runner, options.quiet, root), &session, &mut root)
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if root {
                eprintln!("{e}");
            }
            ExitCode::from(e.exit_code() as u8)
        }
    }
}

/// The processes of a run of `file` (`--procs`); a bad grid is an invalid input.
fn session_for(
    file: &std::path::Path,
    procs: Option<&str>,
) -> Result<crate::processes::Session, RunError> {
    crate::processes::session(procs).map_err(|e| {
        RunError::Invalid(grist_scenario::ScenarioError::single(
            file,
            None,
            e.to_string(),
        ))
    })
}

/// Ends a run: in a decomposed one, rank 0 prints the error before any process exits (the
/// launcher ends the job when the first process exits non-zero), and `root` is cleared so
/// that it is not printed again.
fn finish(
    result: Result<(), RunError>,
    session: &crate::processes::Session,
    root: &mut bool,
) -> Result<(), RunError> {
    if let Some(ranks) = &session.ranks {
        if let (Err(e), true) = (&result, *root) {
            eprintln!("{e}");
        }
        *root = false;
        ranks.any(false);
    }
    result
}

fn check(file: &std::path::Path, kinds: &Kinds) -> Result<(), RunError> {
    let loaded = grist_scenario::load_with(file, None, kinds)?;
    let sim = loaded.build(1)?;
    for w in sim.warnings() {
        eprintln!("warning: {w}");
    }
    // The step schedule as the simulation built it, in run order.
    print!("{}", grist_core::schedule_table(sim.schedule()));
    let stages = &loaded.plan.scenario.stages;
    println!("{} stage(s), {} particle(s) at step 0", stages.len(), {
        let mut sim = sim;
        sim.particle_count()
    });
    Ok(())
}

/// The thread count asked for, or every core.
fn threads_of(threads: Option<usize>) -> Result<usize, RunError> {
    Ok(threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1))
}

/// Runs the stages of `runner` with progress on the terminal or in log lines. SIGINT and
/// SIGTERM stop it after the current step with a restart file.
fn run(mut runner: Runner, quiet: bool, root: bool) -> Result<(), RunError> {
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flag = stop.clone();
    // Without a handler a signal kills the run as before; the files stay valid either way.
    // The processes of a decomposed run agree on the signal each step (mpirun forwards it).
    if ctrlc::set_handler(move || flag.store(true, std::sync::atomic::Ordering::SeqCst)).is_ok() {
        runner.interrupt_on(stop);
    }
    for w in runner.sim.warnings() {
        eprintln!("warning: {w}");
    }
    let terminal = std::io::stderr().is_terminal() && !quiet;
    // Of a decomposed run's processes, only rank 0 reports.
    let mut progress: Box<dyn Progress> = if !root {
        Box::new(grist_scenario::Silent)
    } else if terminal {
        Box::new(Bar::default())
    } else {
        Box::new(Log::default())
    };
    let before = runner.sim.warnings().len();
    let result = runner.run(progress.as_mut());
    for w in &runner.sim.warnings()[before..] {
        eprintln!("warning: {w}");
    }
    let report = result?;
    if !root {
        return Ok(());
    }
    let s = &report.summary;
    eprintln!(
        "done: {} steps, {:.4} s simulated, {} particles, {:.3e} particle-steps/s, {:.1} s wall",
        s.steps, s.simulated_time, s.particles, s.particle_steps_per_second, s.wall_seconds
    );
    eprintln!("output in {}/", report.out_dir.display());
    for f in s.files.iter().filter(|f| f.ends_with(".pvd")) {
        eprintln!("  open in ParaView: {}", report.out_dir.join(f).display());
    }
    Ok(())
}

/// The progress bar on a terminal.
#[derive(Default)]
struct Bar {
    bar: Option<ProgressBar>,
    started: Option<Instant>,
}

impl Progress for Bar {
    fn start(&mut self, total: u64, _particles: usize) {
        let bar = ProgressBar::new(total);
        bar.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} steps  {msg}  ETA {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        self.bar = Some(bar);
        self.started = Some(Instant::now());
    }

    fn step(&mut self, done: u64, time: f64, particles: usize, particle_steps: f64) {
        if let Some(bar) = &self.bar {
            bar.set_position(done);
            if done.is_multiple_of(64) {
                let wall = self.started.map_or(1.0, |s| s.elapsed().as_secs_f64());
                bar.set_message(format!(
                    "t = {time:.4} s  {particles} particles  {:.2e} p-steps/s",
                    particle_steps / wall.max(1e-9)
                ));
            }
        }
    }

    fn finish(&mut self) {
        if let Some(bar) = self.bar.take() {
            // Leaves the bar where the run stopped (a `RunUntil` stage may end early).
            bar.abandon();
        }
    }
}

/// Plain log lines, at most one every five seconds.
#[derive(Default)]
struct Log {
    total: u64,
    started: Option<Instant>,
    last: Option<Instant>,
}

impl Progress for Log {
    fn start(&mut self, total: u64, particles: usize) {
        self.total = total;
        self.started = Some(Instant::now());
        self.last = self.started;
        eprintln!("start: {total} steps, {particles} particles");
    }

    fn step(&mut self, done: u64, time: f64, particles: usize, particle_steps: f64) {
        let now = Instant::now();
        if done != self.total && self.last.is_some_and(|l| now - l < Duration::from_secs(5)) {
            return;
        }
        self.last = Some(now);
        let wall = self.started.map_or(1e-9, |s| (now - s).as_secs_f64());
        let rate = particle_steps / wall.max(1e-9);
        let eta = if done > 0 {
            wall * (self.total - done) as f64 / done as f64
        } else {
            0.0
        };
        eprintln!(
            "step {done}/{}  t = {time:.4} s  {particles} particles  {rate:.3e} particle-steps/s  ETA {eta:.0} s",
            self.total
        );
    }

    fn finish(&mut self) {}
}
