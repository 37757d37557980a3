//! The main job end to end on a tiny campaign, with real processes: the
//! coordinator and two workers collect (bootstrap, autoencoder trained
//! and published in between, labeled rounds), every model trains, the
//! harness evaluates every test observation and the report is written
//! with exactly the numbers (and intervals) the harness's outcomes give;
//! the same seed gives the same autoencoder, the same outcomes and the
//! same metrics.json byte for byte, whichever worker took which lease;
//! rerun, the job resumes without redoing anything, and a retrained model
//! is evaluated again.

#![allow(clippy::unwrap_used)]

mod common;

use std::process::Command;

use common::{BIN, campaign};

const TINY: &str = r#"
name = "tiny"
rounds = 2
bootstrap_actions_per_task = 8
max_batch = 8
[tasks]
categories = ["storage_furniture", "door"]
instances = [0]
states = [0, 1]
views = [2]
[sampler]
actions_per_round = 8
"#;

fn run(out: &std::path::Path, campaign: &std::path::Path) -> String {
    let o = Command::new(BIN)
        .args([
            "run",
            "--out",
            out.to_str().unwrap(),
            "--campaign",
            campaign.to_str().unwrap(),
            "--workers",
            "2",
            "--ae-epochs",
            "1",
            "--epochs",
            "1",
            "--goal-epochs",
            "1",
            "--proposals",
            "4",
            "--goal-proposals",
            "2",
            "--per-category",
            "1",
        ])
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "actaim run failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    stdout
}

/// The same tree of numbers (read back from text, a float may differ in
/// its last bit: serde_json's default parser is not round-trip exact).
fn same_numbers(a: &serde_json::Value, b: &serde_json::Value) {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>());
            for (k, v) in x {
                same_numbers(v, &y[k]);
            }
        }
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-12, "{x} != {y}");
        }
        _ => assert_eq!(a, b),
    }
}

