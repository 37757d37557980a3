//! Headless PNG figures for actaim: training-loss curves, grouped bar charts, pie charts of
//! mode shares and point-score heatmaps over projected point clouds.
//!
//! Every function takes plain data, validates it (empty input, NaN/inf, mismatched lengths are
//! [`PlotError::InvalidInput`]), draws with `plotters` into an in-memory RGB buffer and writes a
//! PNG to the given path (parent directories are created). Text is rendered with a DejaVu Sans
//! font embedded in the crate, so no system fonts or fontconfig are needed at build or run time.
//! Output is deterministic: the same input gives the same bytes.
#![deny(unsafe_code)]

mod canvas;

use std::error::Error as StdError;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use image::ImageEncoder;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Default figure size in pixels (width, height).
pub const DEFAULT_SIZE: (u32, u32) = (800, 500);

/// Smallest and largest accepted figure side, in pixels.
const MIN_SIDE: u32 = 300;
const MAX_SIDE: u32 = 8192;

/// Font family name the embedded font is registered under (plotters' default family).
const FONT: &str = "sans-serif";
static DEJAVU_SANS: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

const TITLE_PX: f64 = 24.0;
const DESC_PX: f64 = 17.0;
const TICK_PX: f64 = 14.0;
const LEGEND_PX: f64 = 15.0;
const LEGEND_ROW: i32 = 24;
const MARGIN: u32 = 12;

/// Errors from drawing a figure.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The data or options cannot be drawn (empty, NaN/inf, mismatched lengths, ...).
    #[error("{figure}: invalid input: {reason}")]
    InvalidInput {
        figure: &'static str,
        reason: String,
    },
    /// The embedded font was rejected by plotters (should never happen).
    #[error("the embedded DejaVu Sans font could not be registered with plotters")]
    Font,
    /// plotters reported an error while drawing.
    #[error("{figure}: drawing failed: {message}")]
    Draw {
        figure: &'static str,
        message: String,
    },
    /// PNG encoding failed.
    #[error("{figure}: PNG encoding failed: {source}")]
    Encode {
        figure: &'static str,
        #[source]
        source: image::ImageError,
    },
    /// Creating the output directory or writing the file failed.
    #[error("writing {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// Result alias for this crate.
pub type Result<T> = std::result::Result<T, PlotError>;

type DrawResult<T = ()> = std::result::Result<T, Box<dyn StdError + Send + Sync>>;
type Area<'a> = DrawingArea<canvas::Canvas<'a>, Shift>;

/// One named curve of a line chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

impl Series {
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.into(),
            points,
        }
    }
}

/// Options for [`line_chart_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineOptions {
    /// Logarithmic y axis (all y values must then be > 0).
    pub log_y: bool,
    /// Figure size in pixels.
    pub size: (u32, u32),
}

impl Default for LineOptions {
    fn default() -> Self {
        Self {
            log_y: false,
            size: DEFAULT_SIZE,
        }
    }
}

/// Options for [`scatter_heatmap_with`].
#[derive(Debug, Clone, PartialEq)]
pub struct HeatmapOptions {
    pub x_label: String,
    pub y_label: String,
    /// Caption of the colour bar.
    pub score_label: String,
    /// Keep one data unit the same length on both axes (right for projected point clouds).
    pub equal_aspect: bool,
    /// Point radius in pixels; `None` picks one from the number of points.
    pub point_radius: Option<u32>,
    /// Figure size in pixels.
    pub size: (u32, u32),
}

