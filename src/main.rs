//! The `flexdyn` command line.

mod cli;

use std::io::Write;

use clap::Parser;
use flexdyn::output::WriteError;

fn main() -> std::process::ExitCode {
    flexdyn::output::remove_temporaries_on_interrupt();
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(report) if report.downcast_ref::<cli::Reported>().is_some() => {
            std::process::ExitCode::FAILURE
        }
        // The reader of our output went away (`| head`): stop quietly, as ripgrep and the
        // coreutils-style tools do; nothing was lost that anyone was reading.
        Err(report)
            if report
                .downcast_ref::<WriteError>()
                .is_some_and(WriteError::is_broken_pipe) =>
        {
            std::process::ExitCode::SUCCESS
        }
        Err(report) => {
            // Standard error may be closed too; there is nobody left to tell then.
            let _ = writeln!(std::io::stderr(), "{report:?}");
            std::process::ExitCode::FAILURE
        }
    }
}
