//! The object categories of the paper: nine for training, three never seen
//! in training.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// An object category.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Category {
    Faucet,
    Table,
    StorageFurniture,
    Door,
    Window,
    Refrigerator,
    Box,
    TrashCan,
    Safe,
    KitchenPot,
    Kettle,
    Switch,
}

impl Category {
    /// All categories, training ones first.
    pub const ALL: [Category; 12] = [
        Category::Faucet,
        Category::Table,
        Category::StorageFurniture,
        Category::Door,
        Category::Window,
        Category::Refrigerator,
        Category::Box,
        Category::TrashCan,
        Category::Safe,
        Category::KitchenPot,
        Category::Kettle,
        Category::Switch,
    ];

    /// The snake_case name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Category::Faucet => "faucet",
            Category::Table => "table",
            Category::StorageFurniture => "storage_furniture",
            Category::Door => "door",
            Category::Window => "window",
            Category::Refrigerator => "refrigerator",
            Category::Box => "box",
            Category::TrashCan => "trash_can",
            Category::Safe => "safe",
            Category::KitchenPot => "kitchen_pot",
            Category::Kettle => "kettle",
            Category::Switch => "switch",
        }
    }

    /// Whether the category is held out of training entirely.
    pub fn is_unseen(self) -> bool {
        matches!(
            self,
            Category::KitchenPot | Category::Kettle | Category::Switch
        )
    }
}

impl fmt::Display for Category {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Category {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Category::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Category::ALL.iter().map(|c| c.name()).collect();
                format!("unknown category '{s}' (known: {})", names.join(", "))
            })
    }
}