impl Default for HeatmapOptions {
    fn default() -> Self {
        Self {
            x_label: "x".into(),
            y_label: "y".into(),
            score_label: "score".into(),
            equal_aspect: true,
            point_radius: None,
            size: DEFAULT_SIZE,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Line chart
// ---------------------------------------------------------------------------------------------

/// Line chart of one or more series (e.g. training loss per step), with a legend.
pub fn line_chart(
    path: impl AsRef<Path>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<PathBuf> {
    line_chart_with(
        path,
        title,
        x_label,
        y_label,
        series,
        &LineOptions::default(),
    )
}

/// [`line_chart`] with options (log-scale y, size).
pub fn line_chart_with(
    path: impl AsRef<Path>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    opts: &LineOptions,
) -> Result<PathBuf> {
    const FIG: &str = "line_chart";
    let bad = |reason: String| invalid(FIG, reason);
    if series.is_empty() {
        return Err(bad("no series given".into()));
    }
    let (mut x_lo, mut x_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut y_lo, mut y_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        if s.points.is_empty() {
            return Err(bad(format!("series '{}' has no points", s.name)));
        }
        for (i, &(x, y)) in s.points.iter().enumerate() {
            if !x.is_finite() || !y.is_finite() {
                return Err(bad(format!(
                    "series '{}' point {i} is not finite (x={x}, y={y})",
                    s.name
                )));
            }
            if opts.log_y && y <= 0.0 {
                return Err(bad(format!(
                    "log-scale y needs y > 0, but series '{}' point {i} has y={y}",
                    s.name
                )));
            }
            x_lo = x_lo.min(x);
            x_hi = x_hi.max(x);
            y_lo = y_lo.min(y);
            y_hi = y_hi.max(y);
        }
    }
    check_extent(FIG, "x", x_lo, x_hi)?;
    check_extent(FIG, "y", y_lo, y_hi)?;
    let x_range = padded(x_lo, x_hi, 0.0);
    let labels = AxisLabels {
        x: x_label,
        y: y_label,
    };
    render(path.as_ref(), FIG, opts.size, |root| {
        let body = titled(root, title)?;
        let names: Vec<String> = series.iter().map(|s| s.name.clone()).collect();
        let (plot, legend) = split_legend(&body, &names)?;
        if opts.log_y {
            let y = (y_lo / 1.25)..(y_hi * 1.25);
            let (ticks, labelled) = log_ticks(y.start, y.end);
            let y_coord = y.clone().log_scale().with_key_points(ticks);
            line_body(&plot, x_range, y, y_coord, labels, series, Some(&labelled))?;
        } else {
            let y = padded(y_lo, y_hi, 0.05);
            line_body(&plot, x_range, y.clone(), y, labels, series, None)?;
        }
        let entries = legend_entries(&names);
        draw_legend(&legend, &entries, Swatch::Line, MARGIN as i32)
    })
}

#[derive(Clone, Copy)]
struct AxisLabels<'s> {
    x: &'s str,
    y: &'s str,
}

fn line_body<Y>(
    area: &Area<'_>,
    x_range: Range<f64>,
    y_linear: Range<f64>,
    y: Y,
    labels: AxisLabels<'_>,
    series: &[Series],
    log_labels: Option<&[f64]>,
) -> DrawResult
where
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .margin(MARGIN)
        .x_label_area_size(48)
        .y_label_area_size(78)
        .build_cartesian_2d(x_range.clone(), y)?;
    let (nx, ny) = label_counts(area, 78, 48);
    let log_fmt = |v: &f64| {
        let labelled = log_labels.unwrap_or(&[]);
        if labelled.iter().any(|l| (l - v).abs() <= 1e-9 * l.abs()) {
            fmt_tick(*v)
        } else {
            String::new()
        }
    };
    let x_fmt = linear_formatter(&x_range, nx);
    let y_fmt = linear_formatter(&y_linear, ny);
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(labels.x)
        .y_desc(labels.y)
        .label_style((FONT, TICK_PX))
        .axis_desc_style((FONT, DESC_PX))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(210, 210, 210))
        .x_labels(nx)
        .y_labels(ny)
        .x_label_formatter(&x_fmt);
    if log_labels.is_some() {
        mesh.y_label_formatter(&log_fmt);
    } else {
        mesh.y_label_formatter(&y_fmt);
    }
    mesh.draw()?;
    for (i, s) in series.iter().enumerate() {
        let c = palette(i);
        chart.draw_series(LineSeries::new(s.points.iter().copied(), c.stroke_width(2)))?;
        if s.points.len() <= 40 {
            chart.draw_series(s.points.iter().map(|&p| Circle::new(p, 3, c.filled())))?;
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Grouped bars
// ---------------------------------------------------------------------------------------------

/// Grouped bar chart: one cluster per group (e.g. test split), one bar per series (e.g. method)
/// in each cluster. `series[k].1[g]` is the value of series `k` in group `g`. The y axis starts
/// at 0 (or below, for negative values); values in [0, 1] get a fixed 0..1 axis. Values are
/// printed above the bars where they fit.
pub fn grouped_bars(
    path: impl AsRef<Path>,
    title: &str,
    y_label: &str,
    groups: &[String],
    series: &[(String, Vec<f64>)],
) -> Result<PathBuf> {
    const FIG: &str = "grouped_bars";
    let bad = |reason: String| invalid(FIG, reason);
    if groups.is_empty() {
        return Err(bad("no groups given".into()));
    }
    if series.is_empty() {
        return Err(bad("no series given".into()));
    }
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for (name, values) in series {
        if values.len() != groups.len() {
            return Err(bad(format!(
                "series '{name}' has {} values but there are {} groups",
                values.len(),
                groups.len()
            )));
        }
        for (g, &v) in values.iter().enumerate() {
            if !v.is_finite() {
                return Err(bad(format!(
                    "series '{name}' value for group '{}' is not finite ({v})",
                    groups[g]
                )));
            }
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    check_extent(FIG, "bar", lo, hi)?;
    let y_range = if lo >= 0.0 && hi <= 1.0 {
        0.0..1.0
    } else {
        let span = (hi - lo).max(f64::MIN_POSITIVE);
        let lo = if lo < 0.0 { lo - 0.05 * span } else { 0.0 };
        let hi = if hi > 0.0 { hi + 0.08 * span } else { 0.0 };
        padded(lo, hi, 0.0)
    };
    let n_groups = groups.len();
    let n_series = series.len();
    render(path.as_ref(), FIG, DEFAULT_SIZE, |root| {
        let body = titled(root, title)?;
        let names: Vec<String> = series.iter().map(|s| s.0.clone()).collect();
        let (plot, legend) = split_legend(&body, &names)?;
        let mut chart = ChartBuilder::on(&plot)
            .margin(MARGIN)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..n_groups as f64, y_range.clone())?;
        // Group names, shortened to the width of one cluster.
        let cluster_px = chart.plotting_area().dim_in_pixel().0 as f64 / n_groups as f64;
        let tick_style =
            TextStyle::from((FONT, TICK_PX).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
        let (ox, oy) = plot.get_base_pixel();
        for (g, name) in groups.iter().enumerate() {
            let text = fit_text(&plot, name, &tick_style, cluster_px - 6.0)?;
            let (px, py) = chart.backend_coord(&(g as f64 + 0.5, y_range.start));
            plot.draw(&Text::new(text, (px - ox, py - oy + 8), tick_style.clone()))?;
        }
        chart
            .configure_mesh()
            .disable_x_mesh()
            .y_desc(y_label)
            .label_style((FONT, TICK_PX))
            .axis_desc_style((FONT, DESC_PX))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(210, 210, 210))
            .x_labels(0)
            .y_labels(6)
            .y_label_formatter(&linear_formatter(&y_range, 6))
            .draw()?;

        let inner = 0.8; // fraction of a cluster covered by its bars
        let bar_w = inner / n_series as f64;
        let bar_px = cluster_px * bar_w;
        let value_style = TextStyle::from((FONT, 12.0).into_font()).color(&RGBColor(60, 60, 60));
        let base = 0.0f64.clamp(y_range.start, y_range.end);
        for (k, (_, values)) in series.iter().enumerate() {
            let c = palette(k);
            for (g, &v) in values.iter().enumerate() {
                let x0 = g as f64 + (1.0 - inner) / 2.0 + k as f64 * bar_w;
                let x1 = x0 + bar_w;
                let gap = bar_w * 0.06;
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x0 + gap, base), (x1 - gap, v)],
                    c.filled(),
                )))?;
                let text = fmt_value(v);
                let (tw, _) = plot.estimate_text_size(&text, &value_style)?;
                if f64::from(tw) <= bar_px - 2.0 {
                    // Above a positive bar, below a negative one.
                    let (px, py) = chart.backend_coord(&((x0 + x1) / 2.0, v));
                    let (v_pos, dy) = if v >= 0.0 {
                        (VPos::Bottom, -2)
                    } else {
                        (VPos::Top, 2)
                    };
                    let style = value_style.pos(Pos::new(HPos::Center, v_pos));
                    plot.draw(&Text::new(text, (px - ox, py - oy + dy), style))?;
                }
            }
        }
        let entries = legend_entries(&names);
        draw_legend(&legend, &entries, Swatch::Box, MARGIN as i32)
    })
}

