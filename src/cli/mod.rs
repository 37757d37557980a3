//! The subcommands: one file each, a clap struct and a `run`.

mod access;
mod bench;
#[cfg(feature = "torch")]
mod bench_chaos;
mod bench_collect;
mod bench_peers;
mod bench_scale;
mod certs;
mod cluster;
mod collect;
mod coordinator_process;
#[cfg(feature = "torch")]
mod eval;
mod interact;
mod label_sweep;
mod objects;
#[cfg(feature = "torch")]
mod run;
mod select;
mod shards;
mod sheet;
mod sim_worker;
mod store;
mod survey;
#[cfg(feature = "torch")]
mod train;
#[cfg(feature = "torch")]
mod train_campaign;
#[cfg(feature = "torch")]
mod tune;

/// The subcommands a build without libtorch (no `torch` feature) lacks.
#[cfg(not(feature = "torch"))]
pub const NEED_TORCH: [&str; 5] = ["run", "train", "eval", "report", "tune"];

use clap::{Parser, Subcommand};

/// Self-supervised learning of action affordances as interaction modes.
#[derive(Parser, Debug)]
#[command(name = "actaim", version, about, long_about = None)]
#[cfg_attr(
    not(feature = "torch"),
    command(
        after_help = "This build has no libtorch (built without the `torch` feature): \
        run, train, eval, report and bench train are absent. A default build and the \
        actaim-trainer image have them."
    )
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// The main job on embedded defaults: collect, train, evaluate against
    /// the baselines and write the report (resumes when rerun).
    #[cfg(feature = "torch")]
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
    #[cfg(feature = "torch")]
    Train(train::TrainCommand),
    /// Evaluate a run folder's models on the three test splits.
    #[cfg(feature = "torch")]
    Eval(eval::EvalArgs),
    /// Write a run folder's report (report.md, metrics.json, figures).
    #[cfg(feature = "torch")]
    Report(eval::ReportArgs),
    /// Score inference settings on the validation split (training objects,
    /// unseen views): how the defaults were chosen.
    #[cfg(feature = "torch")]
    Tune(tune::TuneArgs),
    /// Cluster helpers: make the shared secrets, probe the coordinator.
    #[command(subcommand)]
    Cluster(cluster::ClusterCommand),
    /// Measure the hot paths on one core.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        #[cfg(feature = "torch")]
        Command::Run(a) => run::run(a),
        Command::Survey(a) => survey::run(a),
        #[cfg(feature = "torch")]
        Command::Eval(a) => eval::eval(&a).map(|_| ()),
        #[cfg(feature = "torch")]
        Command::Report(a) => eval::report(&a).map(|_| ()),
        #[cfg(feature = "torch")]
        Command::Tune(a) => tune::tune(&a).map(|_| ()),
        Command::Objects(c) => objects::run(c),
        Command::Interact(a) => interact::run(a),
        Command::Coordinator(a) => collect::coordinator(a),
        Command::Worker(a) => collect::worker(a),
        Command::Collect(a) => collect::collect(a),
        Command::Shards(c) => shards::run(c),
        #[cfg(feature = "torch")]
        Command::Train(c) => train::run(c),
        Command::Cluster(c) => cluster::run(c),
        Command::Bench(c) => bench::run(c),
    }
}
