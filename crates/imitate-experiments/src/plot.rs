//! Learning-curve plots (PNG, with plotters).

use crate::{Error, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::Path;

/// One curve: `(x, y)` points.
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points, in x order.
    pub points: Vec<(f64, f64)>,
}

/// Draws `series` as lines and `references` as horizontal lines (e.g. the expert, the random
/// policy, BC's score), and writes `path` (a PNG) and the same stem as SVG.
pub fn learning_curves(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    references: &[(String, f64)],
) -> Result<()> {
    let x_max = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .fold(1.0f64, f64::max);
    // Reference lines first, so that the curves are drawn over them.
    let mut bands: Vec<Band> = references
        .iter()
        .map(|(label, y)| Band {
            label: format!("{label} ({y:.1})"),
            points: vec![(0.0, *y, *y, *y), (x_max, *y, *y, *y)],
        })
        .collect();
    bands.extend(series.iter().map(|s| Band {
        label: s.label.clone(),
        points: s.points.iter().map(|&(x, y)| (x, y, y, y)).collect(),
    }));
    band_curves(&path.with_extension(""), title, x_label, y_label, &bands)
}

/// A curve with a confidence band: `(x, mean, lo, hi)` points.
pub struct Band {
    /// Legend label.
    pub label: String,
    /// Points, in x order.
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// The chart both plots draw on: `x` by `y` in data coordinates.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A drawing error as text (the backends' error types differ).
fn err(x: impl std::fmt::Debug) -> String {
    format!("{x:?}")
}

/// Fills `root` white and builds the chart: `title`, margins and label areas, `x` by `y`.
fn chart<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
) -> std::result::Result<Chart<'a, DB>, String> {
    root.fill(&WHITE).map_err(err)?;
    ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(60)
        .build_cartesian_2d(x, y)
        .map_err(err)
}

/// Draws the series' legend at `position`.
fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    position: SeriesLabelPosition,
) -> std::result::Result<(), String> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)
}

/// The smallest and the largest of `values` (infinities when there are none).
fn min_max(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    })
}

/// The axes of [`draw_bands`]: x from 0 (or below) over every point, y over every finite
/// interval end, padded by 5%; `0..1` where there is nothing to span.
fn band_axes(bands: &[Band]) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let xs = bands.iter().flat_map(|b| b.points.iter().map(|p| p.0));
    let ys = bands
        .iter()
        .flat_map(|b| b.points.iter().flat_map(|p| [p.2, p.3]))
        .filter(|v| v.is_finite());
    let ((x0, x1), (y0, y1)) = (min_max(xs), min_max(ys));
    let (x0, x1) = if x0.is_finite() {
        (x0.min(0.0), x1.max(x0 + 1.0))
    } else {
        (0.0, 1.0)
    };
    let (y0, y1) = if y0.is_finite() {
        (y0, y1.max(y0 + 1e-3))
    } else {
        (0.0, 1.0)
    };
    let pad = 0.05 * (y1 - y0);
    (x0..x1, (y0 - pad)..(y1 + pad))
}

/// An x tick: thousands as `12k`, smaller values whole.
fn thousands(x: &f64) -> String {
    if x.abs() >= 1000.0 {
        format!("{:.0}k", x / 1000.0)
    } else {
        format!("{x:.0}")
    }
}

/// Draws band `i`: its shaded interval, then its mean line with a legend entry.
fn draw_band<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    i: usize,
    b: &Band,
) -> std::result::Result<(), String> {
    let color = Palette99::pick(i).to_rgba();
    let mut poly: Vec<(f64, f64)> = b.points.iter().map(|p| (p.0, p.3)).collect();
    poly.extend(b.points.iter().rev().map(|p| (p.0, p.2)));
    chart
        .draw_series(std::iter::once(Polygon::new(
            poly,
            color.mix(0.18).filled(),
        )))
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(
            b.points.iter().map(|p| (p.0, p.1)),
            color.stroke_width(2),
        ))
        .map_err(err)?
        .label(b.label.clone())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    Ok(())
}

/// Draws `bands` (mean lines over shaded intervals) with their legend on `root`.
fn draw_bands<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    bands: &[Band],
) -> std::result::Result<(), String> {
    let (x, y) = band_axes(bands);
    let mut chart = chart(&root, title, x, y)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_label_formatter(&thousands)
        .draw()
        .map_err(err)?;
    for (i, b) in bands.iter().enumerate() {
        draw_band(&mut chart, i, b)?;
    }
    legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    root.present().map_err(err)
}

/// Draws curves with shaded confidence bands to `stem.png` and `stem.svg`.
pub fn band_curves(
    stem: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    bands: &[Band],
) -> Result<()> {
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    if let Some(parent) = stem.parent() {
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    }
    draw_bands(
        BitMapBackend::new(&png, (960, 600)).into_drawing_area(),
        title,
        x_label,
        y_label,
        bands,
    )
    .map_err(|m| Error::bad_file(&png, format!("cannot draw: {m}")))?;
    draw_bands(
        SVGBackend::new(&svg, (960, 600)).into_drawing_area(),
        title,
        x_label,
        y_label,
        bands,
    )
    .map_err(|m| Error::bad_file(&svg, format!("cannot draw: {m}")))
}