// ---------------------------------------------------------------------------------------------
// Pie
// ---------------------------------------------------------------------------------------------

/// Pie chart of shares (e.g. interaction-mode shares). Values must be >= 0 with a positive sum;
/// they need not add up to 1. Wedges start at 12 o'clock and go clockwise in input order;
/// percentages are printed inside wedges of at least 4 % and always in the legend.
pub fn pie(path: impl AsRef<Path>, title: &str, slices: &[(String, f64)]) -> Result<PathBuf> {
    const FIG: &str = "pie";
    let bad = |reason: String| invalid(FIG, reason);
    if slices.is_empty() {
        return Err(bad("no slices given".into()));
    }
    for (name, v) in slices {
        if !v.is_finite() || *v < 0.0 {
            return Err(bad(format!(
                "slice '{name}' must be a finite value >= 0, got {v}"
            )));
        }
    }
    let total: f64 = slices.iter().map(|s| s.1).sum();
    if total <= 0.0 {
        return Err(bad("all slices are 0; nothing to draw".into()));
    }
    render(path.as_ref(), FIG, DEFAULT_SIZE, |root| {
        let body = titled(root, title)?;
        let labels: Vec<String> = slices
            .iter()
            .map(|(name, v)| format!("{name}  {:.1}%", 100.0 * v / total))
            .collect();
        let (plot, legend) = split_legend(&body, &labels)?;
        let (w, h) = plot.dim_in_pixel();
        let center = (w as i32 / 2, h as i32 / 2);
        let radius = (f64::from(w.min(h)) / 2.0 - 2.0 * f64::from(MARGIN)).max(10.0);
        let pct_style =
            TextStyle::from((FONT, 15.0).into_font()).pos(Pos::new(HPos::Center, VPos::Center));
        let mut start = 0.0f64; // fraction of the full turn, 0 = 12 o'clock
        let mut pct_labels = Vec::new();
        for (i, (_, v)) in slices.iter().enumerate() {
            let frac = v / total;
            if frac <= 0.0 {
                continue;
            }
            let end = start + frac;
            let steps = ((frac * 720.0).ceil() as usize).max(2);
            let mut pts = Vec::with_capacity(steps + 2);
            if frac < 1.0 {
                pts.push(center);
            }
            for s in 0..=steps {
                let t = start + frac * s as f64 / steps as f64;
                pts.push(polar(center, radius, t));
            }
            let c = palette(i);
            plot.draw(&Polygon::new(pts, c.filled()))?;
            if frac < 1.0 {
                // White separators make neighbouring wedges of similar colour distinguishable.
                plot.draw(&PathElement::new(
                    vec![center, polar(center, radius, start)],
                    WHITE.stroke_width(2),
                ))?;
            }
            // Percentage inside the wedge, where the chord at 0.64 r is wide enough for it.
            let text = format!("{:.1}%", 100.0 * frac);
            let (tw, _) = plot.estimate_text_size(&text, &pct_style)?;
            let r = if frac >= 0.999 { 0.0 } else { radius * 0.64 };
            let chord = 2.0 * r * (std::f64::consts::PI * frac.min(0.5)).sin();
            if frac >= 0.999 || chord >= f64::from(tw) + 8.0 {
                let text_color = if luminance(c) > 0.55 { BLACK } else { WHITE };
                pct_labels.push((text, polar(center, r, start + frac / 2.0), text_color));
            }
            start = end;
        }
        if slices.iter().filter(|s| s.1 > 0.0).count() > 1 {
            plot.draw(&PathElement::new(
                vec![center, polar(center, radius, 0.0)],
                WHITE.stroke_width(2),
            ))?;
        }
        for (text, pos, color) in pct_labels {
            plot.draw(&Text::new(text, pos, pct_style.color(&color)))?;
        }
        let entries = legend_entries(&labels);
        let rows = i32::try_from(entries.len()).unwrap_or(i32::MAX);
        let top = (h as i32 - rows.saturating_mul(LEGEND_ROW)).max(2 * MARGIN as i32) / 2;
        draw_legend(&legend, &entries, Swatch::Box, top)
    })
}

