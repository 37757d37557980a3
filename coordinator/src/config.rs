//! The campaign: which tasks, how many rounds and actions, the sampler's
//! settings, leases, and the settings handed to every worker. Read from TOML;
//! every field has a sound default, so an empty file is a valid campaign.

use std::path::{Path, PathBuf};

use actaim_objects::folder::{FolderSelection, FolderSource, FolderSplit};
use actaim_objects::{Category, Front, Split};
use actaim_sampler::SamplerConfig;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::records::{MAX_ACTIONS_PER_TASK_ROUND, MAX_ROUNDS};

/// Which (object, state, view) tasks the campaign covers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TaskSelection {
    /// Categories (default: the nine training categories).
    pub categories: Vec<Category>,
    /// Instances per category (default: the training ones, 0-5).
    pub instances: Vec<u32>,
    /// Initial states (default: the training ones, 0-2).
    pub states: Vec<u32>,
    /// Camera views (default: all five).
    pub views: Vec<u32>,
    /// Keep only tasks of the training split (default true: test objects and
    /// states never leak into collection by accident).
    pub train_split_only: bool,
    /// A folder of your own URDF objects (one sub-folder per object,
    /// PartNet-Mobility's layout) in place of the library: `categories` and
    /// `instances` are then ignored. Relative to the campaign file.
    pub urdf_dir: Option<PathBuf>,
    /// With `urdf_dir`: the object ids (sub-folder names) to use; empty:
    /// every object of the folder.
    pub objects: Vec<String>,
    /// With `urdf_dir`: the category of objects without a `meta.json`
    /// `model_cat`.
    pub category: Option<String>,
    /// With `urdf_dir`: where the objects' fronts face in their URDF frames
    /// (`+x`, `-x`, `+y`, `-y`); default: by the placement rule (PartNet-
    /// Mobility `-x`, else `+x`).
    pub front: Option<Front>,
    /// With `urdf_dir`: the test splits over its objects (object ids held
    /// out as unseen instances, categories as unseen categories).
    pub split: FolderSplit,
}

impl Default for TaskSelection {
    fn default() -> Self {
        Self {
            categories: Category::ALL
                .into_iter()
                .filter(|c| !c.is_unseen())
                .collect(),
            instances: (0..actaim_objects::split::TRAIN_INSTANCES).collect(),
            states: (0..actaim_objects::split::TRAIN_STATES).collect(),
            views: (0..5).collect(),
            train_split_only: true,
            urdf_dir: None,
            objects: Vec::new(),
            category: None,
            front: None,
            split: FolderSplit::default(),
        }
    }
}

/// A campaign.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CampaignConfig {
    /// A name for logs and status.
    pub name: String,
    /// Seed of every random draw of the campaign.
    pub seed: u64,
    /// The tasks.
    pub tasks: TaskSelection,
    /// Adaptive rounds per task, round 0 (random) included. The public
    /// ActAIM code runs 8 rounds of 200 actions.
    pub rounds: u32,
    /// Sampler settings: actions per round M, eps, K_max, EM.
    pub sampler: SamplerConfig,
    /// Random, unlabeled actions per task before any encoder exists; their
    /// shards train the depth autoencoder and measure its change unit. They
    /// carry no label (encoder version 0): training ActAIM skips them.
    pub bootstrap_actions_per_task: u32,
    /// An absolute label threshold on ||E(D1) - E(D0)||, in raw code
    /// distance, for every task; `None`: `relative_lambda`.
    pub lambda: Option<f32>,
    /// The label threshold per DoF in the encoder's change unit, measured
    /// by the trainer on the bootstrap (see `actaim_encoder::threshold`):
    /// `relative_lambda / DoF x unit`; `None`: the default there. An encoder
    /// without a unit (a random one) is thresholded at 0.1 / DoF in raw code
    /// distance, as the public code does.
    pub relative_lambda: Option<f32>,
    /// Seconds a lease lives without an extension.
    pub lease_timeout_s: f32,
    /// Most actions in one lease.
    pub max_batch: u32,
    /// Settings every worker simulates and renders with (the `sim` and
    /// `observe` sections of the worker's configuration), passed through as
    /// JSON: the coordinator knows nothing of simulation or rendering.
    pub worker: serde_json::Value,
}

