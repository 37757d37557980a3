//! The settings a worker simulates and renders with: from the coordinator's
//! campaign (`worker` section), so that every worker of a campaign behaves
//! the same.

use actaim_sim::{ObserveConfig, SimConfig};
use serde::Deserialize;

use crate::error::{Error, Result};

/// What the coordinator hands every worker.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(default)]
pub struct CampaignSettings {
    /// Simulation and camera.
    pub worker: WorkerSection,
    /// Label threshold (None: 0.1 / DoF).
    pub lambda: Option<f32>,
    /// Campaign name.
    pub campaign: String,
}

/// The campaign's `worker` section.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorkerSection {
    /// Physics and primitive.
    pub sim: SimConfig,
    /// Camera, TSDF, point cloud.
    pub observe: ObserveConfig,
    /// Fuse each task's TSDF from its own view only, as the test setting
    /// observes (default: all five views, as the paper trains).
    pub single_view_tsdf: bool,
}

impl CampaignSettings {
    /// Parses the coordinator's JSON.
    pub fn from_json(text: &str) -> Result<Self> {
        let s: Self = serde_json::from_str(text)
            .map_err(|e| Error::Protocol(format!("campaign settings: {e}")))?;
        s.worker.sim.validate()?;
        Ok(s)
    }

    /// The label threshold for an object with `dof` DoFs.
    pub fn lambda_for(&self, dof: usize) -> f32 {
        self.lambda.unwrap_or(0.1 / dof.max(1) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_worker_section_reads_its_fields_and_refuses_unknown_ones() {
        let s = CampaignSettings::from_json(r#"{"worker": {"single_view_tsdf": true}}"#).unwrap();
        assert!(s.worker.single_view_tsdf);
        assert!(
            !CampaignSettings::from_json("{}")
                .unwrap()
                .worker
                .single_view_tsdf
        );
        let e = CampaignSettings::from_json(r#"{"worker": {"single_view": true}}"#)
            .err()
            .unwrap();
        assert!(e.to_string().contains("single_view"), "{e}");
        assert_eq!(s.lambda_for(2), 0.05);
    }
}