/// Point on the circle at `turn` (fraction of a full clockwise turn from 12 o'clock).
fn polar(center: (i32, i32), r: f64, turn: f64) -> (i32, i32) {
    let a = turn * std::f64::consts::TAU;
    (
        center.0 + (r * a.sin()).round() as i32,
        center.1 - (r * a.cos()).round() as i32,
    )
}

fn luminance(c: RGBColor) -> f64 {
    (0.299 * f64::from(c.0) + 0.587 * f64::from(c.1) + 0.114 * f64::from(c.2)) / 255.0
}

// ---------------------------------------------------------------------------------------------
// Scatter heatmap
// ---------------------------------------------------------------------------------------------

/// Scatter plot of 2D points `(x, y, score)` coloured by score (viridis) with a colour bar,
/// e.g. the point score Q_p over a projected point cloud. The colour scale is 0..1, widened to
/// the data if scores fall outside it. Higher scores are drawn on top.
pub fn scatter_heatmap(
    path: impl AsRef<Path>,
    title: &str,
    points: &[(f64, f64, f64)],
) -> Result<PathBuf> {
    scatter_heatmap_with(path, title, points, &HeatmapOptions::default())
}

/// [`scatter_heatmap`] with axis labels, colour-bar caption, aspect, point size and figure size.
pub fn scatter_heatmap_with(
    path: impl AsRef<Path>,
    title: &str,
    points: &[(f64, f64, f64)],
    opts: &HeatmapOptions,
) -> Result<PathBuf> {
    const FIG: &str = "scatter_heatmap";
    let bad = |reason: String| invalid(FIG, reason);
    if points.is_empty() {
        return Err(bad("no points given".into()));
    }
    let (mut x_lo, mut x_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut y_lo, mut y_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut s_lo, mut s_hi) = (0.0f64, 1.0f64);
    for (i, &(x, y, s)) in points.iter().enumerate() {
        if !x.is_finite() || !y.is_finite() || !s.is_finite() {
            return Err(bad(format!(
                "point {i} is not finite (x={x}, y={y}, score={s})"
            )));
        }
        x_lo = x_lo.min(x);
        x_hi = x_hi.max(x);
        y_lo = y_lo.min(y);
        y_hi = y_hi.max(y);
        s_lo = s_lo.min(s);
        s_hi = s_hi.max(s);
    }
    check_extent(FIG, "x", x_lo, x_hi)?;
    check_extent(FIG, "y", y_lo, y_hi)?;
    check_extent(FIG, "score", s_lo, s_hi)?;
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| points[a].2.total_cmp(&points[b].2));
    let radius = opts.point_radius.unwrap_or(match points.len() {
        0..=500 => 4,
        501..=5000 => 3,
        5001..=50000 => 2,
        _ => 1,
    });
    const X_AREA: u32 = 48;
    const Y_AREA: u32 = 70;
    const BAR_W: u32 = 110;
    render(path.as_ref(), FIG, opts.size, |root| {
        let body = titled(root, title)?;
        let (bw, bh) = body.dim_in_pixel();
        let (plot, bar) = body.split_horizontally(bw.saturating_sub(BAR_W));
        // Pad the data range by one point radius worth of margin, then equalise the aspect.
        let plot_w = f64::from(bw.saturating_sub(BAR_W + Y_AREA + 2 * MARGIN).max(1));
        let plot_h = f64::from(bh.saturating_sub(X_AREA + 2 * MARGIN).max(1));
        let (mut xr, mut yr) = (padded(x_lo, x_hi, 0.04), padded(y_lo, y_hi, 0.04));
        if opts.equal_aspect {
            let (xs, ys) = ((xr.end - xr.start) / plot_w, (yr.end - yr.start) / plot_h);
            if xs > ys {
                let half = xs * plot_h / 2.0;
                let mid = (yr.start + yr.end) / 2.0;
                yr = (mid - half)..(mid + half);
            } else {
                let half = ys * plot_w / 2.0;
                let mid = (xr.start + xr.end) / 2.0;
                xr = (mid - half)..(mid + half);
            }
        }
        let mut chart = ChartBuilder::on(&plot)
            .margin(MARGIN)
            .x_label_area_size(X_AREA)
            .y_label_area_size(Y_AREA)
            .build_cartesian_2d(xr.clone(), yr.clone())?;
        let (nx, ny) = label_counts(&plot, Y_AREA, X_AREA);
        chart
            .configure_mesh()
            .x_labels(nx)
            .y_labels(ny)
            .x_label_formatter(&linear_formatter(&xr, nx))
            .y_label_formatter(&linear_formatter(&yr, ny))
            .x_desc(opts.x_label.as_str())
            .y_desc(opts.y_label.as_str())
            .label_style((FONT, TICK_PX))
            .axis_desc_style((FONT, DESC_PX))
            .light_line_style(RGBColor(240, 240, 240))
            .bold_line_style(RGBColor(220, 220, 220))
            .draw()?;
        chart.draw_series(order.iter().map(|&i| {
            let (x, y, s) = points[i];
            let c = ViridisRGB::get_color_normalized(s, s_lo, s_hi);
            Circle::new((x, y), radius, c.filled())
        }))?;

        // Colour bar, aligned with the plotting area of the main chart.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(MARGIN)
            .margin_bottom(MARGIN + X_AREA)
            .margin_left(8)
            .margin_right(4)
            .set_label_area_size(LabelAreaPosition::Right, 80)
            .build_cartesian_2d(0.0..1.0, s_lo..s_hi)?;
        let steps = 128;
        let ds = (s_hi - s_lo) / f64::from(steps);
        cb.draw_series((0..steps).map(|k| {
            let a = s_lo + ds * f64::from(k);
            let c = ViridisRGB::get_color_normalized(a + ds / 2.0, s_lo, s_hi);
            Rectangle::new([(0.0, a), (1.0, a + ds)], c.filled())
        }))?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .set_tick_mark_size(LabelAreaPosition::Right, 5)
            .y_desc(opts.score_label.as_str())
            .label_style((FONT, TICK_PX))
            .axis_desc_style((FONT, DESC_PX))
            .y_labels(6)
            .y_label_formatter(&linear_formatter(&(s_lo..s_hi), 6))
            .draw()?;
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// Shared helpers
// ---------------------------------------------------------------------------------------------

fn invalid(figure: &'static str, reason: String) -> PlotError {
    PlotError::InvalidInput { figure, reason }
}

/// Rejects values so large that padding the axis range would overflow to infinity.
fn check_extent(figure: &'static str, axis: &str, lo: f64, hi: f64) -> Result<()> {
    let limit = f64::MAX / 8.0;
    if lo.abs() <= limit && hi.abs() <= limit {
        Ok(())
    } else {
        Err(invalid(
            figure,
            format!("{axis} values {lo:e}..{hi:e} are too large to draw"),
        ))
    }
}

/// Registers the embedded font once per process under plotters' standard family names.
///
/// [`canvas::Canvas`] renders and measures all text itself; the registration only gives plotters'
/// own font layer (used by a few elements, e.g. `MultiLineText`) real metrics instead of an error.
fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        ["sans-serif", "serif", "monospace"].iter().all(|name| {
            plotters::style::register_font(name, FontStyle::Normal, DEJAVU_SANS).is_ok()
        })
    });
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

