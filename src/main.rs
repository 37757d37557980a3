//! `actaim`: the one command-line tool. Parses arguments, dispatches to a
//! subcommand, prints errors with their causes, and returns an exit code.

mod cli;

use std::process::ExitCode;

use clap::Parser;

/// Re-executes this binary once with glibc's allocator tuned for libtorch
/// ([`actaim_trainer::device::MALLOC_TUNABLES`]: glibc reads them only at
/// start-up). Not when `GLIBC_TUNABLES` is set already (the user's choice,
/// or this re-execution); if the exec fails, runs on as it is.
#[cfg(all(feature = "torch", target_os = "linux", target_env = "gnu"))]
fn with_malloc_tunables() {
    use std::os::unix::process::CommandExt;
    if std::env::var_os("GLIBC_TUNABLES").is_some() {
        return;
    }
    let Ok(exe) = std::env::current_exe() else {
        return;
    };
    // Returns only if the exec failed.
    let _ = std::process::Command::new(exe)
        .args(std::env::args_os().skip(1))
        .env("GLIBC_TUNABLES", actaim_trainer::device::MALLOC_TUNABLES)
        .exec();
}

fn main() -> ExitCode {
    #[cfg(all(feature = "torch", target_os = "linux", target_env = "gnu"))]
    with_malloc_tunables();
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
