//! `actaim bench peers --quick`: the smoke run of the peer comparison, with
//! PyBullet, MuJoCo and SAPIEN from bench/peers/requirements.lock (installed
//! by scripts/peers-env). It checks that every engine ran the work, that
//! the peers see the same scene through the same camera as ours, and that
//! their outcomes are compared case by case; the figures themselves come
//! from the full run (README, Performance).

#![allow(clippy::unwrap_used)]

use std::process::Command;

use serde_json::Value;

#[test]
fn every_peer_runs_the_same_work_and_is_compared_with_ours() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_actaim"))
        .args(["bench", "peers", "--quick", "--json", "--dir"])
        .arg(dir.path())
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "bench peers failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["objects"].as_array().unwrap().len(), 3);
    assert_eq!(r["random_per_object"], 8);
    for rate in r["ours"]["episodes_per_s"].as_array().unwrap() {
        assert!(rate.as_f64().unwrap() > 0.0);
    }
    let peers = r["peers"].as_array().unwrap();
    let names: Vec<_> = peers
        .iter()
        .map(|p| p["engine"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["pybullet", "mujoco", "sapien"]);
    for p in peers {
        let engine = p["engine"].as_str().unwrap();
        assert!(p["error"].is_null(), "{engine} failed: {}", p["error"]);
        assert!(!p["version"].as_str().unwrap().is_empty(), "{engine}");
        for o in p["objects"].as_array().unwrap() {
            assert_eq!(o["random"].as_array().unwrap().len(), 8, "{engine}");
            assert_eq!(
                o["random_replayed"].as_array().unwrap().len(),
                8,
                "{engine}"
            );
            assert!(o["episodes_per_s"].as_f64().unwrap() > 0.0, "{engine}");
        }
        for key in ["agreement", "agreement_replayed"] {
            let a = &p[key];
            assert_eq!(a["cases"], 24, "{engine} {key}");
            let share = a["label_agreement"].as_f64().unwrap();
            // A frame or unit mistake (an object turned, a joint read in
            // degrees) agrees on little but the many misses.
            assert!(share >= 0.5, "{engine} {key}: {share}");
        }
        // Every depth row is a rate or says why there is none.
        for d in p["depth"].as_array().unwrap() {
            assert!(
                d["images_per_s"].as_f64().is_some_and(|v| v > 0.0)
                    || d["error"].as_str().is_some_and(|e| !e.is_empty()),
                "{engine}: {d}"
            );
        }
    }
    // TinyRenderer ships in the wheel: PyBullet always renders, and its
    // picture of the closed cabinet is ours (the same camera and frame).
    let pybullet = &peers[0];
    assert!(pybullet["depth"][0]["images_per_s"].as_f64().unwrap() > 0.0);
    let m = &pybullet["depth_match"];
    assert!(m["hit_iou"].as_f64().unwrap() > 0.9, "{m}");
    assert!(m["mean_abs_diff_m"].as_f64().unwrap() < 0.03, "{m}");
    for picture in r["pictures"].as_array().unwrap() {
        assert!(std::path::Path::new(picture.as_str().unwrap()).is_file());
    }
}