#[test]
fn the_pipeline_writes_the_report_of_the_numbers_the_harness_computed() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(dir.path(), TINY);
    let out = dir.path().join("run");
    let stdout = run(&out, &c);
    assert!(stdout.contains("published the trained encoder"), "{stdout}");
    eprintln!(
        "stage seconds: {}",
        std::fs::read_to_string(out.join("stages.json")).unwrap()
    );
    for f in [
        "report.md",
        "metrics.json",
        "stages.json",
        "eval/outcomes.json",
        "actaim/actaim.safetensors",
        "actaim_triplane/actaim_triplane.safetensors",
        "where2act/where2act.safetensors",
        "goal/goal.safetensors",
        "autoencoder/encoder.safetensors",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // metrics.json holds the harness's numbers, recomputed here from the
    // raw outcomes.
    let outcomes: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("eval/outcomes.json")).unwrap())
            .unwrap();
    let table1: Vec<actaim_eval::outcome::ObservationOutcomes> =
        serde_json::from_value(outcomes["results"]["table1"].clone()).unwrap();
    let table2: Vec<actaim_eval::outcome::GoalOutcomes> =
        serde_json::from_value(outcomes["results"]["table2"].clone()).unwrap();
    assert!(!table1.is_empty() && !table2.is_empty());
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    // Every model says where it trained: here, where it was evaluated.
    let machine = metrics["machine"].as_str().unwrap();
    assert_eq!(outcomes["machine"], machine);
    let models = metrics["models"].as_array().unwrap();
    assert_eq!(models.len(), 5, "{models:?}");
    for m in models {
        assert_eq!(m["trained_on"], serde_json::json!([machine]), "{m}");
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("- trained on: the same machine\n"),
        "{report}"
    );
    same_numbers(
        &metrics["table1"],
        &serde_json::to_value(actaim_eval::metrics::table1(&table1)).unwrap(),
    );
    same_numbers(
        &metrics["table2"],
        &serde_json::to_value(actaim_eval::metrics::table2(&table2)).unwrap(),
    );
    for method in ["actaim", "random", "where2act", "actaim_triplane"] {
        for split in ["unseen_states", "unseen_instances", "unseen_categories"] {
            let v = &metrics["table1"][method][split]["avg"];
            for metric in ["ssr", "eta", "entropy"] {
                let x = v[metric].as_f64().unwrap();
                assert!((0.0..=1.0).contains(&x), "{method} {split} {metric} = {x}");
            }
        }
    }
    for task in ["dec_dof", "inc_dof"] {
        assert!(metrics["table2"]["actaim"][task]["unseen_states"]["avg"].is_number());
    }
    // The intervals too: recomputed from the outcomes with the run's seed.
    let summary = actaim_eval::summary::summarize(
        &table1,
        &table2,
        &actaim_eval::summary::BootstrapConfig::default(),
    );
    same_numbers(
        &metrics["intervals"],
        &serde_json::to_value(&summary).unwrap(),
    );
    assert!(
        metrics["intervals"]["ratios"]["actaim/random ssr"]["unseen_states"]["avg"]["lo"]
            .is_number()
            || metrics["table1"]["random"]["unseen_states"]["avg"]["ssr"] == 0.0
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("unseen_states") || report.contains("Unseen states"));
    assert!(out.join("figures").read_dir().unwrap().count() >= 3);

    // The same campaign and seed in another folder: the same autoencoder
    // (trained on the bootstrap two workers collected), the same outcomes
    // and the same metrics.json, byte for byte, whichever worker wrote
    // which shard.
    let other = dir.path().join("other");
    run(&other, &c);
    for f in [
        "autoencoder/encoder.safetensors",
        "actaim/actaim.safetensors",
        "where2act/where2act.safetensors",
        "eval/outcomes.json",
        "metrics.json",
    ] {
        assert!(
            std::fs::read(out.join(f)).unwrap() == std::fs::read(other.join(f)).unwrap(),
            "same seed, a different {f}"
        );
    }

    // Where2Act's goal proposals draw from their own generator: evaluated
    // without the goal model, which draws first, its Table II outcomes
    // are the same, motion for motion.
    let no_goal = dir.path().join("no-goal");
    std::fs::create_dir(&no_goal).unwrap();
    for m in ["actaim", "actaim_triplane", "where2act"] {
        std::os::unix::fs::symlink(other.join(m), no_goal.join(m)).unwrap();
    }
    let o = Command::new(BIN)
        .args(["eval", "--run"])
        .arg(&no_goal)
        .args([
            "--per-category",
            "1",
            "--proposals",
            "4",
            "--goal-proposals",
            "2",
        ])
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let where2act_goals = |folder: &std::path::Path| {
        let v: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(folder.join("eval/outcomes.json")).unwrap(),
        )
        .unwrap();
        let goals: Vec<actaim_eval::outcome::GoalOutcomes> =
            serde_json::from_value(v["results"]["table2"].clone()).unwrap();
        let methods: std::collections::BTreeSet<String> =
            goals.iter().map(|g| g.method.clone()).collect();
        let mine: Vec<_> = goals
            .into_iter()
            .filter(|g| g.method == "where2act")
            .collect();
        (methods, serde_json::to_value(mine).unwrap())
    };
    let (with_methods, with_goal) = where2act_goals(&other);
    let (without_methods, without_goal) = where2act_goals(&no_goal);
    assert!(with_methods.contains("actaim"), "{with_methods:?}");
    assert!(!without_methods.contains("actaim"), "{without_methods:?}");
    assert!(with_goal.as_array().is_some_and(|a| !a.is_empty()));
    assert_eq!(
        with_goal, without_goal,
        "Where2Act's Table II moved with the goal model"
    );

    // Rerun: every stage finds its work done.
    let before = std::fs::read_to_string(out.join("eval/outcomes.json")).unwrap();
    let again = run(&out, &c);
    assert!(again.contains("evaluation already done"), "{again}");
    assert_eq!(
        before,
        std::fs::read_to_string(out.join("eval/outcomes.json")).unwrap()
    );

    // A retrained model (one epoch more: other weights) is evaluated
    // again, and the report names the weights it describes.
    let w2a = out.join("where2act");
    let o = Command::new(BIN)
        .args(["train", "where2act", "--shards"])
        .arg(out.join("shards"))
        .arg("--encoder")
        .arg(out.join("autoencoder/encoder.safetensors"))
        .arg("--out")
        .arg(&w2a)
        .args(["--epochs", "2"])
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let again = run(&out, &c);
    assert!(!again.contains("evaluation already done"), "{again}");
    let outcomes: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("eval/outcomes.json")).unwrap())
            .unwrap();
    let digest =
        actaim_store::sha256_hex(&std::fs::read(w2a.join("where2act.safetensors")).unwrap());
    assert_eq!(outcomes["checkpoints"]["where2act"], digest.as_str());
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains(&digest[..12]),
        "the report names the weights"
    );

    // The validation sweep of the inference settings, with prior latents
    // resampled by their own Q_p (3 candidates per kept latent) beside
    // the plain prior, each with and without the goal region: every row
    // scored and recorded.
    let o = Command::new(BIN)
        .args(["tune", "--run"])
        .arg(&out)
        .args(["--per-category", "1", "--top-fractions", "0.2"])
        .args(["--latent-scales", "0.75", "--latent-candidates", "1,3"])
        .args(["--goal-regions", "0,0.02"])
        .args(["--proposals", "4", "--goal-proposals", "2"])
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sweep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("tune/validation.json")).unwrap())
            .unwrap();
    let candidates: Vec<u64> = sweep["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["settings"]["latent_candidates"].as_u64().unwrap())
        .collect();
    assert_eq!(candidates, vec![1, 1, 3, 3]);
    let regions: Vec<f64> = sweep["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["goal_region_m"].as_f64().unwrap())
        .collect();
    let expected = [0.0, 0.02, 0.0, 0.02];
    assert_eq!(regions.len(), expected.len(), "{regions:?}");
    for (got, want) in regions.iter().zip(expected) {
        assert!((got - want).abs() < 1e-6, "{regions:?}");
    }
    for r in sweep["rows"].as_array().unwrap() {
        let ssr = r["actaim"]["ssr"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&ssr), "{r}");
    }
    // The tri-plane ablation is scored alike, into its own folder (here
    // with 4 critic-ranked action candidates per proposal): the default
    // model's sweep is left as it was.
    let o = Command::new(BIN)
        .args(["tune", "--run"])
        .arg(&out)
        .args(["--model", "actaim_triplane", "--per-category", "1"])
        .args(["--top-fractions", "0.2", "--latent-scales", "0.75"])
        .args(["--action-candidates", "4"])
        .args(["--proposals", "4", "--goal-proposals", "2"])
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ablation: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("tune/actaim_triplane/validation.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(ablation["rows"].as_array().unwrap().len(), 1);
    assert_eq!(ablation["rows"][0]["settings"]["action_candidates"], 4);
    let ssr = ablation["rows"][0]["actaim"]["ssr"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&ssr), "{ablation}");
    assert_eq!(ablation["observations"], sweep["observations"]);
    let again: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("tune/validation.json")).unwrap())
            .unwrap();
    assert_eq!(again, sweep);
}
