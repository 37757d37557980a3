//! `actaim`: the one command-line tool. Parses arguments, dispatches to a
//! subcommand, prints errors with their causes, and returns an exit code.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    #[cfg(not(feature = "torch"))]
    if let Some(sub) = std::env::args().nth(1)
        && cli::NEED_TORCH.contains(&sub.as_str())
    {
        eprintln!(
            "error: `actaim {sub}` is not in this build: it was built without libtorch \
             (cargo feature `torch`). A default build (cargo build --release) and the \
             actaim-trainer image have it."
        );
        return ExitCode::from(2);
    }
    let args = cli::Cli::parse();
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(false)
        .init();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
