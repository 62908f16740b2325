//! Learning-curve plots (PNG, with plotters).

use crate::{Error, Result};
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

fn draw_bands<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    bands: &[Band],
) -> std::result::Result<(), String> {
    let e = |x: &dyn std::fmt::Debug| format!("{x:?}");
    let xs = bands.iter().flat_map(|b| b.points.iter().map(|p| p.0));
    let ys = bands
        .iter()
        .flat_map(|b| b.points.iter().flat_map(|p| [p.2, p.3]))
        .filter(|v| v.is_finite());
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let (y0, y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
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
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_label_formatter(&|x| {
            if x.abs() >= 1000.0 {
                format!("{:.0}k", x / 1000.0)
            } else {
                format!("{x:.0}")
            }
        })
        .draw()
        .map_err(|x| e(&x))?;
    for (i, b) in bands.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let mut poly: Vec<(f64, f64)> = b.points.iter().map(|p| (p.0, p.3)).collect();
        poly.extend(b.points.iter().rev().map(|p| (p.0, p.2)));
        chart
            .draw_series(std::iter::once(Polygon::new(
                poly,
                color.mix(0.18).filled(),
            )))
            .map_err(|x| e(&x))?;
        chart
            .draw_series(LineSeries::new(
                b.points.iter().map(|p| (p.0, p.1)),
                color.stroke_width(2),
            ))
            .map_err(|x| e(&x))?
            .label(b.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))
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

fn draw_bars<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    y_label: &str,
    bars: &[Bar],
) -> std::result::Result<(), String> {
    let e = |x: &dyn std::fmt::Debug| format!("{x:?}");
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
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let n = groups.len().max(1) as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..n, (lo - 0.05)..(hi + 0.05))
        .map_err(|x| e(&x))?;
    let g2 = groups.clone();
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
        .map_err(|x| e(&x))?;
    let width = 0.8 / labels.len().max(1) as f64;
    for (li, label) in labels.iter().enumerate() {
        let color = Palette99::pick(li).to_rgba();
        let mine: Vec<&Bar> = bars.iter().filter(|b| &b.label == label).collect();
        let rects = mine.iter().filter_map(|b| {
            let gi = groups.iter().position(|g| g == &b.group)? as f64;
            let x = gi + 0.1 + li as f64 * width;
            Some(Rectangle::new(
                [(x, 0.0), (x + width * 0.9, b.value)],
                color.filled(),
            ))
        });
        chart
            .draw_series(rects)
            .map_err(|x| e(&x))?
            .label(label.clone())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
        let whiskers = mine.iter().filter_map(|b| {
            let gi = groups.iter().position(|g| g == &b.group)? as f64;
            let x = gi + 0.1 + li as f64 * width + width * 0.45;
            Some(PathElement::new(
                vec![(x, b.lo), (x, b.hi)],
                BLACK.stroke_width(2),
            ))
        });
        chart.draw_series(whiskers).map_err(|x| e(&x))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))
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