impl Default for CampaignConfig {
    fn default() -> Self {
        Self {
            name: "default".into(),
            seed: 0,
            tasks: TaskSelection::default(),
            rounds: 4,
            sampler: SamplerConfig::default(),
            bootstrap_actions_per_task: 16,
            lambda: None,
            relative_lambda: None,
            lease_timeout_s: 30.0,
            max_batch: 64,
            worker: serde_json::Value::Object(serde_json::Map::new()),
        }
    }
}

/// The embedded default campaign (`coordinator/campaigns/default.toml`).
pub const DEFAULT_CAMPAIGN_TOML: &str = include_str!("../campaigns/default.toml");

/// The embedded campaign of the main job (`coordinator/campaigns/pipeline.toml`):
/// bootstrap for the autoencoder, then labeled adaptive rounds.
pub const PIPELINE_CAMPAIGN_TOML: &str = include_str!("../campaigns/pipeline.toml");

impl CampaignConfig {
    /// The embedded default campaign.
    pub fn embedded_default() -> Result<Self> {
        Self::from_toml_str(DEFAULT_CAMPAIGN_TOML)
    }

    /// The embedded campaign of the main job.
    pub fn embedded_pipeline() -> Result<Self> {
        Self::from_toml_str(PIPELINE_CAMPAIGN_TOML)
    }

