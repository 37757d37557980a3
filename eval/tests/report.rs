//! write_report on small hand-made inputs: metrics.json, report.md, figures.

use actaim_eval::metrics::{self, Table1, Table2};
use actaim_eval::outcome::{
    CollectionStats, GoalOutcomes, GoalTask, ObservationKey, ObservationOutcomes, PointScores,
    TABLE1_METHODS, TABLE2_METHODS,
};
use actaim_eval::report::{ReportInputs, write_report};
use actaim_objects::modes::{Direction, Mode};
use actaim_objects::{Category, Split};

fn m(dof: usize, up: bool) -> Mode {
    Mode {
        dof,
        direction: if up {
            Direction::Increase
        } else {
            Direction::Decrease
        },
    }
}

fn key(split: Split, category: Category, state: u32) -> ObservationKey {
    ObservationKey {
        split,
        category: category.into(),
        object: format!("{}_0", category.name()),
        instance: 0,
        state,
        view: 1,
    }
}

fn inputs(curves_dir: &std::path::Path) -> ReportInputs {
    let cells = [
        (Split::UnseenStates, Category::Door),
        (Split::UnseenStates, Category::StorageFurniture),
        (Split::UnseenInstances, Category::Faucet),
        (Split::UnseenCategories, Category::Kettle),
    ];
    let gt = vec![m(0, true), m(0, false)];
    let mut table1 = Vec::new();
    for (i, method) in TABLE1_METHODS.iter().enumerate() {
        for (j, &(split, category)) in cells.iter().enumerate() {
            for state in 0..2u32 {
                // Different shares per method, cell and state.
                let outcomes = (0..8)
                    .map(|p| match (p + i + j + state as usize) % 4 {
                        0 => Some(m(0, true)),
                        1 if i >= 2 => Some(m(0, false)),
                        2 if i == 3 => Some(m(0, true)),
                        _ => None,
                    })
                    .collect();
                table1.push(ObservationOutcomes {
                    method: method.to_string(),
                    key: key(split, category, state),
                    gt_modes: gt.clone(),
                    object_modes: Vec::new(),
                    outcomes,
                });
            }
        }
    }
    let mut table2 = Vec::new();
    for (i, method) in TABLE2_METHODS.iter().enumerate() {
        for task in GoalTask::ALL {
            for &(split, category) in &cells {
                table2.push(GoalOutcomes {
                    method: method.to_string(),
                    task,
                    key: key(split, category, 0),
                    goal: m(0, task == GoalTask::IncDof),
                    goal_change: 0.3,
                    reached: (0..4).map(|p| (p + i) % 3 == 0).collect(),
                    motions: Vec::new(),
                });
            }
        }
    }
    let mut random_modes = std::collections::BTreeMap::new();
    random_modes.insert("dof0+".to_string(), 30);
    random_modes.insert("dof0-".to_string(), 10);
    let collection = CollectionStats {
        campaign: "test".to_string(),
        tasks: 12,
        shards: 3,
        bootstrap: 100,
        random_tried: 200,
        random_successes: 40,
        adaptive_tried: 100,
        adaptive_successes: 0,
        random_modes,
        adaptive_modes: Default::default(),
        labeled_positive: 25,
        labeled: 100,
        ..CollectionStats::default()
    };
    let points: Vec<(f64, f64)> = (0..50)
        .map(|i| (f64::from(i % 10) * 4.0, f64::from(i / 10) * 4.0))
        .collect();
    let scores = (0..50).map(|i| f64::from(i) / 49.0).collect();
    let csv = curves_dir.join("losses.csv");
    std::fs::write(
        &csv,
        "epoch,step,train,validation,samples_per_s,q\n0,10,2.5,,100.0,1.0\n1,20,1.25,1.3,110.0,0.5\n2,30,0.8,0.9,120.0,0.3\n",
    )
    .expect("write csv");
    ReportInputs {
        run_name: "tiny".to_string(),
        table1_outcomes: table1,
        table2_outcomes: table2,
        collection,
        point_scores: vec![PointScores {
            name: "door_0 s0 v1".to_string(),
            points_2d: points,
            scores,
        }],
        curves: vec![
            ("actaim".to_string(), csv),
            ("missing".to_string(), curves_dir.join("nope.csv")),
        ],
        stages: vec![("collect".to_string(), 12.5), ("train".to_string(), 30.0)],
        machine: "test machine".to_string(),
        models: Vec::new(),
        proposals: 8,
        seed: 7,
        proposal_settings: actaim_eval::harness::EvalConfig::default().proposal_lines(),
    }
}

fn assert_tables_equal(a: &Table1, b: &Table1) {
    assert_eq!(a.len(), b.len());
    for (method, splits) in a {
        for (split, cats) in splits {
            for (cat, x) in cats {
                let y = b[method][split][cat];
                for (u, v) in [(x.ssr, y.ssr), (x.eta, y.eta), (x.entropy, y.entropy)] {
                    // serde_json's default float parsing may be off by an ulp.
                    assert!((u - v).abs() <= 1e-15, "{method} {split} {cat}: {u} vs {v}");
                }
            }
            assert_eq!(cats.len(), b[method][split].len());
        }
    }
}

