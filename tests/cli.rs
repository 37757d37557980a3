//! The real `actaim` binary, run as a user would.

#![allow(clippy::unwrap_used)]

mod common;

use std::path::Path;
use std::process::Command;

use common::{fails, ok};

#[test]
fn objects_list_json_has_every_object_with_its_split() {
    let v: serde_json::Value = serde_json::from_str(&ok(&["objects", "list", "--json"])).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 96);
    for r in rows {
        for key in ["category", "instance", "states", "dofs", "modes", "split"] {
            assert!(r.get(key).is_some(), "missing {key} in {r}");
        }
        assert_eq!(
            r["modes"].as_u64().unwrap(),
            2 * r["dofs"].as_u64().unwrap()
        );
        assert!(r["dofs"].as_u64().unwrap() >= 1);
    }
    let door6 = rows
        .iter()
        .find(|r| r["category"] == "door" && r["instance"] == 6)
        .unwrap();
    assert_eq!(door6["split"][0], "unseen_instances");
    let door0 = rows
        .iter()
        .find(|r| r["category"] == "door" && r["instance"] == 0)
        .unwrap();
    assert_eq!(
        door0["split"],
        serde_json::json!(["train", "train", "train", "unseen_states"])
    );
    let switch = rows.iter().find(|r| r["category"] == "switch").unwrap();
    assert_eq!(switch["split"][0], "unseen_categories");
    assert!(ok(&["objects", "list"]).contains("storage_furniture"));
}

#[test]
fn objects_render_writes_pictures_and_a_cloud() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("door.png");
    let d16 = dir.path().join("door16.png");
    let ply = dir.path().join("door.ply");
    ok(&[
        "objects",
        "render",
        "--category",
        "door",
        "--instance",
        "3",
        "--state",
        "1",
        "--view",
        "2",
        "--out",
        png.to_str().unwrap(),
        "--depth16",
        d16.to_str().unwrap(),
        "--ply",
        ply.to_str().unwrap(),
    ]);
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (128, 128));
    let depth = image::open(&d16).unwrap();
    assert!(matches!(depth, image::DynamicImage::ImageLuma16(_)));
    let cloud = std::fs::read_to_string(&ply).unwrap();
    assert!(cloud.starts_with("ply") && cloud.lines().count() > 50);
}

#[test]
fn bad_selections_are_clear_errors() {
    let e = fails(&[
        "objects",
        "render",
        "--category",
        "door",
        "--instance",
        "9",
        "--out",
        "/tmp/x.png",
    ]);
    assert!(e.contains("door instance 9"), "{e}");
    let e = fails(&[
        "objects",
        "render",
        "--category",
        "door",
        "--view",
        "7",
        "--out",
        "/tmp/x.png",
    ]);
    assert!(e.contains("view index 7 out of range"), "{e}");
    let e = fails(&[
        "objects",
        "render",
        "--category",
        "door",
        "--state",
        "5",
        "--out",
        "/tmp/x.png",
    ]);
    assert!(e.contains("state 5"), "{e}");
    let e = fails(&[
        "objects",
        "render",
        "--category",
        "sofa",
        "--out",
        "/tmp/x.png",
    ]);
    assert!(e.contains("unknown category 'sofa'"), "{e}");
    assert!(!e.contains("panicked"));
}

#[test]
fn urdf_export_then_load() {
    let dir = tempfile::tempdir().unwrap();
    let out = ok(&[
        "objects",
        "export-urdf",
        "--category",
        "window",
        dir.path().to_str().unwrap(),
    ]);
    assert!(out.contains("wrote 8 URDF files"), "{out}");
    let path = dir.path().join("window_2/mobility.urdf");
    let text = ok(&["objects", "load-urdf", path.to_str().unwrap()]);
    assert!(
        text.contains("window_2") && text.contains("revolute"),
        "{text}"
    );
}

#[test]
fn a_bad_urdf_names_file_and_element() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mobility.urdf");
    std::fs::write(&path, r#"<robot name="x"><link name="a"/><joint name="lid" type="hinge"><parent link="a"/><child link="a"/></joint></robot>"#).unwrap();
    let e = fails(&["objects", "load-urdf", path.to_str().unwrap()]);
    assert!(
        e.contains("mobility.urdf")
            && e.contains("joint 'lid'")
            && e.contains("unknown joint type 'hinge'"),
        "{e}"
    );
    let e = fails(&["objects", "load-urdf", "/nonexistent/m.urdf"]);
    assert!(e.contains("/nonexistent/m.urdf"), "{e}");
}

