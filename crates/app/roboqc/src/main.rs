//! The `roboqc` binary: parses the command line, runs the command, prints errors once, and turns
//! the outcome into the exit code CI gates on (0 = ran, nothing at or above `--fail-on`;
//! 1 = ran, something is; 2 = could not run).

mod cli;
mod commands;

use std::io::Write;
use std::process::ExitCode;

use clap::{CommandFactory, Parser};

use crate::cli::{Cli, Command, ConfigCommand, SpecCommand};

/// mimalloc instead of glibc's allocator: the checks allocate many short-lived column vectors
/// on both worker threads, and glibc's malloc/free (with its arena locking and consolidation)
/// took about an eighth of a numeric run's time (`bench/run.sh`). Built with `no_thp` (no
/// `madvise(MADV_HUGEPAGE)` on its arenas): the kernel then zeroed a 2 MiB page at the first
/// touch of each arena region, which cost `roboqc --version` 2.3 ms of its 10 ms.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    // `roboqc __hdf5-worker`: this process is one of the HDF5 reading workers the pipeline
    // starts (libhdf5 serialises every call and a corrupt file can crash it, so HDF5 is read in
    // processes of their own); otherwise this configures the workers for the run.
    #[cfg(feature = "hdf5")]
    if let Some(code) = roboqc_hdf5::init_from_args() {
        return code;
    }
    let cli = Cli::parse();
    let mut stdout = std::io::stdout().lock();
    let outcome = match &cli.command {
        Command::Check(args) => commands::check::run(args, &mut stdout),
        Command::Spec(SpecCommand::Init) => commands::info::spec_init(&mut stdout).map(|()| false),
        Command::Config(ConfigCommand::Show {
            spec,
            dataset,
            format,
        }) => commands::info::config_show(spec, dataset.as_ref(), *format, &mut stdout)
            .map(|()| false),
        Command::Checks { format } => commands::info::checks(*format, &mut stdout).map(|()| false),
        Command::Watch(args) => commands::watch::run(args),
        Command::History(args) => commands::history::history(args, &mut stdout).map(|()| false),
        Command::Show(args) => commands::history::show(args, &mut stdout).map(|()| false),
        Command::Completions { shell } => {
            clap_complete::generate(*shell, &mut Cli::command(), "roboqc", &mut stdout);
            Ok(false)
        }
        Command::Man => clap_mangen::Man::new(Cli::command())
            .render(&mut stdout)
            .map(|()| false)
            .map_err(anyhow::Error::from),
        Command::Explain { check, spec } => {
            commands::info::explain(check, spec, &mut stdout).map(|()| false)
        }
    };
    let _ = stdout.flush();
    match outcome {
        Ok(false) => ExitCode::SUCCESS,
        Ok(true) => ExitCode::from(1),
        // `roboqc checks | head`: the reader left; that is not a failure of ours.
        Err(error)
            if error
                .downcast_ref::<std::io::Error>()
                .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe) =>
        {
            ExitCode::SUCCESS
        }
        Err(error) => {
            let text = format!("{error:#}");
            // Library errors carry their hint after "\nhint: "; print it on its own line.
            let mut stderr = std::io::stderr().lock();
            let _ = writeln!(
                stderr,
                "{} {}",
                console::style("error:").red().bold(),
                text.replace("\nhint:", "\n  hint:")
            );
            ExitCode::from(2)
        }
    }
}