#[test]
fn writes_metrics_report_and_figures() {
    let dir = tempfile::tempdir().expect("tempdir");
    let inputs = inputs(dir.path());
    let out = dir.path().join("report");
    let files = write_report(&out, &inputs).expect("report");

    // metrics.json: the numbers of metrics::table1/table2.
    let text = std::fs::read_to_string(&files.metrics).expect("metrics.json");
    let json: serde_json::Value = serde_json::from_str(&text).expect("json");
    let t1: Table1 = serde_json::from_value(json["table1"].clone()).expect("table1");
    assert_tables_equal(&t1, &metrics::table1(&inputs.table1_outcomes));
    let t2: Table2 = serde_json::from_value(json["table2"].clone()).expect("table2");
    let expected2 = metrics::table2(&inputs.table2_outcomes);
    assert_eq!(t2.len(), expected2.len());
    assert_eq!(
        t2["actaim"]["dec_dof"]["unseen_states"]["avg"],
        expected2["actaim"]["dec_dof"]["unseen_states"]["avg"]
    );
    let collection: CollectionStats =
        serde_json::from_value(json["collection"].clone()).expect("collection");
    assert_eq!(collection, inputs.collection);
    assert_eq!(json["proposals"], 8);
    assert_eq!(json["seed"], 7);
    // Timings stay out of metrics.json (two runs must give the same file).
    assert!(json.get("stages").is_none());
    // Every average carries its interval, the point value inside it.
    let ci =
        &json["intervals"]["table1"]["feasible_modes"]["actaim"]["unseen_states"]["ssr"]["avg"];
    let (lo, value, hi) = (
        ci["lo"].as_f64().expect("lo"),
        ci["value"].as_f64().expect("value"),
        ci["hi"].as_f64().expect("hi"),
    );
    assert!(lo <= value && value <= hi, "{ci}");
    assert!(
        (value - t1["actaim"]["unseen_states"]["avg"].ssr).abs() < 1e-12,
        "{ci}"
    );
    assert!(json["table1"]["actaim"]["unseen_states"]["avg"]["entropy"].is_f64());

    // report.md: the sections and table headers.
    let md = std::fs::read_to_string(&files.report).expect("report.md");
    for needle in [
        "# ActAIM evaluation: tiny",
        "## How it was made",
        "| stage | seconds | share |",
        "## Collection",
        "| random-round success rate | 20.0 % |",
        "| labeled positives share | 25.0 % |",
        "## Table I",
        "### Sample success rate (ssr, %)",
        "### Weighted modes ratio (eta, %)",
        "### Weighted normalized entropy (H, %)",
        "| method | storage_furniture | door | avg |",
        "| paper | faucet | table | storage_furniture | door | window | refrigerator | avg |",
        "| method | kettle | avg |",
        "| paper | kitchen_pot | kettle | switch | avg |",
        "## Table II",
        "| task | method | storage_furniture | door | avg |",
        "where2act (push)",
        "where2act (pull)",
        "| paper task | method | box | trash_can | safe | kettle | avg |",
        "## ActAIM vs random interaction",
        "| Unseen states of training objects |",
        "| 3.99 |",
        "figures/table1_unseen_states.png",
        "modes_adaptive.png: no successful interactions",
        "missing (",
        "- ActAIM proposals: top fraction 0.2, latent scale 0.1",
        "- goal model (Table II): 100 proposals per goal, top fraction 0.4, goal region 0.02 m",
        "**",
    ] {
        assert!(md.contains(needle), "report.md lacks {needle:?}:\n{md}");
    }
    // Our numbers, in percent with one decimal.
    let door = metrics::table1(&inputs.table1_outcomes)["actaim"]["unseen_states"]["door"];
    assert!(md.contains(&format!("{:.1}", door.ssr * 100.0)));

    // The figures.
    let fig = out.join("figures");
    for name in [
        "table1_unseen_states.png",
        "table1_unseen_instances.png",
        "table1_unseen_categories.png",
        "table1_avg.png",
        "table2.png",
        "modes_random.png",
        "qp_0.png",
        "training_curves.png",
    ] {
        let p = fig.join(name);
        assert!(p.is_file(), "{} missing", p.display());
        assert!(files.figures.contains(&p), "{name} not listed");
        let bytes = std::fs::read(&p).expect("png");
        assert_eq!(&bytes[1..4], b"PNG");
    }
    assert!(!fig.join("modes_adaptive.png").exists());
    assert_eq!(files.figures.len(), 8);

    // No temporary files left behind.
    for entry in std::fs::read_dir(&out).expect("dir") {
        let name = entry.expect("entry").file_name();
        let name = name.to_string_lossy();
        assert!(!name.starts_with('.'), "left over {name}");
    }
}

#[test]
fn empty_inputs_still_write_a_report() {
    let dir = tempfile::tempdir().expect("tempdir");
    let files = write_report(dir.path(), &ReportInputs::default()).expect("report");
    let md = std::fs::read_to_string(&files.report).expect("report.md");
    assert!(md.contains("No Table I outcomes were recorded."));
    assert!(md.contains("No Table II outcomes were recorded."));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&files.metrics).expect("json"))
            .expect("parse");
    assert!(json["table1"].as_object().is_some_and(|o| o.is_empty()));
    assert!(files.figures.is_empty());
}