#[test]
fn interact_executes_and_reports_or_rejects() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("i");
    let text = ok(&[
        "interact",
        "--category",
        "storage_furniture",
        "--instance",
        "0",
        "--seed",
        "3",
        "--out-dir",
        out_dir.to_str().unwrap(),
    ]);
    assert!(
        text.contains("action: p =") && text.contains("dof0:"),
        "{text}"
    );
    for f in ["before.png", "after.png", "outcome.json"] {
        assert!(Path::new(&out_dir.join(f)).is_file(), "{f}");
    }
    let outcome: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("outcome.json")).unwrap())
            .unwrap();
    assert!(outcome["trajectory"].as_array().unwrap().len() > 10);
    let e = fails(&[
        "interact",
        "--category",
        "door",
        "--point",
        "nan,0,0",
        "--direction",
        "1,0,0",
        "--out-dir",
        out_dir.to_str().unwrap(),
    ]);
    assert!(e.contains("point p is not finite"), "{e}");
    assert_eq!(e.matches("not finite").count(), 1, "said once: {e}");
    // Negative components parse; --direction alone is refused, not ignored.
    ok(&[
        "interact",
        "--category",
        "storage_furniture",
        "--point",
        "0.4,-0.1,0.5",
        "--approach",
        "-1,0,0",
        "--direction",
        "1,0,0",
        "--out-dir",
        out_dir.to_str().unwrap(),
    ]);
    fails(&["interact", "--category", "door", "--direction", "1,0,0"]);
    let e = fails(&[
        "interact",
        "--category",
        "door",
        "--point",
        "1,0,1",
        "--approach",
        "0,0,0",
        "--direction",
        "1,0,0",
    ]);
    assert!(e.contains("--approach"), "{e}");
}

#[test]
fn bench_sim_json_has_the_figures() {
    let v: serde_json::Value =
        serde_json::from_str(&ok(&["bench", "sim", "--json", "--seconds", "0.05"])).unwrap();
    for key in [
        "episodes_per_s",
        "depth128_images_per_s",
        "depth320_images_per_s",
        "tsdf_view_ms",
    ] {
        assert!(v[key].as_f64().unwrap() > 0.0, "{key}: {v}");
    }
    assert_eq!(v["episode_succeeds"], true);
    let e = fails(&["bench", "sim", "--seconds", "inf"]);
    assert!(e.contains("--seconds"), "{e}");
}

