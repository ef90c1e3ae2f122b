//! The `flexdyn` command line.

mod cli;

use std::io::Write;

use clap::Parser;
use flexdyn::output::WriteError;

/// clap's message with every quoted argument shortened as flexdyn's own errors shorten them
/// (`flexdyn <100 KB>` does not print 100 KB back).
fn elide_quoted(message: &str) -> String {
    let mut out = String::new();
    for (k, piece) in message.split('\'').enumerate() {
        if k > 0 {
            out.push('\'');
        }
        if k % 2 == 1 {
            out.push_str(&flexdyn::input::shown(piece));
        } else {
            out.push_str(piece);
        }
    }
    out
}

fn main() -> std::process::ExitCode {
    flexdyn::output::remove_temporaries_on_interrupt();
    let args = match cli::Cli::try_parse() {
        Ok(args) => args,
        // Help and version go to standard output as clap prints them.
        Err(e) if !e.use_stderr() => e.exit(),
        Err(e) => {
            let text = elide_quoted(&e.render().to_string());
            let _ = write!(std::io::stderr(), "{text}");
            std::process::exit(e.exit_code());
        }
    };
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
