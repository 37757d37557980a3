//! A folder of a user's URDF objects, PartNet-Mobility's layout: one
//! sub-folder per object, named by its id, holding `mobility.urdf` (or one
//! other `*.urdf`) and, optionally, `meta.json` whose `model_cat` names the
//! category (`StorageFurniture`). The id is the folder's name; objects come in
//! the order of their ids, so a listing and a campaign are the same on every
//! machine.

use std::path::{Path, PathBuf};

use serde::Serialize;

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::modes::all_modes;
use crate::placement::Front;
use crate::split::{Split, TRAIN_STATES};
use crate::urdf_import::load_urdf;
use crate::{Category, ObjectSpec};

/// Where a campaign's objects come from when they are not the library's: a
/// folder, and the front of its objects (`None`: by the placement rule).
/// Workers and the evaluation read the same folder (in a cluster, mount it
/// at the same path everywhere).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FolderSource {
    /// The folder (one sub-folder per object).
    pub dir: PathBuf,
    /// Where the objects' fronts face in their URDF frames.
    #[serde(default)]
    pub front: Option<Front>,
}

impl FolderSource {
    /// The URDF file of object `id`.
    pub fn urdf_of(&self, id: &str) -> Result<PathBuf> {
        let folder = self.dir.join(id);
        if id.is_empty() || id.contains(['/', '\\']) || id == ".." {
            return Err(Error::UnknownObject(format!("'{id}' is not an object id")));
        }
        urdf_in(&folder)?.ok_or_else(|| {
            Error::UnknownObject(format!(
                "{}: no such object folder, or no URDF in it",
                folder.display()
            ))
        })
    }

    /// The spec of object `id` (without its meshes' geometry).
    pub fn spec_of(&self, id: &str) -> Result<ObjectSpec> {
        Ok(load_urdf(&self.urdf_of(id)?)?.spec)
    }
}

/// The train/test split over a folder's objects, as the library's: state 3
/// of a training object is `unseen_states`; the objects named in
/// `test_objects` are `unseen_instances`; those whose category is in
/// `test_categories` are `unseen_categories`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FolderSplit {
    /// Object ids held out as unseen instances.
    pub test_objects: Vec<String>,
    /// Categories held out as unseen categories.
    pub test_categories: Vec<String>,
}

impl FolderSplit {
    /// The split of (object `id` of `category`, `state`).
    pub fn of(&self, id: &str, category: &str, state: u32) -> Split {
        if self.test_categories.iter().any(|c| c == category) {
            Split::UnseenCategories
        } else if self.test_objects.iter().any(|o| o == id) {
            Split::UnseenInstances
        } else if state >= TRAIN_STATES {
            Split::UnseenStates
        } else {
            Split::Train
        }
    }
}

/// A campaign's objects from a folder: which ones, the category of those
/// without a `meta.json` `model_cat`, and the test splits over them. The
/// coordinator makes its tasks and the evaluation its test observations
/// from the same selection.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FolderSelection {
    /// The folder and its objects' front.
    pub source: FolderSource,
    /// Object ids to use; empty: every object of the folder.
    #[serde(default)]
    pub objects: Vec<String>,
    /// The category of objects without a `model_cat`.
    #[serde(default)]
    pub category: Option<String>,
    /// The test splits.
    #[serde(default)]
    pub split: FolderSplit,
}

/// One selected object of a folder.
#[derive(Clone, Debug, PartialEq)]
pub struct SelectedObject {
    /// Its id (the sub-folder's name).
    pub id: String,
    /// Its index among all the folder's objects, by id (the instance
    /// number its tasks carry).
    pub instance: u32,
    /// The category it is filed under ([`FolderObject::category_name`]).
    pub category: String,
    /// Its spec (without the meshes' geometry).
    pub spec: ObjectSpec,
}