/// Draws on a white canvas of `size` and writes it to `path` as PNG.
fn render<F>(path: &Path, figure: &'static str, size: (u32, u32), draw: F) -> Result<PathBuf>
where
    F: for<'b> FnOnce(&Area<'b>) -> DrawResult,
{
    let (w, h) = size;
    if !(MIN_SIDE..=MAX_SIDE).contains(&w) || !(MIN_SIDE..=MAX_SIDE).contains(&h) {
        return Err(invalid(
            figure,
            format!("figure size {w}x{h} is outside {MIN_SIDE}..={MAX_SIDE} pixels per side"),
        ));
    }
    ensure_font()?;
    let draw_err = |e: Box<dyn StdError + Send + Sync>| PlotError::Draw {
        figure,
        message: e.to_string(),
    };
    let mut buf = vec![0u8; w as usize * h as usize * 3];
    {
        let root = canvas::Canvas::new(&mut buf, size)?.into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(e.into()))?;
        draw(&root).map_err(draw_err)?;
        root.present().map_err(|e| draw_err(e.into()))?;
    }
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&buf, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|source| PlotError::Encode { figure, source })?;
    let io_err = |source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(io_err)?;
    }
    std::fs::write(path, png).map_err(io_err)?;
    Ok(path.to_path_buf())
}

