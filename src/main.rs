//! The `cavsim` command line: a thin front end over the library.

use clap::Parser;
use std::process::ExitCode;

/// Large blocks on transparent huge pages (a million vehicles' set-up).
#[global_allocator]
static ALLOC: cavsim::sim::HugePages = cavsim::sim::HugePages;

fn main() -> ExitCode {
    #[cfg(unix)]
    // SAFETY: setting a signal disposition before any thread starts
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = cavsim::cli::app::Cli::parse();
    match cavsim::cli::app::dispatch(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
