//! The whole library: every (category, instance), its states and split.

use serde::Serialize;

use crate::categories::{INSTANCES_PER_CATEGORY, generate};
use crate::error::{Error, Result};
use crate::modes::all_modes;
use crate::split::Split;
use crate::state::STATES_PER_INSTANCE;
use crate::{Category, ObjectSpec};

/// One row of the library listing (`actaim objects list --json`).
#[derive(Clone, Debug, Serialize)]
pub struct ObjectSummary {
    /// Category name.
    pub category: Category,
    /// Instance index.
    pub instance: u32,
    /// Object name.
    pub name: String,
    /// Number of initial states.
    pub states: u32,
    /// Number of degrees of freedom.
    pub dofs: usize,
    /// Number of ground-truth modes (two per DoF).
    pub modes: usize,
    /// The split of each state, in state order.
    pub split: Vec<Split>,
    /// DoF kinds, e.g. `revolute`.
    pub joints: Vec<String>,
}

/// The object `instance` of `category`.
pub fn object(category: Category, instance: u32) -> Result<ObjectSpec> {
    generate(category, instance).ok_or_else(|| {
        Error::UnknownObject(format!(
            "{category} instance {instance} (instances are 0-{})",
            INSTANCES_PER_CATEGORY - 1
        ))
    })
}

/// Every object of the library, category by category.
pub fn all_objects() -> Vec<ObjectSpec> {
    Category::ALL
        .into_iter()
        .flat_map(|c| (0..INSTANCES_PER_CATEGORY).filter_map(move |i| generate(c, i)))
        .collect()
}

/// The library listing.
pub fn summaries() -> Vec<ObjectSummary> {
    all_objects()
        .into_iter()
        .filter_map(|spec| {
            let category = spec.category?;
            let dofs = spec.dof_count();
            Some(ObjectSummary {
                category,
                instance: spec.instance,
                states: STATES_PER_INSTANCE,
                dofs,
                modes: all_modes(dofs).len(),
                split: (0..STATES_PER_INSTANCE)
                    .map(|s| Split::of(category, spec.instance, s))
                    .collect(),
                joints: spec
                    .dofs()
                    .map(|j| format!("{:?}", j.kind).to_lowercase())
                    .collect(),
                name: spec.name,
            })
        })
        .collect()
}
