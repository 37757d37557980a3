//! The settings a worker simulates and renders with: from the coordinator's
//! campaign (`worker` section), so that every worker of a campaign behaves
//! the same.

use actaim_objects::folder::FolderSource;
use actaim_sim::{ObserveConfig, SimConfig};
use serde::Deserialize;

use crate::error::{Error, Result};

/// What the coordinator hands every worker.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(default)]
pub struct CampaignSettings {
    /// Simulation and camera.
    pub worker: WorkerSection,
    /// An absolute label threshold, in raw code distance, for every task.
    pub lambda: Option<f32>,
    /// The label threshold per DoF in the encoder's change unit (None: the
    /// default; see [`actaim_encoder::threshold`]).
    pub relative_lambda: Option<f32>,
    /// Campaign name.
    pub campaign: String,
    /// Where the objects come from when not from the library (a folder of
    /// URDF objects, at the same path on every worker).
    pub objects: Option<FolderSource>,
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

    /// The label threshold for an object with `dof` DoFs and an encoder
    /// whose change unit is `unit`.
    pub fn threshold_for(&self, dof: usize, unit: Option<f32>) -> f32 {
        actaim_encoder::label_threshold(self.lambda, self.relative_lambda, dof, unit)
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
        assert_eq!(s.threshold_for(2, None), 0.05);
        let s = CampaignSettings::from_json(r#"{"relative_lambda": 0.5}"#).unwrap();
        assert_eq!(s.threshold_for(2, Some(0.2)), 0.05);
        let s = CampaignSettings::from_json(r#"{"lambda": 0.3, "relative_lambda": 0.5}"#).unwrap();
        assert_eq!(s.threshold_for(2, Some(0.2)), 0.3);
    }
}
