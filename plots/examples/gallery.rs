//! Writes one figure of each kind into a folder: `cargo run --example gallery -- OUT_DIR`.

use actaim_plots::{
    HeatmapOptions, LineOptions, Series, grouped_bars, line_chart, line_chart_with, pie,
    scatter_heatmap_with,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "gallery".into()));
    let curve = |scale: f64, rate: f64, noise: f64| -> Vec<(f64, f64)> {
        (0..200)
            .map(|i| {
                let x = i as f64 * 50.0;
                let wiggle = noise * ((i as f64) * 0.7).sin() * (-(i as f64) / 150.0).exp();
                (x, scale * (-(x) / rate).exp() + 0.05 + wiggle)
            })
            .collect()
    };
    let series = vec![
        Series::new("train loss", curve(2.0, 2000.0, 0.08)),
        Series::new("validation loss", curve(2.1, 2600.0, 0.03)),
        Series::new("mode-selector loss (cVAE KL)", curve(1.2, 4000.0, 0.05)),
    ];
    line_chart(
        out.join("loss.png"),
        "Training loss",
        "step",
        "loss",
        &series,
    )?;
    let opts = LineOptions {
        log_y: true,
        ..LineOptions::default()
    };
    line_chart_with(
        out.join("loss_log.png"),
        "Training loss (log y)",
        "step",
        "loss",
        &series,
        &opts,
    )?;

    let groups: Vec<String> = [
        "train objects",
        "test: seen categories",
        "test: novel categories",
        "overall",
    ]
    .map(String::from)
    .to_vec();
    let bars = vec![
        ("ActAIM".to_string(), vec![0.82, 0.71, 0.64, 0.72]),
        ("random policy".to_string(), vec![0.21, 0.18, 0.15, 0.18]),
        ("no mode selector".to_string(), vec![0.66, 0.55, 0.43, 0.55]),
    ];
    grouped_bars(
        out.join("bars.png"),
        "Interaction success rate per split",
        "success rate",
        &groups,
        &bars,
    )?;

    let slices = vec![
        ("open door".to_string(), 41.0),
        ("close door".to_string(), 23.0),
        ("open drawer".to_string(), 17.0),
        ("push".to_string(), 12.0),
        ("turn knob".to_string(), 4.0),
        ("no effect".to_string(), 3.0),
    ];
    pie(out.join("pie.png"), "Discovered interaction modes", &slices)?;

    let mut points = Vec::new();
    for i in 0..60 {
        for j in 0..40 {
            let (x, y) = (i as f64 * 0.01 - 0.3, j as f64 * 0.01 - 0.2);
            let d = ((x - 0.15).powi(2) + (y - 0.05).powi(2)).sqrt();
            points.push((x, y, (1.0 - d * 5.0).clamp(0.0, 1.0)));
        }
    }
    let opts = HeatmapOptions {
        x_label: "x (m)".into(),
        y_label: "z (m)".into(),
        score_label: "point score Q_p".into(),
        ..HeatmapOptions::default()
    };
    scatter_heatmap_with(
        out.join("heatmap.png"),
        "Point score over the cabinet front",
        &points,
        &opts,
    )?;
    println!("wrote figures to {}", out.display());
    Ok(())
}
