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

/// A category by name: a library category's (`storage_furniture`) or one
/// that a folder of objects names (`model_cat`, or the campaign's
/// `category`). Library categories sort first, in [`Category::ALL`]'s order,
/// then other names alphabetically: tables list the library's columns as
/// they always did, and seeded draws stratified by category visit the
/// library's strata in the same order as before folders existed.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct CategoryName(String);

impl CategoryName {
    /// The category named `name`.
    pub fn new(name: impl Into<String>) -> Self {
        Self(name.into())
    }

    /// The name.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The library category of that name, if there is one.
    pub fn library(&self) -> Option<Category> {
        self.0.parse().ok()
    }

    fn sort_key(&self) -> (usize, &str) {
        let rank = self
            .library()
            .and_then(|c| Category::ALL.iter().position(|&k| k == c))
            .unwrap_or(Category::ALL.len());
        (rank, &self.0)
    }
}

impl From<Category> for CategoryName {
    fn from(c: Category) -> Self {
        Self(c.name().to_string())
    }
}

impl Ord for CategoryName {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.sort_key().cmp(&other.sort_key())
    }
}

impl PartialOrd for CategoryName {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl fmt::Display for CategoryName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_sort_library_first_then_alphabetically() {
        let mut names: Vec<CategoryName> = ["zebra", "switch", "apple", "faucet", "door"]
            .into_iter()
            .map(CategoryName::new)
            .collect();
        names.sort();
        let sorted: Vec<&str> = names.iter().map(CategoryName::as_str).collect();
        assert_eq!(sorted, ["faucet", "door", "switch", "apple", "zebra"]);
        // The same order as the enum's for library categories.
        let mut lib: Vec<CategoryName> = Category::ALL.iter().rev().map(|&c| c.into()).collect();
        lib.sort();
        let expected: Vec<CategoryName> = Category::ALL.iter().map(|&c| c.into()).collect();
        assert_eq!(lib, expected);
    }

    #[test]
    fn a_name_serializes_as_the_enum_does() {
        let enum_json = serde_json::to_string(&Category::TrashCan).unwrap();
        let name_json = serde_json::to_string(&CategoryName::from(Category::TrashCan)).unwrap();
        assert_eq!(enum_json, name_json);
        let back: CategoryName = serde_json::from_str("\"Microwave\"").unwrap();
        assert_eq!(back.library(), None);
    }
}