impl FolderSelection {
    /// The selected objects, by id. Errors name an id missing from the
    /// folder, an object without a category and an object that cannot move.
    pub fn select(&self) -> Result<Vec<SelectedObject>> {
        let all = scan_folder(&self.source.dir)?;
        if let Some(missing) = self
            .objects
            .iter()
            .find(|id| !all.iter().any(|o| &o.id == *id))
        {
            return Err(Error::UnknownObject(format!(
                "object '{missing}' is not in {}",
                self.source.dir.display()
            )));
        }
        let mut out = Vec::new();
        for (instance, object) in all.iter().enumerate() {
            if !self.objects.is_empty() && !self.objects.contains(&object.id) {
                continue;
            }
            let category = object.category_name(self.category.as_deref())?;
            let spec = load_urdf(&object.urdf)?.spec;
            if spec.dof_count() == 0 {
                return Err(Error::UnknownObject(format!(
                    "object '{}' has no movable joint: nothing to interact with",
                    object.id
                )));
            }
            out.push(SelectedObject {
                id: object.id.clone(),
                instance: instance as u32,
                category,
                spec,
            });
        }
        Ok(out)
    }

    /// The split of (object `o`, `state`).
    pub fn split_of(&self, o: &SelectedObject, state: u32) -> Split {
        self.split.of(&o.id, &o.category, state)
    }
}

/// One object of a folder.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FolderObject {
    /// The sub-folder's name (PartNet-Mobility's id, e.g. `41083`).
    pub id: String,
    /// Its URDF file.
    pub urdf: PathBuf,
    /// `meta.json`'s `model_cat`, if any.
    pub model_cat: Option<String>,
}

impl FolderObject {
    /// The library category `model_cat` names (`StorageFurniture` ->
    /// storage_furniture), if it names one.
    pub fn category(&self) -> Option<Category> {
        self.model_cat.as_deref().and_then(category_of_model_cat)
    }

    /// The category a campaign files it under: the library's name for
    /// `model_cat` when it names a library category, else `model_cat` as
    /// written, else `fallback` (the campaign's `category`).
    pub fn category_name(&self, fallback: Option<&str>) -> Result<String> {
        match (self.category(), &self.model_cat, fallback) {
            (Some(c), _, _) => Ok(c.name().to_string()),
            (None, Some(m), _) => Ok(m.clone()),
            (None, None, Some(f)) => Ok(f.to_string()),
            (None, None, None) => Err(Error::UnknownObject(format!(
                "object {}: no meta.json with a model_cat, and no category given for it",
                self.id
            ))),
        }
    }
}

/// The library category of a PartNet-Mobility `model_cat`: the same words,
/// CamelCase there and snake_case here (`TrashCan` -> trash_can).
pub fn category_of_model_cat(model_cat: &str) -> Option<Category> {
    let mut snake = String::new();
    for (i, c) in model_cat.trim().chars().enumerate() {
        if c.is_uppercase() && i > 0 {
            snake.push('_');
        }
        snake.extend(c.to_lowercase());
    }
    snake.replace(' ', "_").parse().ok()
}

/// The objects of `dir`, by id. Sub-folders without a URDF are skipped with
/// a warning; a folder with none at all is an error.
pub fn scan_folder(dir: &Path) -> Result<Vec<FolderObject>> {
    let io = |cause| Error::Io {
        path: dir.to_path_buf(),
        cause,
    };
    let mut objects = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        if !path.is_dir() {
            continue;
        }
        let id = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let Some(urdf) = urdf_in(&path)? else {
            tracing::warn!(folder = %path.display(), "no URDF file; skipped");
            continue;
        };
        objects.push(FolderObject {
            id,
            urdf,
            model_cat: read_model_cat(&path.join("meta.json"))?,
        });
    }
    if objects.is_empty() {
        return Err(Error::UnknownObject(format!(
            "{}: no object folders (expected one sub-folder per object, each with mobility.urdf)",
            dir.display()
        )));
    }
    objects.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(objects)
}