#[test]
fn the_survey_writes_pictures_and_tables() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let text = ok(&["survey", "--out", out.to_str().unwrap(), "--actions", "2"]);
    assert!(text.contains("success rate"), "{text}");
    let csv = std::fs::read_to_string(out.join("random_interaction.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 96 * 4);
    assert!(out.join("library.png").is_file() && out.join("summary.md").is_file());
    assert_eq!(std::fs::read_dir(out.join("objects")).unwrap().count(), 96);
    // Same seed, same results.
    let out2 = dir.path().join("run2");
    ok(&["survey", "--out", out2.to_str().unwrap(), "--actions", "2"]);
    assert_eq!(
        csv,
        std::fs::read_to_string(out2.join("random_interaction.csv")).unwrap()
    );
}

#[test]
fn collect_then_inspect_and_recover_shards() {
    let dir = tempfile::tempdir().unwrap();
    let campaign = dir.path().join("c.toml");
    std::fs::write(
        &campaign,
        "name = \"cli\"\nrounds = 1\nbootstrap_actions_per_task = 0\nmax_batch = 8\n[tasks]\ncategories = [\"door\"]\ninstances = [0]\nstates = [1]\nviews = [2]\n[sampler]\nactions_per_round = 8\n",
    )
    .unwrap();
    let out = dir.path().join("run");
    let text = ok(&[
        "collect",
        "--campaign",
        campaign.to_str().unwrap(),
        "--workers",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(text.contains("collected 8 interactions"), "{text}");
    let shards = out.join("shards");
    let v: serde_json::Value = serde_json::from_str(&ok(&[
        "shards",
        "inspect",
        shards.to_str().unwrap(),
        "--json",
    ]))
    .unwrap();
    assert_eq!(v["interactions"], 8);
    assert_eq!(v["tasks"].as_array().unwrap().len(), 1);
    assert!(v["positives"].as_u64().is_some());
    // Cut a shard short and recover it.
    let file = std::fs::read_dir(&shards)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .unwrap();
    let bytes = std::fs::read(&file).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let e = fails(&["shards", "inspect", cut.to_str().unwrap()]);
    assert!(e.contains("cut.mcap"), "{e}");
    let fixed = dir.path().join("fixed.mcap");
    let text = ok(&[
        "shards",
        "recover",
        cut.to_str().unwrap(),
        fixed.to_str().unwrap(),
    ]);
    assert!(text.contains("recovered"), "{text}");
    ok(&["shards", "inspect", fixed.to_str().unwrap()]);
}

#[test]
fn the_main_job_refuses_a_campaign_without_bootstrap_and_bad_eval_settings() {
    let dir = tempfile::tempdir().unwrap();
    let campaign = dir.path().join("c.toml");
    std::fs::write(&campaign, "name = \"nb\"\nbootstrap_actions_per_task = 0\n").unwrap();
    let out = dir.path().join("run");
    let e = fails(&[
        "run",
        "--campaign",
        campaign.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(e.contains("no bootstrap"), "{e}");
    // Nothing to evaluate or report yet: clear errors, no panic.
    let e = fails(&["report", "--run", out.to_str().unwrap()]);
    assert!(e.contains("actaim eval"), "{e}");
    let e = fails(&["eval", "--run", out.to_str().unwrap(), "--proposals", "0"]);
    assert!(e.contains("proposals"), "{e}");
    let e = fails(&[
        "eval",
        "--run",
        out.to_str().unwrap(),
        "--top-fraction",
        "NaN",
    ]);
    assert!(e.contains("top fraction"), "{e}");
    let e = fails(&[
        "eval",
        "--run",
        out.to_str().unwrap(),
        "--latent-scale",
        "0",
    ]);
    assert!(e.contains("latent scale"), "{e}");
    // No trained model to tune.
    let e = fails(&["tune", "--run", out.to_str().unwrap()]);
    assert!(e.contains("train it first"), "{e}");
    let e = fails(&[
        "tune",
        "--run",
        out.to_str().unwrap(),
        "--model",
        "actaim_triplane",
    ]);
    assert!(e.contains("no actaim_triplane model"), "{e}");
    let e = fails(&["tune", "--run", out.to_str().unwrap(), "--model", "goal"]);
    assert!(e.contains("possible values"), "{e}");
}

/// `actaim eval --campaign` over a folder campaign evaluates the folder's
/// test splits (here the random baseline alone: no model is trained).
#[test]
fn eval_over_a_folder_campaign_tests_the_folders_objects() {
    let dir = tempfile::tempdir().unwrap();
    for id in ["100", "200", "300"] {
        actaim_objects::testing::write_partnet_like_cabinet(&dir.path().join("objects"), id)
            .unwrap();
    }
    let campaign = dir.path().join("folder.toml");
    std::fs::write(
        &campaign,
        "name = \"folder\"\n[tasks]\nurdf_dir = \"objects\"\n[tasks.split]\ntest_objects = [\"300\"]\n",
    )
    .unwrap();
    let run = dir.path().join("run");
    let args = |campaign: &str| {
        vec![
            "eval".to_string(),
            "--run".into(),
            run.display().to_string(),
            "--campaign".into(),
            campaign.into(),
            "--proposals".into(),
            "4".into(),
            "--per-category".into(),
            "1".into(),
        ]
    };
    let given = args(campaign.to_str().unwrap());
    ok(&given.iter().map(String::as_str).collect::<Vec<_>>());
    let text = std::fs::read_to_string(run.join("eval/outcomes.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let keys: Vec<(String, String, u64)> = v["results"]["table1"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| {
            let k = &o["key"];
            (
                k["split"].as_str().unwrap().to_string(),
                k["object"].as_str().unwrap().to_string(),
                k["state"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(keys.len(), 2, "{keys:?}");
    assert_eq!(keys[0].0, "unseen_states");
    assert!(keys[0].1 == "100" || keys[0].1 == "200", "{keys:?}");
    assert_eq!(
        (keys[1].0.as_str(), keys[1].1.as_str()),
        ("unseen_instances", "300")
    );
    // The folder is recorded with the settings.
    assert!(
        v["config"]["selection"]["objects"]["source"]["dir"]
            .as_str()
            .unwrap()
            .ends_with("objects")
    );
    // A folder campaign naming an object the folder lacks: named.
    std::fs::write(
        &campaign,
        "name = \"folder\"\n[tasks]\nurdf_dir = \"objects\"\nobjects = [\"999\"]\n",
    )
    .unwrap();
    let e = fails(&given.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(e.contains("'999'"), "{e}");
}

#[test]
fn cluster_init_makes_a_private_token_once_and_keeps_it() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let secrets = dir.path().join("secrets");
    let s = secrets.to_str().unwrap();
    assert!(ok(&["cluster", "init", "--secrets", s]).contains("wrote a new token"));
    let token = std::fs::read_to_string(secrets.join("token")).unwrap();
    assert_eq!(token.len(), 64, "{token}");
    assert!(token.chars().all(|c| c.is_ascii_hexdigit()));
    let mode = std::fs::metadata(secrets.join("token"))
        .unwrap()
        .permissions()
        .mode();
    assert_eq!(mode & 0o777, 0o400);
    // A restarted cluster keeps its token: workers holding it stay valid.
    assert!(ok(&["cluster", "init", "--secrets", s]).contains("kept"));
    assert_eq!(
        std::fs::read_to_string(secrets.join("token")).unwrap(),
        token
    );
}

#[test]
fn cluster_health_names_a_coordinator_that_is_not_there() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let url = format!("http://127.0.0.1:{port}");
    let e = fails(&[
        "cluster",
        "health",
        "--coordinator",
        &url,
        "--timeout-s",
        "1",
    ]);
    assert!(e.contains(&url), "{e}");
}

#[test]
fn cluster_drain_stops_a_process_and_waits_for_it() {
    let mut child = Command::new("sleep").arg("60").spawn().unwrap();
    let pid = child.id().to_string();
    // Reaped as soon as it ends, as a container runtime would.
    let reaper = std::thread::spawn(move || child.wait().unwrap());
    let out = ok(&["cluster", "drain", "--pid", &pid, "--timeout-s", "10"]);
    assert!(out.contains("stopped"), "{out}");
    assert!(!reaper.join().unwrap().success(), "SIGTERM ended it");
}

/// The environment a running `actaim` process ended up with.
#[cfg(all(feature = "torch", target_os = "linux", target_env = "gnu"))]
fn environ_of(env: Option<&str>) -> String {
    let mut c = Command::new(common::BIN);
    // A worker with nobody to talk to retries (for minutes): it stays up
    // long enough to be looked at.
    c.args([
        "worker",
        "--coordinator",
        "http://127.0.0.1:9",
        "--name",
        "env",
    ])
    .env("ACTAIM_TOKEN", "secret")
    .env_remove("GLIBC_TUNABLES")
    .stdout(std::process::Stdio::null())
    .stderr(std::process::Stdio::null());
    if let Some(v) = env {
        c.env("GLIBC_TUNABLES", v);
    }
    let mut child = common::Proc(c.spawn().unwrap());
    let path = format!("/proc/{}/environ", child.0.id());
    let start = std::time::Instant::now();
    loop {
        let text = String::from_utf8_lossy(&std::fs::read(&path).unwrap_or_default()).into_owned();
        // The re-executed image's environment, once it is there.
        if text.contains("GLIBC_TUNABLES") || start.elapsed() > std::time::Duration::from_secs(10) {
            let _ = child.0.kill();
            return text;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

#[cfg(all(feature = "torch", target_os = "linux", target_env = "gnu"))]
#[test]
fn the_binary_runs_with_the_allocator_tuned_for_libtorch_unless_told_otherwise() {
    // The default build re-executes itself with glibc's tunables set.
    let tuned = environ_of(None);
    assert!(
        tuned.contains("GLIBC_TUNABLES=glibc.malloc.mmap_threshold=33554432"),
        "{tuned}"
    );
    assert!(tuned.contains("glibc.malloc.hugetlb=1"), "{tuned}");
    // A user's own setting wins (an empty one turns the tuning off).
    let own = environ_of(Some(""));
    assert!(!own.contains("mmap_threshold"), "{own}");
}