    /// Reads a TOML campaign.
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::Config(format!("{}: {e}", path.display())))?;
        let mut config = Self::from_toml_str(&text)
            .map_err(|e| Error::Config(format!("{}: {e}", path.display())))?;
        // A folder named relative to the campaign file, made absolute so
        // that workers started elsewhere find it too.
        if let Some(dir) = &config.tasks.urdf_dir {
            let base = path.parent().unwrap_or(Path::new("."));
            let joined = base.join(dir);
            let dir = std::path::absolute(&joined).unwrap_or(joined);
            if !dir.is_dir() {
                return Err(Error::Config(format!(
                    "{}: urdf_dir {} is not a folder",
                    path.display(),
                    dir.display()
                )));
            }
            config.tasks.urdf_dir = Some(dir);
        }
        Ok(config)
    }

    /// Where the objects come from, when not from the library.
    pub fn folder_source(&self) -> Option<FolderSource> {
        self.tasks.urdf_dir.as_ref().map(|dir| FolderSource {
            dir: dir.clone(),
            front: self.tasks.front,
        })
    }

    /// The campaign's folder objects and their test splits, if it collects
    /// over a folder (what the evaluation's test set is drawn from).
    pub fn folder_selection(&self) -> Option<FolderSelection> {
        self.folder_source().map(|source| FolderSelection {
            source,
            objects: self.tasks.objects.clone(),
            category: self.tasks.category.clone(),
            split: self.tasks.split.clone(),
        })
    }

    /// Parses a TOML campaign.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let config: Self = toml::from_str(text).map_err(|e| Error::Config(e.to_string()))?;
        config.validate()?;
        Ok(config)
    }

    /// Rejects campaigns that cannot run.
    pub fn validate(&self) -> Result<()> {
        self.sampler
            .validate()
            .map_err(|e| Error::Config(e.to_string()))?;
        if self.rounds == 0 {
            return Err(Error::Config("rounds must be >= 1".into()));
        }
        if self.rounds > MAX_ROUNDS {
            return Err(Error::Config(format!(
                "rounds must be <= {MAX_ROUNDS}, got {}",
                self.rounds
            )));
        }
        if self.bootstrap_actions_per_task >= MAX_ACTIONS_PER_TASK_ROUND {
            return Err(Error::Config(format!(
                "bootstrap_actions_per_task must be < {MAX_ACTIONS_PER_TASK_ROUND}, got {}",
                self.bootstrap_actions_per_task
            )));
        }
        if !(self.lease_timeout_s.is_finite() && self.lease_timeout_s > 0.0) {
            return Err(Error::Config(format!(
                "lease_timeout_s must be > 0, got {}",
                self.lease_timeout_s
            )));
        }
        if self.max_batch == 0 {
            return Err(Error::Config("max_batch must be >= 1".into()));
        }
        if let Some(l) = self.lambda
            && !(l.is_finite() && l > 0.0)
        {
            return Err(Error::Config(format!("lambda must be > 0, got {l}")));
        }
        if let Some(l) = self.relative_lambda
            && !(l.is_finite() && l > 0.0)
        {
            return Err(Error::Config(format!(
                "relative_lambda must be > 0, got {l}"
            )));
        }
        if let Some(v) = self.tasks.views.iter().find(|v| **v >= 5) {
            return Err(Error::Config(format!(
                "view {v} does not exist (views are 0-4)"
            )));
        }
        if let Some(s) = self
            .tasks
            .states
            .iter()
            .find(|s| **s >= actaim_objects::state::STATES_PER_INSTANCE)
        {
            return Err(Error::Config(format!(
                "state {s} does not exist (states are 0-3)"
            )));
        }
        Ok(())
    }

    /// The campaign's tasks, in a fixed order.
    pub fn task_keys(&self) -> Result<Vec<TaskKey>> {
        if let Some(selection) = self.folder_selection() {
            return self.folder_task_keys(&selection);
        }
        let mut keys = Vec::new();
        for &category in &self.tasks.categories {
            for &instance in &self.tasks.instances {
                let spec = actaim_objects::library::object(category, instance)
                    .map_err(|e| Error::Config(e.to_string()))?;
                for &state in &self.tasks.states {
                    if self.tasks.train_split_only
                        && Split::of(category, instance, state) != Split::Train
                    {
                        continue;
                    }
                    for &view in &self.tasks.views {
                        keys.push(TaskKey {
                            object: spec.name.clone(),
                            category: category.name().to_string(),
                            instance,
                            state,
                            view,
                            dof: spec.dof_count() as u32,
                        });
                    }
                }
            }
        }
        if keys.is_empty() {
            return Err(Error::Config("the campaign selects no task".into()));
        }
        Ok(keys)
    }

    /// The tasks over a folder of URDF objects: objects in id order (their
    /// index is the task's instance), then states, then views.
    fn folder_task_keys(&self, selection: &FolderSelection) -> Result<Vec<TaskKey>> {
        let objects = selection
            .select()
            .map_err(|e| Error::Config(e.to_string()))?;
        let mut keys = Vec::new();
        for object in &objects {
            for &state in &self.tasks.states {
                if self.tasks.train_split_only && selection.split_of(object, state) != Split::Train
                {
                    continue;
                }
                for &view in &self.tasks.views {
                    keys.push(TaskKey {
                        object: object.id.clone(),
                        category: object.category.clone(),
                        instance: object.instance,
                        state,
                        view,
                        dof: object.spec.dof_count() as u32,
                    });
                }
            }
        }
        if keys.is_empty() {
            return Err(Error::Config(format!(
                "the campaign selects no task from {}",
                selection.source.dir.display()
            )));
        }
        Ok(keys)
    }
}

/// One task: object instance x initial state x camera view.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TaskKey {
    /// Object name, e.g. `door_3`.
    pub object: String,
    /// Its category (a library category's name, or a folder object's).
    pub category: String,
    /// Its instance.
    pub instance: u32,
    /// Initial state.
    pub state: u32,
    /// Camera view.
    pub view: u32,
    /// DoFs of the object (for K_max = 2 DoF + 1 and lambda / DoF; a
    /// count, not a joint state).
    pub dof: u32,
}

impl TaskKey {
    /// The task's id, e.g. `door_3/s1/v2`.
    pub fn id(&self) -> String {
        format!("{}/s{}/v{}", self.object, self.state, self.view)
    }
}