/// `mobility.urdf`, else the only `*.urdf` of the folder.
pub fn urdf_in(folder: &Path) -> Result<Option<PathBuf>> {
    let mobility = folder.join("mobility.urdf");
    if mobility.is_file() {
        return Ok(Some(mobility));
    }
    let io = |cause| Error::Io {
        path: folder.to_path_buf(),
        cause,
    };
    let mut urdfs = Vec::new();
    if !folder.is_dir() {
        return Ok(None);
    }
    for entry in std::fs::read_dir(folder).map_err(io)? {
        let p = entry.map_err(io)?.path();
        if p.extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("urdf"))
        {
            urdfs.push(p);
        }
    }
    urdfs.sort();
    match urdfs.len() {
        0 => Ok(None),
        1 => Ok(urdfs.pop()),
        n => Err(Error::UnknownObject(format!(
            "{}: {n} URDF files and no mobility.urdf: which one is the object?",
            folder.display()
        ))),
    }
}

fn read_model_cat(meta: &Path) -> Result<Option<String>> {
    let Ok(text) = std::fs::read_to_string(meta) else {
        return Ok(None);
    };
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| Error::Urdf {
        path: meta.to_path_buf(),
        element: "meta.json".into(),
        message: format!("not JSON: {e}"),
    })?;
    Ok(value
        .get("model_cat")
        .and_then(|c| c.as_str())
        .map(str::to_string))
}

/// One row of `actaim objects list --urdf-dir`.
#[derive(Clone, Debug, Serialize)]
pub struct FolderSummary {
    /// The object's id.
    pub id: String,
    /// `model_cat` (or `-`).
    pub model_cat: String,
    /// The library category it maps to, if any.
    pub category: Option<Category>,
    /// DoFs.
    pub dofs: usize,
    /// Ground-truth modes (two per DoF).
    pub modes: usize,
    /// DoF kinds and names, e.g. `revolute joint_0`.
    pub joints: Vec<String>,
    /// Links.
    pub links: usize,
    /// Mesh elements (visual and collision).
    pub meshes: usize,
}

/// The listing of a folder: every object loaded (without its meshes).
pub fn summarize_folder(dir: &Path) -> Result<Vec<FolderSummary>> {
    scan_folder(dir)?
        .into_iter()
        .map(|o| {
            let urdf = load_urdf(&o.urdf)?;
            let dofs = urdf.spec.dof_count();
            let meshes = urdf
                .robot
                .links
                .iter()
                .map(|l| {
                    let mesh = |g: &urdf_rs::Geometry| matches!(g, urdf_rs::Geometry::Mesh { .. });
                    l.visual.iter().filter(|v| mesh(&v.geometry)).count()
                        + l.collision.iter().filter(|c| mesh(&c.geometry)).count()
                })
                .sum();
            Ok(FolderSummary {
                category: o.category(),
                model_cat: o.model_cat.clone().unwrap_or_else(|| "-".into()),
                id: o.id,
                dofs,
                modes: all_modes(dofs).len(),
                joints: urdf
                    .spec
                    .dofs()
                    .map(|j| format!("{} {}", format!("{:?}", j.kind).to_lowercase(), j.name))
                    .collect(),
                links: urdf.spec.links.len(),
                meshes,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_folder_split_holds_out_objects_categories_and_state_3() {
        let split = FolderSplit {
            test_objects: vec!["41083".into()],
            test_categories: vec!["Microwave".into()],
        };
        assert_eq!(split.of("40147", "storage_furniture", 0), Split::Train);
        assert_eq!(
            split.of("40147", "storage_furniture", 3),
            Split::UnseenStates
        );
        assert_eq!(
            split.of("41083", "storage_furniture", 0),
            Split::UnseenInstances
        );
        assert_eq!(split.of("7128", "Microwave", 1), Split::UnseenCategories);
    }

    #[test]
    fn model_cats_map_to_categories() {
        assert_eq!(
            category_of_model_cat("StorageFurniture"),
            Some(Category::StorageFurniture)
        );
        assert_eq!(category_of_model_cat("TrashCan"), Some(Category::TrashCan));
        assert_eq!(category_of_model_cat("Faucet"), Some(Category::Faucet));
        assert_eq!(category_of_model_cat("Microwave"), None);
    }
}
