//! `actaim train campaign`: the trainer's part of a cluster's campaign, as
//! one long-running command (the trainer container runs it): wait for the
//! bootstrap, train the depth autoencoder on its shards and publish it,
//! wait for the campaign to finish, then train ActAIM on exactly the
//! shards the coordinator committed. Rerun after a crash, each step finds
//! its work done (or resumes its checkpoint).

use std::path::{Path, PathBuf};
use std::time::Duration;

use actaim_proto::v1 as pb;
use actaim_store::ShardSet;
use actaim_trainer::model::Backbone;
use actaim_trainer::train::{TrainOptions, train_actaim, train_autoencoder};
use anyhow::Context;
use clap::Args;

use super::access::AccessArgs;
use super::store::{S3Args, committed_list};
use super::train::{Common, plot_curves, print_summary, publish};
use actaim_worker::client::Access;

/// `actaim train campaign`.
#[derive(Args, Debug)]
pub struct CampaignArgs {
    /// The campaign's coordinator, e.g. http://coordinator:50051.
    #[arg(long)]
    coordinator: String,
    /// Run folder: autoencoder/ and actaim/ inside.
    #[arg(long)]
    out: PathBuf,
    /// Seconds between status polls.
    #[arg(long, default_value_t = 5.0)]
    poll_s: f64,
    #[command(flatten)]
    s3: S3Args,
    #[command(flatten)]
    access: AccessArgs,
    #[command(flatten)]
    common: Common,
}

/// Runs the trainer's part of the campaign.
pub fn run(a: &CampaignArgs) -> anyhow::Result<()> {
    let access = a.access.access()?;
    let url = a.coordinator.as_str();
    let poll = Duration::from_secs_f64(a.poll_s.max(0.1));
    let encoder_dir = a.out.join("autoencoder");
    let bundle = encoder_dir.join("encoder.safetensors");
    let status = wait_for(url, &access, poll, "the bootstrap", |s| {
        s.phase != "bootstrap" || s.encoder_version > 0
    })?;
    if status.encoder_version == 0 {
        let shards = shards_of(url, &access, &a.s3)?;
        let options = a.common.options(TrainOptions::autoencoder());
        let s = train_autoencoder(&shards, &encoder_dir, &options, 128, a.common.device)?;
        print_summary(&s, &plot_curves(&s)?);
        let version = publish(url, &access, &s.encoder)?;
        println!(
            "published {} as encoder version {version}",
            s.encoder.display()
        );
    } else if !bundle.exists() {
        // Published by an earlier run of this trainer whose folder is gone,
        // or by an operator: label-time and training-time encoders must be
        // the same, so take the coordinator's.
        fetch_encoder(url, &access, status.encoder_version, &bundle)?;
    }
    let done = wait_for(url, &access, poll, "the campaign to finish", |s| {
        s.phase == "done"
    })?;
    tracing::info!(
        completed = done.actions_completed,
        successes = done.successes,
        "campaign done; training ActAIM"
    );
    let shards = shards_of(url, &access, &a.s3)?;
    let options = a.common.options(TrainOptions::actaim());
    let s = train_actaim(
        &shards,
        &bundle,
        &a.out.join("actaim"),
        &options,
        Backbone::default(),
        a.common.device,
    )?;
    print_summary(&s, &plot_curves(&s)?);
    Ok(())
}

fn shards_of(url: &str, access: &Access, s3: &S3Args) -> anyhow::Result<std::sync::Arc<ShardSet>> {
    let entries = committed_list(url, access)?;
    Ok(std::sync::Arc::new(ShardSet::from_entries(
        entries,
        &format!("the shards committed at {url}"),
        &s3.options(),
    )))
}

/// Polls the campaign's status until `ready`; a coordinator that is away
/// (restarting) is waited for.
fn wait_for(
    url: &str,
    access: &Access,
    poll: Duration,
    what: &str,
    ready: impl Fn(&pb::CampaignStatusResponse) -> bool,
) -> anyhow::Result<pb::CampaignStatusResponse> {
    super::collect::runtime()?.block_on(async {
        let client = actaim_worker::client::connect(url, access)?;
        let mut said = false;
        loop {
            let status = super::cluster::campaign_status(&client, Duration::from_secs(3600))
                .await
                .with_context(|| format!("asking {url} for the campaign's status"))?;
            if ready(&status) {
                return anyhow::Ok(status);
            }
            if !said {
                tracing::info!(
                    phase = status.phase,
                    completed = status.actions_completed,
                    total = status.actions_total,
                    "waiting for {what}"
                );
                said = true;
            }
            tokio::time::sleep(poll).await;
        }
    })
}

/// Writes the coordinator's encoder `version` to `path` (atomically).
fn fetch_encoder(url: &str, access: &Access, version: u32, path: &Path) -> anyhow::Result<()> {
    let bytes = super::collect::runtime()?.block_on(async {
        let client = actaim_worker::client::connect(url, access)?;
        actaim_worker::client::fetch_encoder_bytes(&client, version, Duration::from_secs(600))
            .await
            .with_context(|| format!("fetching encoder {version} from {url}"))
    })?;
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let tmp = path.with_extension("part");
    std::fs::write(&tmp, &bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))?;
    tracing::info!(version, path = %path.display(), "fetched the coordinator's encoder");
    Ok(())
}
