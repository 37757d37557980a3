use std::collections::HashSet;
use std::path::Path;

use actaim_plots::{
    DEFAULT_SIZE, HeatmapOptions, LineOptions, PlotError, Series, grouped_bars, line_chart,
    line_chart_with, pie, scatter_heatmap, scatter_heatmap_with,
};

/// Decodes the PNG, checks its size and that it is not one flat colour; returns the image.
fn check_png(path: &Path, size: (u32, u32)) -> image::RgbImage {
    let img = image::open(path)
        .unwrap_or_else(|e| panic!("{} does not decode: {e}", path.display()))
        .to_rgb8();
    assert_eq!(img.dimensions(), size, "{}", path.display());
    let colours: HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(
        colours.len() > 20,
        "{} has only {} colours",
        path.display(),
        colours.len()
    );
    img
}

/// Dark (text-like) pixels in rows `y0..y1`: the title band must contain rendered glyphs.
fn dark_pixels(img: &image::RgbImage, y0: u32, y1: u32) -> usize {
    (y0..y1)
        .flat_map(|y| (0..img.width()).map(move |x| (x, y)))
        .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&c| c < 100))
        .count()
}

fn loss_series() -> Vec<Series> {
    let curve = |scale: f64| -> Vec<(f64, f64)> {
        (0..100)
            .map(|i| {
                (
                    f64::from(i) * 10.0,
                    scale * (-f64::from(i) / 30.0).exp() + 0.01,
                )
            })
            .collect()
    };
    vec![
        Series::new("train", curve(2.0)),
        Series::new("validation", curve(2.5)),
    ]
}

fn invalid_reason(err: PlotError) -> String {
    match &err {
        PlotError::InvalidInput { .. } => err.to_string(),
        other => panic!("expected InvalidInput, got {other:?}"),
    }
}

#[test]
fn line_chart_writes_png_with_text() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("figs/loss.png"); // parent folder is created
    let out = line_chart(&path, "Training loss", "step", "loss", &loss_series()).unwrap();
    assert_eq!(out, path);
    let img = check_png(&path, DEFAULT_SIZE);
    assert!(dark_pixels(&img, 0, 36) > 100, "title text missing");
}

#[test]
fn line_chart_log_y_and_custom_size() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("loss_log.png");
    let opts = LineOptions {
        log_y: true,
        size: (1000, 600),
    };
    line_chart_with(&path, "Loss (log)", "step", "loss", &loss_series(), &opts).unwrap();
    check_png(&path, (1000, 600));
}

#[test]
fn line_chart_single_point_series() {
    // A degenerate range (one point, flat line) must still draw.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("one.png");
    let s = [Series::new("only", vec![(5.0, 0.3)])];
    line_chart(&path, "One point", "x", "y", &s).unwrap();
    check_png(&path, DEFAULT_SIZE);
}

#[test]
fn line_chart_rejects_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.png");
    let msg = invalid_reason(line_chart(&p, "t", "x", "y", &[]).unwrap_err());
    assert!(msg.contains("no series"), "{msg}");

    let empty = [Series::new("train", vec![])];
    let msg = invalid_reason(line_chart(&p, "t", "x", "y", &empty).unwrap_err());
    assert!(msg.contains("'train' has no points"), "{msg}");

    let nan = [Series::new("train", vec![(0.0, 1.0), (1.0, f64::NAN)])];
    let msg = invalid_reason(line_chart(&p, "t", "x", "y", &nan).unwrap_err());
    assert!(msg.contains("point 1 is not finite"), "{msg}");

    let inf = [Series::new("val", vec![(f64::INFINITY, 1.0)])];
    let msg = invalid_reason(line_chart(&p, "t", "x", "y", &inf).unwrap_err());
    assert!(msg.contains("not finite"), "{msg}");

    let zero = [Series::new("train", vec![(0.0, 1.0), (1.0, 0.0)])];
    let opts = LineOptions {
        log_y: true,
        ..LineOptions::default()
    };
    let msg = invalid_reason(line_chart_with(&p, "t", "x", "y", &zero, &opts).unwrap_err());
    assert!(msg.contains("log-scale y needs y > 0"), "{msg}");

    let tiny = LineOptions {
        size: (10, 10),
        ..LineOptions::default()
    };
    let msg =
        invalid_reason(line_chart_with(&p, "t", "x", "y", &loss_series(), &tiny).unwrap_err());
    assert!(msg.contains("figure size 10x10"), "{msg}");
    assert!(!p.exists(), "nothing is written for bad input");
}

fn splits() -> Vec<String> {
    ["train", "test seen", "test novel"]
        .map(String::from)
        .to_vec()
}

#[test]
fn grouped_bars_writes_png() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bars.png");
    let series = vec![
        ("ActAIM".to_string(), vec![0.8, 0.7, 0.6]),
        ("random".to_string(), vec![0.2, 0.15, 0.1]),
    ];
    grouped_bars(&path, "Success rate", "success rate", &splits(), &series).unwrap();
    let img = check_png(&path, DEFAULT_SIZE);
    assert!(dark_pixels(&img, 0, 36) > 100, "title text missing");
}

#[test]
fn grouped_bars_negative_and_large_values() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bars_neg.png");
    let series = vec![("delta".to_string(), vec![-3.0, 12.5, 40.0])];
    grouped_bars(&path, "", "change", &splits(), &series).unwrap();
    check_png(&path, DEFAULT_SIZE);
}

