//! Checkpoints: one safetensors file with every variable and the optimizer's
//! state, and a JSON sidecar with the run's progress and settings. Written
//! to temporary names and renamed, so a run killed mid-save keeps the
//! previous checkpoint; a rerun with the same settings resumes from the
//! weights and the optimizer's state it holds. (Not from libtorch's random
//! generator: tch cannot read its state, so a resumed run draws other noise
//! than an unbroken one from its first resumed epoch on.)

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;
use tch::Tensor;
use tch::nn::VarStore;

use crate::error::{Error, Result, io};
use crate::optim::Adam;

/// A checkpoint's files: `<dir>/<name>.safetensors` and `<dir>/<name>.json`.
#[derive(Clone, Debug)]
pub struct Checkpoint {
    /// The weights and optimizer state.
    pub tensors: PathBuf,
    /// The progress and settings.
    pub meta: PathBuf,
}

impl Checkpoint {
    /// The checkpoint `name` in `dir`.
    pub fn new(dir: &Path, name: &str) -> Self {
        Self {
            tensors: dir.join(format!("{name}.safetensors")),
            meta: dir.join(format!("{name}.json")),
        }
    }

    /// The checkpoint whose tensors file is `path` (`<dir>/<name>.safetensors`).
    ///
    /// # Errors
    /// [`Error::Checkpoint`] if `path` has no usable file name.
    pub fn from_file(path: &Path) -> Result<Self> {
        let dir = path.parent().unwrap_or(Path::new("."));
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .ok_or_else(|| Error::Checkpoint {
                path: path.display().to_string(),
                message: "not a checkpoint file name".into(),
            })?;
        Ok(Self::new(dir, name))
    }

    /// The folder it is in.
    pub fn dir(&self) -> &Path {
        self.tensors.parent().unwrap_or(Path::new("."))
    }

    /// Whether both files exist.
    pub fn exists(&self) -> bool {
        self.tensors.exists() && self.meta.exists()
    }

    /// Writes the variables of `vs`, the optimizer and `meta`.
    ///
    /// # Errors
    /// [`Error::Io`] or [`Error::Torch`] if a file cannot be written.
    pub fn save(&self, vs: &VarStore, adam: Option<&Adam>, meta: &impl Serialize) -> Result<()> {
        let mut named: Vec<(String, Tensor)> = vs.variables().into_iter().collect();
        named.sort_by(|a, b| a.0.cmp(&b.0));
        if let Some(a) = adam {
            named.extend(a.state());
        }
        let tmp = self.tensors.with_extension("safetensors.tmp");
        let cpu: Vec<(String, Tensor)> = named
            .into_iter()
            .map(|(n, t)| (n, t.detach().to_device(tch::Device::Cpu)))
            .collect();
        Tensor::write_safetensors(&cpu, &tmp)?;
        let meta_tmp = self.meta.with_extension("json.tmp");
        std::fs::write(&meta_tmp, serde_json::to_vec_pretty(meta)?).map_err(io(&meta_tmp))?;
        std::fs::rename(&tmp, &self.tensors).map_err(io(&self.tensors))?;
        std::fs::rename(&meta_tmp, &self.meta).map_err(io(&self.meta))?;
        Ok(())
    }

    /// Reads the metadata.
    ///
    /// # Errors
    /// [`Error::Checkpoint`] if it is missing or not this run's kind.
    pub fn read_meta<M: DeserializeOwned>(&self) -> Result<M> {
        let bytes =
            std::fs::read(&self.meta).map_err(|e| self.error(&self.meta, &e.to_string()))?;
        serde_json::from_slice(&bytes).map_err(|e| self.error(&self.meta, &e.to_string()))
    }

    /// Every tensor of the file, by name.
    ///
    /// # Errors
    /// [`Error::Checkpoint`] if the file is missing or damaged.
    pub fn read_tensors(&self) -> Result<BTreeMap<String, Tensor>> {
        Ok(Tensor::read_safetensors(&self.tensors)
            .map_err(|e| self.error(&self.tensors, &e.to_string()))?
            .into_iter()
            .collect())
    }

    /// Loads the variables of `vs` whose names start with one of `prefixes`
    /// (all when empty) and, if given, the optimizer's state.
    ///
    /// # Errors
    /// [`Error::Checkpoint`] if a wanted variable is missing or its shape
    /// differs.
    pub fn load_into(
        &self,
        vs: &VarStore,
        prefixes: &[&str],
        adam: Option<&mut Adam>,
    ) -> Result<()> {
        let tensors = self.read_tensors()?;
        let device = vs.device();
        tch::no_grad(|| -> Result<()> {
            for (name, mut var) in vs.variables() {
                if !prefixes.is_empty() && !prefixes.iter().any(|p| name.starts_with(p)) {
                    continue;
                }
                let t = tensors.get(&name).ok_or_else(|| {
                    self.error(&self.tensors, &format!("it has no tensor '{name}'"))
                })?;
                if t.size() != var.size() {
                    return Err(self.error(
                        &self.tensors,
                        &format!(
                            "'{name}' has shape {:?}, the model wants {:?}",
                            t.size(),
                            var.size()
                        ),
                    ));
                }
                var.copy_(&t.to_device(device));
            }
            Ok(())
        })?;
        if let Some(a) = adam {
            let missing = a.load_state(&tensors);
            if !missing.is_empty() {
                tracing::warn!(
                    count = missing.len(),
                    "optimizer state missing for some variables; they restart at zero"
                );
            }
        }
        Ok(())
    }

    fn error(&self, path: &Path, message: &str) -> Error {
        Error::Checkpoint {
            path: path.display().to_string(),
            message: message.to_string(),
        }
    }
}