/// Draws the title (if any) centred at the top and returns the area below it.
fn titled<'a>(root: &Area<'a>, title: &str) -> DrawResult<Area<'a>> {
    if title.is_empty() {
        return Ok(root.clone());
    }
    let style = TextStyle::from((FONT, TITLE_PX).into_font());
    let w = f64::from(root.dim_in_pixel().0);
    let text = fit_text(root, title, &style, w - 2.0 * f64::from(MARGIN))?;
    Ok(root.titled(&text, style)?)
}

/// Splits `area` into a plot area and a legend column wide enough for `labels`
/// (at most a third of the width; longer labels are shortened).
fn split_legend<'a>(area: &Area<'a>, labels: &[String]) -> DrawResult<(Area<'a>, Area<'a>)> {
    let style = legend_style();
    let mut widest = 0u32;
    for l in labels {
        widest = widest.max(area.estimate_text_size(l, &style)?.0);
    }
    let w = area.dim_in_pixel().0;
    let legend_w = (widest + 56).max(100).min(w / 3);
    Ok(area.split_horizontally(w - legend_w))
}

fn legend_style() -> TextStyle<'static> {
    TextStyle::from((FONT, LEGEND_PX).into_font()).pos(Pos::new(HPos::Left, VPos::Center))
}

fn legend_entries(labels: &[String]) -> Vec<(String, RGBColor)> {
    labels
        .iter()
        .enumerate()
        .map(|(i, l)| (l.clone(), palette(i)))
        .collect()
}

