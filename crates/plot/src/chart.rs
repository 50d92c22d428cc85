//! Curves of the limiting models (energy, barrier, v_min, trajectories) and their pass/stuck
//! boundaries.
//!
//! Logarithmic axes are drawn as `log10(y)` on a linear axis with tick labels `10^v`, which gives
//! labelled ticks however few decades the data span.

use std::io;
use std::path::Path;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::style::{tick, COLORS};
use crate::{e, write_png};

/// One named curve.
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

/// Points in plot coordinates (`log10 y` for a log axis), dropping what cannot be drawn.
fn to_plot(points: &[(f64, f64)], log_y: bool) -> Vec<(f64, f64)> {
    points
        .iter()
        .filter(|&&(x, y)| x.is_finite() && y.is_finite() && (!log_y || y > 0.0))
        .map(|&(x, y)| (x, if log_y { y.log10() } else { y }))
        .collect()
}

fn bounds(series: &[Vec<(f64, f64)>], log_y: bool) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in series {
        for &(x, y) in s {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if !x0.is_finite() {
        return (0.0, 1.0, 0.0, 1.0);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if log_y {
        let pad = 0.05 * (y1 - y0).max(0.2);
        (x0, x1, y0 - pad, y1 + pad)
    } else {
        let pad = 0.05 * (y1 - y0).max(y1.abs().max(1e-300) * 1e-3);
        (x0, x1, y0.min(0.0) - pad, y1 + pad)
    }
}

/// Line plot of several series, optional logarithmic y axis. Written atomically.
pub fn line_plot(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    log_y: bool,
) -> io::Result<()> {
    line_plot_within(path, title, xlabel, ylabel, series, log_y, None)
}

/// Line plot restricted to a window `(x0, x1, y0, y1)` (data units, linear y); each curve is
/// drawn up to where it leaves the window. Written atomically.
pub fn line_plot_within(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    log_y: bool,
    window: Option<(f64, f64, f64, f64)>,
) -> io::Result<()> {
    write_png(path, |tmp| {
        draw_line_plot(tmp, title, xlabel, ylabel, series, log_y, window)
    })
}

/// The figure's white ground, title, frame and labelled axes; the y tick labels are `10^v` when
/// `log_y` (the plot coordinate is `log10 y`).
fn axes<'a, 'b>(
    root: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    (title, xlabel, ylabel): (&str, &str, &str),
    (x0, x1, y0, y1): (f64, f64, f64, f64),
    log_y: bool,
) -> Result<Chart<'a, 'b>, String> {
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    let yfmt = |v: &f64| {
        if log_y {
            tick(10f64.powf(*v))
        } else {
            tick(*v)
        }
    };
    chart
        .configure_mesh()
        .x_desc(xlabel)
        .y_desc(ylabel)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&yfmt)
        .draw()
        .map_err(e)?;
    Ok(chart)
}

type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

fn draw_line_plot(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    log_y: bool,
    window: Option<(f64, f64, f64, f64)>,
) -> Result<(), String> {
    let curves: Vec<Vec<(f64, f64)>> = series
        .iter()
        .map(|s| match window {
            Some((x0, x1, y0, y1)) => s
                .points
                .iter()
                .copied()
                .filter(|&(x, _)| x >= x0 && x <= x1)
                .take_while(|&(_, y)| y >= y0 && y <= y1)
                .collect(),
            None => to_plot(&s.points, log_y),
        })
        .collect();
    let (x0, x1, y0, y1) = window.unwrap_or_else(|| bounds(&curves, log_y));
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    let labels = (title, xlabel, ylabel);
    let mut chart = axes(&root, labels, (x0, x1, y0, y1), log_y && window.is_none())?;
    for (i, (s, pts)) in series.iter().zip(curves).enumerate() {
        let c = COLORS[i % COLORS.len()];
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(2)))
            .map_err(e)?
            .label(s.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    if series.len() > 1 {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

/// Pass/stuck diagram: the boundary curve with the stuck side shaded. Written atomically.
pub fn boundary_plot(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    boundary: &[(f64, f64)],
    stuck_above: bool,
    log_y: bool,
) -> io::Result<()> {
    write_png(path, |tmp| {
        draw_boundary_plot(tmp, title, xlabel, ylabel, boundary, stuck_above, log_y)
    })
}

fn draw_boundary_plot(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    boundary: &[(f64, f64)],
    stuck_above: bool,
    log_y: bool,
) -> Result<(), String> {
    let pts = to_plot(boundary, log_y);
    let (x0, x1, y0, y1) = bounds(std::slice::from_ref(&pts), log_y);
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    let labels = (title, xlabel, ylabel);
    let mut chart = axes(&root, labels, (x0, x1, y0, y1), log_y)?;
    // Shade the stuck side with a polygon between the boundary and the plot edge.
    let edge = if stuck_above { y1 } else { y0 };
    if let (Some(&(xa, _)), Some(&(xb, _))) = (pts.first(), pts.last()) {
        let mut poly = pts.clone();
        poly.push((xb, edge));
        poly.push((xa, edge));
        chart
            .draw_series(std::iter::once(Polygon::new(
                poly,
                RGBColor(214, 39, 40).mix(0.25).filled(),
            )))
            .map_err(e)?;
    }
    chart
        .draw_series(LineSeries::new(pts.clone(), BLACK.stroke_width(2)))
        .map_err(e)?
        .label("boundary (root search)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    chart
        .draw_series(pts.iter().map(|&p| Circle::new(p, 3, BLACK.filled())))
        .map_err(e)?;
    let (ys, yp) = if stuck_above { (0.8, 0.2) } else { (0.2, 0.8) };
    let at = |f: f64| y0 + (y1 - y0) * f;
    let font = ("sans-serif", 22).into_font();
    chart
        .draw_series(std::iter::once(Text::new(
            "stuck",
            (x0 + 0.15 * (x1 - x0), at(ys)),
            font.clone(),
        )))
        .map_err(e)?;
    chart
        .draw_series(std::iter::once(Text::new(
            "pass",
            (x0 + 0.75 * (x1 - x0), at(yp)),
            font,
        )))
        .map_err(e)?;
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}
