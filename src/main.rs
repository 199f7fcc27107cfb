#![allow(clippy::needless_range_loop)]
//! The `forestcl` command line.

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    match cli::run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("forestcl: error: {e:#}");
            ExitCode::from(1)
        }
    }
}
