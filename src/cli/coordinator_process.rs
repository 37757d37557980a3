//! A coordinator process of this binary on loopback, for the benches that
//! measure or torment one: started, its address read from its first line,
//! killed when dropped.

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use anyhow::{Context, bail};

/// What a coordinator process is started with.
pub struct CoordinatorSpec {
    /// The campaign file.
    pub campaign: PathBuf,
    /// Its redb folder (the same on every restart).
    pub data: PathBuf,
    /// Published at start, so that leases start at once.
    pub encoder: PathBuf,
    /// Its log (stderr), appended to across restarts; none: discarded.
    pub log: Option<PathBuf>,
    /// `RUST_LOG` for it.
    pub log_filter: &'static str,
}

/// A running coordinator.
pub struct CoordinatorProcess {
    pub child: Child,
    /// `http://127.0.0.1:PORT`.
    pub url: String,
    /// Its port (a restart listens on it again).
    #[cfg_attr(not(feature = "torch"), allow(dead_code))] // only bench chaos restarts one
    pub port: u16,
}

impl CoordinatorProcess {
    /// Starts one listening on `port` (0: any free port).
    pub fn start(spec: &CoordinatorSpec, port: u16) -> anyhow::Result<Self> {
        let stderr = match &spec.log {
            Some(p) => Stdio::from(
                std::fs::OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(p)
                    .with_context(|| format!("opening {}", p.display()))?,
            ),
            None => Stdio::null(),
        };
        let mut child = Command::new(std::env::current_exe()?)
            .arg("coordinator")
            .arg("--campaign")
            .arg(&spec.campaign)
            .args(["--listen", &format!("127.0.0.1:{port}")])
            .args(["--metrics", "127.0.0.1:0"])
            .arg("--data")
            .arg(&spec.data)
            .arg("--encoder")
            .arg(&spec.encoder)
            .arg("--insecure-no-auth")
            .env("RUST_LOG", spec.log_filter)
            .stdout(Stdio::piped())
            .stderr(stderr)
            .spawn()
            .context("starting a coordinator")?;
        let stdout = child.stdout.take().context("coordinator stdout")?;
        let mut line = String::new();
        std::io::BufReader::new(stdout).read_line(&mut line)?;
        let Some(addr) = line.trim().strip_prefix("listening on ") else {
            let _ = child.kill();
            let _ = child.wait();
            bail!(
                "the coordinator did not start (it said {line:?}; its log: {})",
                spec.log
                    .as_deref()
                    .map_or("none".into(), |p| p.display().to_string())
            );
        };
        let port = addr
            .rsplit(':')
            .next()
            .and_then(|p| p.parse().ok())
            .with_context(|| format!("no port in {addr:?}"))?;
        Ok(Self {
            url: format!("http://{addr}"),
            port,
            child,
        })
    }

    /// CPU seconds (user + system) used so far.
    pub fn cpu_s(&self) -> anyhow::Result<f64> {
        let stat = std::fs::read_to_string(format!("/proc/{}/stat", self.child.id()))?;
        // Fields after the command name (which is in parentheses).
        let rest = stat.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
        let f: Vec<&str> = rest.split_whitespace().collect();
        let ticks = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
        // utime and stime are fields 14 and 15 of stat, 12 and 13 here; in
        // USER_HZ, which Linux fixes at 100 for user space.
        Ok((ticks(11) + ticks(12)) / 100.0)
    }
}

impl Drop for CoordinatorProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Writes `text` as `dir/campaign.toml` and a random encoder beside it:
/// the files a bench coordinator starts from, with its data in
/// `dir/state`.
pub fn bench_spec(dir: &Path, text: &str, log: Option<PathBuf>) -> anyhow::Result<CoordinatorSpec> {
    let campaign = dir.join("campaign.toml");
    std::fs::write(&campaign, text)?;
    // Labels need an encoder; any one lets leases start.
    let encoder = dir.join("encoder.safetensors");
    std::fs::write(&encoder, super::bench_collect::random_encoder_bytes()?)?;
    Ok(CoordinatorSpec {
        campaign,
        data: dir.join("state"),
        encoder,
        log,
        log_filter: "error",
    })
}
