//! The subcommands: one file each, a clap struct and a `run`.

mod bench;
mod bench_collect;
mod collect;
mod eval;
mod interact;
mod objects;
mod run;
mod select;
mod shards;
mod sheet;
mod store;
mod survey;
mod token;
mod train;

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
    /// The main job on embedded defaults: collect, train, evaluate against
    /// the baselines and write the report (resumes when rerun).
    Run(run::RunArgs),
    /// Render every object of the library and interact with it at random;
    /// write pictures and a table.
    Survey(survey::SurveyArgs),
    /// The object library: list, render, export and load URDF.
    #[command(subcommand)]
    Objects(objects::ObjectsCommand),
    /// Execute one action on one object and report what moved.
    Interact(interact::InteractArgs),
    /// Run the collection coordinator (gRPC).
    Coordinator(collect::CoordinatorArgs),
    /// Run a collection worker against a coordinator.
    Worker(collect::WorkerArgs),
    /// Collect a campaign on this machine: a coordinator and local workers.
    Collect(collect::CollectArgs),
    /// Inspect and recover MCAP shards.
    #[command(subcommand)]
    Shards(shards::ShardsCommand),
    /// Train the depth autoencoder, the ActAIM model or its goal-conditional
    /// fine-tuning from committed shards.
    #[command(subcommand)]
    Train(train::TrainCommand),
    /// Evaluate a run folder's models on the three test splits.
    Eval(eval::EvalArgs),
    /// Write a run folder's report (report.md, metrics.json, figures).
    Report(eval::ReportArgs),
    /// Measure the hot paths on one core.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run(a) => run::run(a),
        Command::Survey(a) => survey::run(a),
        Command::Eval(a) => eval::eval(&a).map(|_| ()),
        Command::Report(a) => eval::report(&a).map(|_| ()),
        Command::Objects(c) => objects::run(c),
        Command::Interact(a) => interact::run(a),
        Command::Coordinator(a) => collect::coordinator(a),
        Command::Worker(a) => collect::worker(a),
        Command::Collect(a) => collect::collect(a),
        Command::Shards(c) => shards::run(c),
        Command::Train(c) => train::run(c),
        Command::Bench(c) => bench::run(c),
    }
}
