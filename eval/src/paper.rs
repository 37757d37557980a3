//! The paper's own numbers (Tables I and II), for orientation next to ours.
//!
//! Transcribed from the paper's tables, percent converted to fractions. The
//! columns map to our categories: cabinet = `storage_furniture`, fridge =
//! `refrigerator`, kitchen pot = `kitchen_pot`. Table I's seen splits have
//! faucet, table, cabinet, door, window, fridge and the average (the paper
//! reports no column for box, trash can and safe there); its unseen split has
//! kitchen pot, kettle, switch and the average. Table II's unseen columns are
//! labelled "box, trash_can, safe" in its caption; we keep the numbers under
//! those names as given. The numbers are kept as printed even where they do
//! not add up (e.g. Where2Act's unseen-categories average in Table I is lower
//! than each of its three categories).

use crate::metrics::{AVG, Metrics, Table1, Table2};
use crate::outcome::GoalTask;
use actaim_objects::Split;

/// The paper's columns of Table I (and II) on the two seen splits.
pub const SEEN_COLUMNS: [&str; 7] = [
    "faucet",
    "table",
    "storage_furniture",
    "door",
    "window",
    "refrigerator",
    AVG,
];
/// The paper's columns of Table I on the unseen categories.
pub const TABLE1_UNSEEN_COLUMNS: [&str; 4] = ["kitchen_pot", "kettle", "switch", AVG];
/// The paper's columns of Table II on the unseen categories (its caption's names).
pub const TABLE2_UNSEEN_COLUMNS: [&str; 4] = ["box", "trash_can", "safe", AVG];

/// The paper's ratio of ActAIM's to random interaction's average ssr per test
/// split (unseen states, instances, categories), as quoted in its text.
pub const SSR_RATIO_ACTAIM_RANDOM: [f64; 3] = [3.99, 3.05, 2.35];

/// One row of a paper table: 7 + 7 + 4 values in percent, split by split.
type Row = [f64; 18];

/// Table I, sample success rate, percent.
const T1_SSR: [(&str, Row); 4] = [
    (
        "random",
        [
            5.61, 6.05, 8.47, 14.59, 18.15, 5.66, 9.76, //
            7.99, 3.38, 6.47, 13.86, 20.92, 4.51, 9.52, //
            13.32, 10.42, 6.04, 9.93,
        ],
    ),
    (
        "where2act",
        [
            33.32, 7.05, 7.05, 17.88, 11.64, 4.07, 13.50, //
            32.99, 13.78, 6.94, 18.89, 15.00, 5.42, 15.50, //
            18.43, 9.49, 4.14, 5.34,
        ],
    ),
    (
        "actaim_pn2",
        [
            41.25, 44.92, 32.46, 21.64, 46.27, 19.52, 34.34, //
            21.04, 31.21, 31.91, 19.21, 36.14, 12.43, 25.32, //
            21.37, 18.34, 21.61, 20.44,
        ],
    ),
    (
        "actaim",
        [
            49.26, 41.36, 36.21, 28.64, 58.31, 19.68, 38.91, //
            21.98, 38.10, 35.54, 21.03, 41.61, 16.19, 29.07, //
            21.09, 24.68, 24.13, 23.30,
        ],
    ),
];

/// Table I, weighted modes ratio, percent.
const T1_ETA: [(&str, Row); 4] = [
    (
        "random",
        [
            5.61, 5.27, 7.62, 12.77, 15.61, 5.26, 8.69, //
            4.47, 3.12, 6.13, 9.73, 16.72, 3.92, 7.35, //
            13.32, 10.23, 5.87, 9.81,
        ],
    ),
    (
        "where2act",
        [
            11.77, 6.06, 6.25, 14.50, 8.59, 3.51, 8.44, //
            10.86, 9.71, 6.02, 11.00, 10.63, 5.17, 8.89, //
            18.43, 8.81, 3.91, 5.19,
        ],
    ),
    (
        "actaim_pn2",
        [
            29.11, 25.52, 20.48, 12.81, 45.54, 17.48, 25.16, //
            14.28, 24.18, 26.66, 17.29, 25.92, 10.44, 19.79, //
            18.51, 15.76, 16.09, 16.79,
        ],
    ),
    (
        "actaim",
        [
            39.20, 36.49, 25.56, 18.76, 57.42, 17.29, 32.45, //
            15.12, 34.58, 32.55, 18.90, 33.21, 14.56, 24.82, //
            18.92, 17.68, 17.31, 17.97,
        ],
    ),
];

/// Table I, weighted normalized entropy, percent.
const T1_ENTROPY: [(&str, Row); 4] = [
    (
        "random",
        [
            5.19, 4.45, 6.80, 10.49, 10.41, 4.18, 6.92, //
            7.09, 2.82, 4.89, 5.74, 11.30, 3.01, 5.81, //
            10.02, 7.41, 5.79, 7.74,
        ],
    ),
    (
        "where2act",
        [
            12.12, 5.08, 5.41, 9.03, 5.15, 3.23, 6.67, //
            15.62, 8.31, 5.93, 6.75, 5.30, 4.23, 7.68, //
            17.84, 7.60, 3.91, 4.89,
        ],
    ),
    (
        "actaim_pn2",
        [
            24.60, 38.28, 28.48, 17.85, 32.66, 8.74, 25.10, //
            6.51, 13.02, 16.43, 7.22, 14.76, 6.00, 10.66, //
            15.78, 12.34, 12.40, 13.51,
        ],
    ),
    (
        "actaim",
        [
            34.79, 36.49, 35.64, 25.48, 41.76, 9.31, 30.58, //
            7.14, 19.38, 24.15, 7.77, 19.27, 8.16, 14.31, //
            16.31, 16.17, 15.58, 16.02,
        ],
    ),
];