#[derive(Clone, Copy)]
enum Swatch {
    Line,
    Box,
}

/// Draws legend rows from pixel row `top` of `area`; rows that do not fit become "+N more".
fn draw_legend(
    area: &Area<'_>,
    entries: &[(String, RGBColor)],
    swatch: Swatch,
    top: i32,
) -> DrawResult {
    let style = legend_style();
    let (w, h) = area.dim_in_pixel();
    let text_x = 38;
    let max_text = f64::from(w) - f64::from(text_x) - 6.0;
    let fit_rows = usize::try_from(((h as i32 - top) / LEGEND_ROW).max(1)).unwrap_or(1);
    let shown = if entries.len() > fit_rows {
        fit_rows - 1
    } else {
        entries.len()
    };
    let mut y = top + LEGEND_ROW / 2;
    for (label, color) in &entries[..shown] {
        match swatch {
            Swatch::Line => {
                area.draw(&PathElement::new(
                    vec![(6, y), (30, y)],
                    color.stroke_width(3),
                ))?;
            }
            Swatch::Box => {
                area.draw(&Rectangle::new([(8, y - 7), (28, y + 7)], color.filled()))?;
            }
        }
        let text = fit_text(area, label, &style, max_text)?;
        area.draw(&Text::new(text, (text_x, y), style.clone()))?;
        y += LEGEND_ROW;
    }
    if shown < entries.len() {
        let more = format!("+{} more", entries.len() - shown);
        area.draw(&Text::new(
            more,
            (text_x, y),
            style.color(&RGBColor(100, 100, 100)),
        ))?;
    }
    Ok(())
}

/// Shortens `text` with an ellipsis until it is at most `max_px` wide.
fn fit_text(area: &Area<'_>, text: &str, style: &TextStyle<'_>, max_px: f64) -> DrawResult<String> {
    if f64::from(area.estimate_text_size(text, style)?.0) <= max_px {
        return Ok(text.to_string());
    }
    let mut chars: Vec<char> = text.chars().collect();
    while !chars.is_empty() {
        chars.pop();
        let candidate: String = chars.iter().collect::<String>() + "…";
        if f64::from(area.estimate_text_size(&candidate, style)?.0) <= max_px {
            return Ok(candidate);
        }
    }
    Ok(String::new())
}

/// How many x and y tick labels fit a chart on `area` with the given label-area sizes.
fn label_counts(area: &Area<'_>, y_area: u32, x_area: u32) -> (usize, usize) {
    let (w, h) = area.dim_in_pixel();
    let pw = w.saturating_sub(y_area + 2 * MARGIN);
    let ph = h.saturating_sub(x_area + 2 * MARGIN);
    (
        (pw / 85).clamp(2, 8) as usize,
        (ph / 40).clamp(2, 8) as usize,
    )
}

/// Range `lo..hi` padded by `frac` of its span on both sides; a degenerate range is widened.
fn padded(lo: f64, hi: f64, frac: f64) -> Range<f64> {
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(1.0) {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        return (lo - d)..(hi + d);
    }
    (lo - frac * span)..(hi + frac * span)
}