/// One bar of [`bars`]: a group (task), a label (method), a value with its interval.
pub struct Bar {
    /// Group on the x axis.
    pub group: String,
    /// Bar label within the group.
    pub label: String,
    /// Height.
    pub value: f64,
    /// Interval.
    pub lo: f64,
    /// Interval.
    pub hi: f64,
}

/// The groups and the labels of `bars`, each in order of first appearance.
fn groups_and_labels(bars: &[Bar]) -> (Vec<String>, Vec<String>) {
    let mut groups: Vec<String> = Vec::new();
    let mut labels: Vec<String> = Vec::new();
    for b in bars {
        if !groups.contains(&b.group) {
            groups.push(b.group.clone());
        }
        if !labels.contains(&b.label) {
            labels.push(b.label.clone());
        }
    }
    (groups, labels)
}

/// The y axis of [`draw_bars`]: over 0, 1 and every finite value and interval end, padded by
/// 0.05.
fn bar_axis(bars: &[Bar]) -> std::ops::Range<f64> {
    let lo = bars
        .iter()
        .map(|b| b.lo.min(b.value))
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::min);
    let hi = bars
        .iter()
        .map(|b| b.hi.max(b.value))
        .filter(|v| v.is_finite())
        .fold(1.0f64, f64::max);
    (lo - 0.05)..(hi + 0.05)
}

/// The mesh of [`draw_bars`]: no vertical lines, each group's name under its middle.
fn draw_group_mesh<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    groups: &[String],
    y_label: &str,
) -> std::result::Result<(), String> {
    let g2 = groups.to_vec();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(groups.len() * 2 + 1)
        .x_label_formatter(&move |x| {
            let i = x.floor() as usize;
            if (x - x.floor() - 0.5).abs() < 0.26 && i < g2.len() {
                g2[i].clone()
            } else {
                String::new()
            }
        })
        .y_desc(y_label)
        .draw()
        .map_err(err)
}

/// Draws the bars of label `li` (`width` wide, in their groups' slots) with a legend entry,
/// then their interval whiskers.
fn draw_label_bars<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    bars: &[Bar],
    groups: &[String],
    (li, label): (usize, &String),
    width: f64,
) -> std::result::Result<(), String> {
    let color = Palette99::pick(li).to_rgba();
    let mine: Vec<&Bar> = bars.iter().filter(|b| &b.label == label).collect();
    // Left edge of `b`'s bar, if its group is known.
    let left = |b: &Bar| -> Option<f64> {
        let gi = groups.iter().position(|g| g == &b.group)? as f64;
        Some(gi + 0.1 + li as f64 * width)
    };
    let rects = mine.iter().filter_map(|b| {
        let x = left(b)?;
        Some(Rectangle::new(
            [(x, 0.0), (x + width * 0.9, b.value)],
            color.filled(),
        ))
    });
    chart
        .draw_series(rects)
        .map_err(err)?
        .label(label.clone())
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
    let whiskers = mine.iter().filter_map(|b| {
        let x = left(b)? + width * 0.45;
        Some(PathElement::new(
            vec![(x, b.lo), (x, b.hi)],
            BLACK.stroke_width(2),
        ))
    });
    chart.draw_series(whiskers).map_err(err)?;
    Ok(())
}

/// Draws `bars` grouped on the x axis, with whiskers and a legend, on `root`.
fn draw_bars<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    y_label: &str,
    bars: &[Bar],
) -> std::result::Result<(), String> {
    let (groups, labels) = groups_and_labels(bars);
    let y = bar_axis(bars);
    let n = groups.len().max(1) as f64;
    let mut chart = chart(&root, title, 0.0..n, y)?;
    draw_group_mesh(&mut chart, &groups, y_label)?;
    let width = 0.8 / labels.len().max(1) as f64;
    for (li, label) in labels.iter().enumerate() {
        draw_label_bars(&mut chart, bars, &groups, (li, label), width)?;
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    root.present().map_err(err)
}

/// Draws grouped bars with interval whiskers to `stem.png` and `stem.svg`.
pub fn bars(stem: &Path, title: &str, y_label: &str, bars: &[Bar]) -> Result<()> {
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    if let Some(parent) = stem.parent() {
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    }
    draw_bars(
        BitMapBackend::new(&png, (960, 600)).into_drawing_area(),
        title,
        y_label,
        bars,
    )
    .map_err(|m| Error::bad_file(&png, format!("cannot draw: {m}")))?;
    draw_bars(
        SVGBackend::new(&svg, (960, 600)).into_drawing_area(),
        title,
        y_label,
        bars,
    )
    .map_err(|m| Error::bad_file(&svg, format!("cannot draw: {m}")))
}
