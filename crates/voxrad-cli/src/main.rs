//! `voxrad`: the command-line front end of the voxrad library.
//!
//! Deliberately thin: it parses arguments, shows progress, maps errors to exit codes
//! (0 ok, 2 bad input, 1 anything else) and calls the library for all real work.

mod args;
mod bench;
#[cfg(feature = "mpi")]
mod cluster;
mod commands;
mod progress;
mod relight;

use std::panic::{self, AssertUnwindSafe};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::Parser;
use voxrad::scene::Scene;

use crate::args::{Cli, Command};

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(err) => return clap_exit(&err),
    };
    install_panic_hook();
    voxrad::base::memory::return_large_blocks();
    // Under an MPI launcher: this rank's place in the job, MPI finalised when dropped.
    #[cfg(feature = "mpi")]
    let universe = cluster::start();
    #[cfg(unix)]
    stop_on_signals();
    let result = panic::catch_unwind(AssertUnwindSafe(|| run(cli)));
    if STOPPING.load(std::sync::atomic::Ordering::SeqCst) {
        // A signal arrived: what failed since (a write refused, a bench row killed) is
        // its consequence. The handler prints the one line and exits with 128 + signal.
        loop {
            std::thread::park();
        }
    }
    let code = match result {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(err)) => {
            // The run's end is this error: a signal from here on (mpirun stopping the
            // other ranks of a failed job) must not add a second line.
            ENDING.store(true, Ordering::SeqCst);
            let input = err
                .downcast_ref::<voxrad::Error>()
                .is_some_and(voxrad::Error::is_input);
            let code = if input { 2 } else { 1 };
            // In a cluster the error is printed once, by one rank (see `cluster`).
            #[cfg(feature = "mpi")]
            if let Some(quiet) = cluster::on_error(&err, code) {
                drop(universe);
                return ExitCode::from(quiet);
            }
            report(&err);
            ExitCode::from(code)
        }
        // The panic hook has printed the one error line. In a cluster the other ranks
        // may wait for this one: stop them.
        Err(_) => {
            #[cfg(feature = "mpi")]
            if cluster::place().is_some_and(|p| p.ranks > 1) {
                cluster::abort(1);
            }
            ExitCode::from(1)
        }
    };
    #[cfg(feature = "mpi")]
    drop(universe);
    code
}

/// Print the one `error:` line (naming the rank in a cluster, but for rank 0).
fn report(err: &anyhow::Error) {
    #[cfg(feature = "mpi")]
    cluster::report(err);
    #[cfg(not(feature = "mpi"))]
    eprintln!("error: {}", voxrad::base::one_line(&format!("{err:#}")));
}

/// Whether this process talks to the user and writes outputs: always in a plain run;
/// rank 0 only in a cluster.
pub(crate) fn leads() -> bool {
    #[cfg(feature = "mpi")]
    return cluster::leads();
    #[cfg(not(feature = "mpi"))]
    true
}

/// Report a clap error as one `error: ...` line (help and version print as clap formats them).
fn clap_exit(err: &clap::Error) -> ExitCode {
    if !err.use_stderr() {
        // --help, --version: not errors.
        let _ = err.print();
        return ExitCode::SUCCESS;
    }
    if err.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
        // Bare `voxrad`: show what it can do, still a usage error.
        let _ = err.print();
        return ExitCode::from(2);
    }
    let text = err.to_string();
    let mut message = String::new();
    for line in text.lines().map(str::trim) {
        if line.starts_with("Usage:") || line.starts_with("For more information") {
            break;
        }
        if line.is_empty() {
            continue;
        }
        if !message.is_empty() {
            message.push_str(if message.ends_with(':') { " " } else { "; " });
        }
        message.push_str(line);
    }
    let message = message.strip_prefix("error: ").unwrap_or(&message);
    eprintln!("error: {message} (see 'voxrad --help')");
    ExitCode::from(u8::try_from(err.exit_code()).unwrap_or(2))
}

/// A panic is a bug, but the user still gets one `error:` line and exit code 1, not a
/// backtrace dump (several worker threads may panic; only the first is reported).
fn install_panic_hook() {
    static REPORTED: AtomicBool = AtomicBool::new(false);
    panic::set_hook(Box::new(|info| {
        if REPORTED.swap(true, Ordering::SeqCst) {
            return;
        }
        let payload = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        let location = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        eprintln!(
            "error: internal error: {}{location}",
            voxrad::base::one_line(&payload)
        );
    }));
}

/// On SIGINT or SIGTERM, remove the outputs being written (and stop a benchmark's child),
/// then exit with 128 + the signal's number (130 for Ctrl-C). Outputs are written only at
/// the end and atomically, so what is left is either complete or nothing; a checkpoint
/// already saved stays valid.
/// Set once the run ends in an error, which is its one line.
static ENDING: AtomicBool = AtomicBool::new(false);

/// Set by the signal handler before it removes unfinished outputs.
static STOPPING: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[cfg(unix)]
fn stop_on_signals() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    // Without the watcher a signal still ends the run, only without the clean-up.
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            STOPPING.store(true, std::sync::atomic::Ordering::SeqCst);
            voxrad::base::files::abandon_writes();
            bench::stop_child();
            let name = if signal == SIGINT {
                "SIGINT"
            } else {
                "SIGTERM"
            };
            // Start on a clean line if the progress bar is drawn.
            let clear = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
                "\r\x1b[2K"
            } else {
                ""
            };
            // Every rank of a cluster gets the signal; rank 0 speaks for the job.
            if leads() && !ENDING.load(Ordering::SeqCst) {
                eprintln!("{clear}error: stopped by {name}; unfinished outputs removed");
            }
            std::process::exit(128 + signal);
        }
    });
}

pub(crate) fn input(message: impl Into<String>) -> anyhow::Error {
    voxrad::Error::input(message).into()
}

fn run(cli: Cli) -> anyhow::Result<()> {
    #[cfg(feature = "mpi")]
    if cluster::place().is_some_and(|p| p.ranks > 1) {
        // Only a solve is shared; anything else would run (and write) once a rank.
        let name = match cli.command {
            Command::Render(_) | Command::Solve(_) => None,
            Command::Relight(_) => Some("relight"),
            Command::Scenes => Some("scenes"),
            Command::Bench(_) | Command::BenchRow(_) => Some("bench"),
        };
        if let Some(name) = name {
            return Err(input(format!(
                "voxrad {name}: runs on one process; start it without mpirun \
                 (only solve and render share their work among ranks)"
            )));
        }
    }
    match cli.command {
        Command::Scenes => {
            let names = Scene::builtin_names();
            let width = names.iter().map(|(name, _)| name.len()).max().unwrap_or(0);
            for (name, description) in names {
                println!("{name:width$}  {description}");
            }
            Ok(())
        }
        Command::Render(args) => commands::render(&args),
        Command::Solve(args) => commands::solve(&args),
        Command::Relight(args) => relight::relight(&args),
        Command::Bench(args) => bench::run(&args),
        Command::BenchRow(args) => bench::run_row(&args),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cli_definition_is_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }

    #[test]
    fn zero_counts_are_input_errors() {
        let err = args::positive("--resolution", Some(0u32)).unwrap_err();
        assert_eq!(err.to_string(), "--resolution: must be at least 1");
        assert!(
            err.downcast_ref::<voxrad::Error>()
                .is_some_and(voxrad::Error::is_input)
        );
        assert!(args::positive("--resolution", Some(1u32)).is_ok());
        assert!(args::positive::<u32>("--resolution", None).is_ok());
    }
}