/// Tick labels for a linear axis over `range` with plotters' `n` bold key points: the fewest
/// decimals that show every tick exactly ("2000", not "2000.0"; "0.15"), scientific notation
/// for very large or small magnitudes, and never "-0".
fn linear_formatter(range: &Range<f64>, n: usize) -> impl Fn(&f64) -> String + use<> {
    let ticks = RangedCoordf64::from(range.clone()).key_points(n);
    let span = (range.end - range.start).abs().max(f64::MIN_POSITIVE);
    let max_abs = ticks.iter().fold(0.0f64, |m, t| m.max(t.abs()));
    let sci = max_abs >= 1e6 || (max_abs > 0.0 && max_abs < 1e-3);
    let decimals = ticks
        .iter()
        .map(|&t| {
            (0..=8usize)
                .find(|&d| {
                    format!("{t:.d$}")
                        .parse::<f64>()
                        .is_ok_and(|r| (r - t).abs() <= span * 1e-6)
                })
                .unwrap_or(8)
        })
        .max()
        .unwrap_or(0);
    move |v: &f64| {
        if sci {
            sci_format(*v)
        } else {
            let s = format!("{v:.decimals$}");
            if s.parse::<f64>().is_ok_and(|r| r == 0.0) {
                s.trim_start_matches('-').to_string()
            } else {
                s
            }
        }
    }
}

/// `1.5e6`, `2e-4`: scientific notation with a trimmed mantissa.
fn sci_format(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let s = format!("{v:.2e}");
    match s.split_once('e') {
        Some((m, e)) if m.contains('.') => {
            let m = m.trim_end_matches('0').trim_end_matches('.');
            format!("{m}e{e}")
        }
        _ => s,
    }
}

/// Tick positions for a log axis over `lo..hi` (0 < lo < hi) and the subset that gets labels:
/// 1..9 x 10^k ticks up to ~4 decades, labelled at 1, 2, 5 (short ranges: all) or at powers of
/// ten; wider ranges tick and label powers of ten only (every n-th for very wide ranges).
fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let decades = (hi / lo).log10();
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let in_range = |v: &f64| *v >= lo && *v <= hi;
    let ticks: Vec<f64> = if decades <= 4.5 {
        (k0..=k1)
            .flat_map(|k| (1..=9).map(move |m| f64::from(m) * 10f64.powi(k)))
            .filter(in_range)
            .collect()
    } else {
        let every = ((decades / 8.0).ceil() as i32).max(1);
        (k0..=k1)
            .filter(|k| k.rem_euclid(every) == 0)
            .map(|k| 10f64.powi(k))
            .filter(in_range)
            .collect()
    };
    let keep: &[i32] = if decades <= 4.5 && decades > 2.5 {
        &[1]
    } else if decades <= 2.5 {
        &[1, 2, 5]
    } else {
        &[1, 2, 3, 4, 5, 6, 7, 8, 9]
    };
    let mantissa = |v: f64| (v / 10f64.powi(v.log10().floor() as i32)).round() as i32;
    let mut labelled: Vec<f64> = ticks
        .iter()
        .copied()
        .filter(|&v| keep.contains(&mantissa(v)))
        .collect();
    if labelled.len() < 2 {
        labelled = ticks.clone();
    }
    (ticks, labelled)
}

/// Tick label for a log axis: plain decimals in 1e-3..1e4, otherwise scientific.
fn fmt_tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-3..1e4).contains(&a) {
        sci_format(v)
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// Value printed above a bar.
fn fmt_value(v: f64) -> String {
    if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// Tableau 10, cycled.
fn palette(i: usize) -> RGBColor {
    const P: [RGBColor; 10] = [
        RGBColor(78, 121, 167),
        RGBColor(242, 142, 43),
        RGBColor(225, 87, 89),
        RGBColor(118, 183, 178),
        RGBColor(89, 161, 79),
        RGBColor(237, 201, 72),
        RGBColor(176, 122, 161),
        RGBColor(255, 157, 167),
        RGBColor(156, 117, 95),
        RGBColor(186, 176, 172),
    ];
    P[i % P.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_format() {
        assert_eq!(fmt_tick(0.5), "0.5");
        assert_eq!(fmt_tick(1.0), "1");
        assert_eq!(fmt_tick(0.0001), "1e-4");
        assert_eq!(fmt_tick(20000.0), "2e4");
    }

    #[test]
    fn degenerate_range_is_widened() {
        let r = padded(2.0, 2.0, 0.05);
        assert!(r.start < 2.0 && r.end > 2.0);
        let r = padded(0.0, 0.0, 0.05);
        assert!(r.start < 0.0 && r.end > 0.0);
    }
}
