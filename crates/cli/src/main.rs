//! The `squeeze` binary: every subcommand is a thin layer over the library crates.
//!
//! Exit codes: 0 success, 2 invalid input (bad config, bad mesh, out-of-range flag) or any other
//! failure that stopped the command, 3 a simulation that ended `unstable`.

use clap::{Parser, Subcommand};

/// `println!` for a command's output. A closed stdout (`squeeze ... | head -1`) is no error: the
/// output nobody reads is dropped and the command goes on to its end (its files are written, its
/// exit code stands).
macro_rules! outln {
    ($($t:tt)*) => {
        $crate::stdout_line(format_args!($($t)*))
    };
}

mod bench_cmd;
mod membrane_cmd;
mod num;
mod outdir;
mod run_cmd;
mod sweep_cmd;
mod theory_cmd;
mod theory_output;
mod units_cmd;

#[derive(Parser)]
#[command(
    name = "squeeze",
    version,
    about = "Deformable containers squeezed through a constriction: lattice Boltzmann + immersed boundary + FEM membranes, and the limiting models"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a config: the fluid alone to steady state, or a container through the channel.
    Run(run_cmd::RunArgs),
    /// Parameter sweeps (grid or bisected boundary) and phase diagrams of coupled runs.
    Sweep(sweep_cmd::SweepArgs),
    /// Speed benchmarks (not tests).
    Bench(bench_cmd::BenchArgs),
    /// Write a reference mesh (icosphere or red blood cell) and print its quality report.
    Mesh(membrane_cmd::MeshArgs),
    /// Energies and forces of a deformed mesh against its reference.
    Energy(membrane_cmd::EnergyArgs),
    /// The limiting models: energy, barrier, trajectory, critical, phase, spine, figures.
    Theory(theory_cmd::TheoryArgs),
    /// Lattice-to-SI unit conversion.
    Units(units_cmd::UnitsArgs),
}

fn main() {
    squeeze_plot::register_fonts();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => run_cmd::run(a),
        Command::Sweep(a) => sweep_cmd::run(a),
        Command::Bench(a) => bench_cmd::run(a),
        Command::Mesh(a) => membrane_cmd::mesh(a),
        Command::Energy(a) => membrane_cmd::energy(a),
        Command::Theory(a) => theory_cmd::run(a),
        Command::Units(a) => units_cmd::units(a),
    };
    if let Err(e) = result {
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), "error: {e:#}");
        let unstable = matches!(
            e.downcast_ref::<squeeze_sim::SimError>(),
            Some(squeeze_sim::SimError::Unstable { .. })
        );
        std::process::exit(if unstable { 3 } else { 2 });
    }
}

/// Runs `f` on a rayon pool of `threads` workers (0: all cores).
pub(crate) fn with_threads<R: Send>(
    threads: usize,
    f: impl FnOnce() -> anyhow::Result<R> + Send,
) -> anyhow::Result<R> {
    if threads == 0 {
        return f();
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| anyhow::anyhow!("cannot start {threads} threads: {e}"))?;
    pool.install(f)
}

static STDOUT_CLOSED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Writes one line to stdout (see `outln!`): a broken pipe silences the rest of the output; any
/// other failure to write is reported once on stderr.
pub(crate) fn stdout_line(args: std::fmt::Arguments) {
    use std::io::Write as _;
    use std::sync::atomic::Ordering;
    if STDOUT_CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(args).and_then(|_| out.write_all(b"\n")) {
        STDOUT_CLOSED.store(true, Ordering::Relaxed);
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            let _ = writeln!(std::io::stderr(), "warning: writing to stdout: {e}");
        }
    }
}

/// Prints a warning on stderr (never fails).
pub(crate) fn warn(msg: &str) {
    use std::io::Write as _;
    let _ = writeln!(std::io::stderr(), "warning: {msg}");
}