#[test]
fn grouped_bars_rejects_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.png");
    let s = vec![("a".to_string(), vec![0.1, 0.2, 0.3])];
    let msg = invalid_reason(grouped_bars(&p, "t", "y", &[], &s).unwrap_err());
    assert!(msg.contains("no groups"), "{msg}");
    let msg = invalid_reason(grouped_bars(&p, "t", "y", &splits(), &[]).unwrap_err());
    assert!(msg.contains("no series"), "{msg}");
    let short = vec![("a".to_string(), vec![0.1, 0.2])];
    let msg = invalid_reason(grouped_bars(&p, "t", "y", &splits(), &short).unwrap_err());
    assert!(
        msg.contains("'a' has 2 values but there are 3 groups"),
        "{msg}"
    );
    let nan = vec![("a".to_string(), vec![0.1, f64::NAN, 0.3])];
    let msg = invalid_reason(grouped_bars(&p, "t", "y", &splits(), &nan).unwrap_err());
    assert!(msg.contains("group 'test seen' is not finite"), "{msg}");
}

#[test]
fn pie_writes_png() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pie.png");
    let slices = vec![
        ("open".to_string(), 5.0),
        ("close".to_string(), 3.0),
        ("push".to_string(), 1.0),
        ("unused".to_string(), 0.0),
    ];
    pie(&path, "Mode shares", &slices).unwrap();
    let img = check_png(&path, DEFAULT_SIZE);
    assert!(dark_pixels(&img, 0, 36) > 100, "title text missing");
}

#[test]
fn pie_single_slice() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pie1.png");
    pie(&path, "All one mode", &[("open".to_string(), 1.0)]).unwrap();
    check_png(&path, DEFAULT_SIZE);
}

#[test]
fn pie_rejects_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.png");
    let msg = invalid_reason(pie(&p, "t", &[]).unwrap_err());
    assert!(msg.contains("no slices"), "{msg}");
    let neg = [("a".to_string(), 1.0), ("b".to_string(), -1.0)];
    let msg = invalid_reason(pie(&p, "t", &neg).unwrap_err());
    assert!(
        msg.contains("slice 'b' must be a finite value >= 0"),
        "{msg}"
    );
    let nan = [("a".to_string(), f64::NAN)];
    let msg = invalid_reason(pie(&p, "t", &nan).unwrap_err());
    assert!(msg.contains("slice 'a'"), "{msg}");
    let zeros = [("a".to_string(), 0.0), ("b".to_string(), 0.0)];
    let msg = invalid_reason(pie(&p, "t", &zeros).unwrap_err());
    assert!(msg.contains("all slices are 0"), "{msg}");
}

fn cloud() -> Vec<(f64, f64, f64)> {
    (0..2000)
        .map(|i| {
            let t = f64::from(i) * 0.01;
            let (x, y) = (t.cos() * (1.0 + t * 0.05), t.sin() * 0.6);
            (x, y, (0.5 + 0.5 * (t * 0.3).sin()).clamp(0.0, 1.0))
        })
        .collect()
}

#[test]
fn scatter_heatmap_writes_png() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("heat.png");
    scatter_heatmap(&path, "Point score", &cloud()).unwrap();
    let img = check_png(&path, DEFAULT_SIZE);
    assert!(dark_pixels(&img, 0, 36) > 100, "title text missing");
}

#[test]
fn scatter_heatmap_options_and_out_of_unit_scores() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("heat2.png");
    let pts: Vec<_> = cloud()
        .into_iter()
        .map(|(x, y, s)| (x, y, 4.0 * s - 2.0))
        .collect();
    let opts = HeatmapOptions {
        x_label: "u (px)".into(),
        y_label: "v (px)".into(),
        score_label: "logit".into(),
        equal_aspect: false,
        point_radius: Some(2),
        size: (640, 480),
    };
    scatter_heatmap_with(&path, "Logits", &pts, &opts).unwrap();
    check_png(&path, (640, 480));
}

#[test]
fn scatter_heatmap_rejects_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.png");
    let msg = invalid_reason(scatter_heatmap(&p, "t", &[]).unwrap_err());
    assert!(msg.contains("no points"), "{msg}");
    let nan = [(0.0, 0.0, 0.5), (1.0, 1.0, f64::NAN)];
    let msg = invalid_reason(scatter_heatmap(&p, "t", &nan).unwrap_err());
    assert!(msg.contains("point 1 is not finite"), "{msg}");
}

#[test]
fn output_is_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.png"), dir.path().join("b.png"));
    for p in [&a, &b] {
        line_chart(p, "Loss", "step", "loss", &loss_series()).unwrap();
    }
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    for p in [&a, &b] {
        scatter_heatmap(p, "Score", &cloud()).unwrap();
    }
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn unwritable_path_is_an_io_error() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("not_a_dir");
    std::fs::write(&file, b"x").unwrap();
    let err = pie(file.join("pie.png"), "t", &[("a".to_string(), 1.0)]).unwrap_err();
    assert!(matches!(err, PlotError::Io { .. }), "{err:?}");
    assert!(err.to_string().contains("not_a_dir"), "{err}");
}

#[test]
fn smallest_size_draws() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("small.png");
    let opts = LineOptions {
        log_y: true,
        size: (300, 300),
    };
    line_chart_with(
        &p,
        "A long title that does not fit",
        "step",
        "loss",
        &loss_series(),
        &opts,
    )
    .unwrap();
    check_png(&p, (300, 300));
    let opts = HeatmapOptions {
        size: (300, 300),
        ..HeatmapOptions::default()
    };
    scatter_heatmap_with(&p, "Score", &cloud(), &opts).unwrap();
    check_png(&p, (300, 300));
}

#[test]
fn huge_values_are_rejected_not_panicking() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("huge.png");
    let s = [Series::new("big", vec![(0.0, -f64::MAX), (1.0, f64::MAX)])];
    let msg = invalid_reason(line_chart(&p, "t", "x", "y", &s).unwrap_err());
    assert!(msg.contains("too large"), "{msg}");
}
