//! The subcommands: one file each, a clap struct and a `run`.

mod bench;
mod interact;
mod objects;
mod pipeline;
mod select;
mod sheet;

use clap::{Parser, Subcommand};

/// Self-supervised learning of action affordances as interaction modes.
#[derive(Parser, Debug)]
#[command(name = "actaim", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// The main job on embedded defaults: render every object of the
    /// library and interact with it at random; write pictures and a table.
    Run(pipeline::RunArgs),
    /// The object library: list, render, export and load URDF.
    #[command(subcommand)]
    Objects(objects::ObjectsCommand),
    /// Execute one action on one object and report what moved.
    Interact(interact::InteractArgs),
    /// Measure the hot paths on one core.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run(a) => pipeline::run(a),
        Command::Objects(c) => objects::run(c),
        Command::Interact(a) => interact::run(a),
        Command::Bench(c) => bench::run(c),
    }
}
