//! One procedural, seeded generator per category, built from the shared
//! [`crate::parts`]. Every category has [`INSTANCES_PER_CATEGORY`] clearly
//! different instances (dimensions, number and layout of movable parts,
//! handle style, hinge side, joint axes); the same (category, instance)
//! always gives the same object.

mod box_;
mod door;
mod faucet;
mod fronts;
mod kettle;
mod kitchen_pot;
mod refrigerator;
mod safe;
mod storage_furniture;
mod switch;
mod table;
mod trash_can;
mod window;

use crate::{Category, ObjectSpec};

/// Instances per category, as in the paper.
pub const INSTANCES_PER_CATEGORY: u32 = 8;

/// The `instance`-th object of `category`; `None` for
/// `instance >= INSTANCES_PER_CATEGORY`.
pub fn generate(category: Category, instance: u32) -> Option<ObjectSpec> {
    if instance >= INSTANCES_PER_CATEGORY {
        return None;
    }
    let spec = match category {
        Category::Faucet => faucet::generate(instance),
        Category::Table => table::generate(instance),
        Category::StorageFurniture => storage_furniture::generate(instance),
        Category::Door => door::generate(instance),
        Category::Window => window::generate(instance),
        Category::Refrigerator => refrigerator::generate(instance),
        Category::Box => box_::generate(instance),
        Category::TrashCan => trash_can::generate(instance),
        Category::Safe => safe::generate(instance),
        Category::KitchenPot => kitchen_pot::generate(instance),
        Category::Kettle => kettle::generate(instance),
        Category::Switch => switch::generate(instance),
    };
    Some(spec)
}