/// Table II, goal success rate, percent: (task, method, row). Where2Act is
/// Where2Act-Push on `dec_dof` and Where2Act-Pull on `inc_dof`.
const T2: [(GoalTask, &str, Row); 4] = [
    (
        GoalTask::DecDof,
        "where2act",
        [
            26.54, 21.12, 4.02, 23.77, 20.27, 5.17, 16.82, //
            10.12, 15.54, 15.13, 43.04, 9.42, 6.63, 16.64, //
            2.52, 23.90, 43.52, 23.31,
        ],
    ),
    (
        GoalTask::DecDof,
        "actaim",
        [
            25.32, 37.45, 19.31, 62.91, 67.32, 61.23, 45.59, //
            20.31, 36.31, 18.24, 41.21, 29.31, 31.42, 29.47, //
            15.17, 22.50, 32.51, 23.39,
        ],
    ),
    (
        GoalTask::IncDof,
        "where2act",
        [
            12.52, 0.27, 0.42, 0.02, 0.98, 0.06, 2.38, //
            0.00, 1.56, 0.00, 0.04, 0.46, 0.00, 0.34, //
            2.79, 0.06, 37.52, 13.46,
        ],
    ),
    (
        GoalTask::IncDof,
        "actaim",
        [
            24.15, 16.21, 11.34, 28.14, 49.31, 17.56, 24.45, //
            12.41, 14.25, 9.48, 10.46, 15.98, 13.12, 12.62, //
            7.84, 13.12, 21.41, 14.12,
        ],
    ),
];

/// The paper's columns of Table I on `split` (empty for the training split).
pub fn table1_columns(split: Split) -> &'static [&'static str] {
    match split {
        Split::Train => &[],
        Split::UnseenStates | Split::UnseenInstances => &SEEN_COLUMNS,
        Split::UnseenCategories => &TABLE1_UNSEEN_COLUMNS,
    }
}

/// The paper's columns of Table II on `split` (empty for the training split).
pub fn table2_columns(split: Split) -> &'static [&'static str] {
    match split {
        Split::Train => &[],
        Split::UnseenStates | Split::UnseenInstances => &SEEN_COLUMNS,
        Split::UnseenCategories => &TABLE2_UNSEEN_COLUMNS,
    }
}

/// Where `split`'s columns start in a [`Row`].
fn offset(split: Split) -> Option<usize> {
    match split {
        Split::Train => None,
        Split::UnseenStates => Some(0),
        Split::UnseenInstances => Some(7),
        Split::UnseenCategories => Some(14),
    }
}

/// The value of `row` in `column` of `split`, as a fraction.
fn cell(row: &Row, columns: &[&str], split: Split, column: &str) -> Option<f64> {
    let start = offset(split)?;
    let i = columns.iter().position(|c| *c == column)?;
    row.get(start + i).map(|v| v / 100.0)
}

fn row_of<'a>(rows: &'a [(&str, Row)], method: &str) -> Option<&'a Row> {
    rows.iter().find(|(m, _)| *m == method).map(|(_, r)| r)
}

/// The paper's Table I entry of `method` (`random`, `where2act`,
/// `actaim_pn2`, `actaim`) on `split` in `column` (a category name of
/// [`table1_columns`] or `avg`), as fractions; `None` where the paper has no
/// such entry.
pub fn table1_paper(method: &str, split: Split, column: &str) -> Option<Metrics> {
    let columns = table1_columns(split);
    Some(Metrics {
        ssr: cell(row_of(&T1_SSR, method)?, columns, split, column)?,
        eta: cell(row_of(&T1_ETA, method)?, columns, split, column)?,
        entropy: cell(row_of(&T1_ENTROPY, method)?, columns, split, column)?,
    })
}

/// The paper's Table II entry of `method` (`where2act`, `actaim`) on `task`
/// and `split` in `column` (see [`table2_columns`]), as a fraction; `None`
/// where the paper has no such entry.
pub fn table2_paper(method: &str, task: GoalTask, split: Split, column: &str) -> Option<f64> {
    let (_, _, row) = T2.iter().find(|(t, m, _)| *t == task && *m == method)?;
    cell(row, table2_columns(split), split, column)
}

/// The whole of the paper's Table I, in the layout of
/// [`metrics::table1`](crate::metrics::table1).
pub fn paper_table1() -> Table1 {
    let mut table = Table1::new();
    for (method, _) in T1_SSR {
        for split in crate::outcome::TEST_SPLITS {
            for &column in table1_columns(split) {
                if let Some(m) = table1_paper(method, split, column) {
                    table
                        .entry(method.to_string())
                        .or_default()
                        .entry(split.name().to_string())
                        .or_default()
                        .insert(column.to_string(), m);
                }
            }
        }
    }
    table
}

/// The whole of the paper's Table II, in the layout of
/// [`metrics::table2`](crate::metrics::table2).
pub fn paper_table2() -> Table2 {
    let mut table = Table2::new();
    for (task, method, _) in T2 {
        for split in crate::outcome::TEST_SPLITS {
            for &column in table2_columns(split) {
                if let Some(v) = table2_paper(method, task, split, column) {
                    table
                        .entry(method.to_string())
                        .or_default()
                        .entry(task.name().to_string())
                        .or_default()
                        .entry(split.name().to_string())
                        .or_default()
                        .insert(column.to_string(), v);
                }
            }
        }
    }
    table
}
