//! A sweep's figures: `phase.png` (each point's outcome as a marker coloured by its v_min, the
//! bisected boundary with each line's stuck-pass bracket, a model's boundary dashed, a v_min
//! colour bar) and `vmin.png` (v_min of the passing points along x, one curve per y value).
//!
//! Coordinates are plot coordinates: `log10` of the value on an axis drawn logarithmic.

use std::io;
use std::path::Path;

use plotters::prelude::*;

use crate::style::{axis_tick, viridis, COLORS};
use crate::{e, write_png};

/// A point's outcome, as its marker shows it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    /// A filled circle in the v_min colour.
    Pass,
    /// A cross in the v_min colour.
    Stuck,
    /// A red triangle.
    Unstable,
    /// An open black square.
    Undecided,
}

impl Marker {
    fn index(self) -> usize {
        match self {
            Marker::Pass => 0,
            Marker::Stuck => 1,
            Marker::Unstable => 2,
            Marker::Undecided => 3,
        }
    }
}

/// The plotted axes: names, whether each is logarithmic, and the frame in plot coordinates
/// (x0, x1, y0, y1). `y_name` is `None` for a sweep of one axis (every point at y = 0).
pub struct Axes {
    pub x_name: String,
    pub x_log: bool,
    pub y_name: Option<String>,
    pub y_log: bool,
    pub frame: (f64, f64, f64, f64),
}

/// One point of the map: where, its outcome and its v_min.
pub struct MapPoint {
    pub x: f64,
    pub y: f64,
    pub marker: Marker,
    /// The legend label of its outcome (the first point of each outcome labels it).
    pub outcome: &'static str,
    pub v_min: Option<f64>,
}

/// One bisected line of a boundary: its critical point and the last stuck and passing points
/// that bracket it.
pub struct Bracket {
    pub critical: (f64, f64),
    pub stuck: (f64, f64),
    pub pass: (f64, f64),
}

/// What `phase.png` shows.
pub struct PhaseMap<'a> {
    pub caption: &'a str,
    pub axes: Axes,
    pub points: Vec<MapPoint>,
    /// The finished lines of a bisected boundary, in order along the boundary (`None`: not a
    /// boundary sweep).
    pub boundary: Option<Vec<Bracket>>,
    /// A model's boundary and its legend label.
    pub model: Option<(&'a str, &'a [(f64, f64)])>,
}

/// Draws `phase.png`. Written atomically.
pub fn phase_map(path: &Path, map: &PhaseMap) -> io::Result<()> {
    write_png(path, |tmp| draw_phase_map(tmp, map))
}

fn draw_phase_map(path: &Path, map: &PhaseMap) -> Result<(), String> {
    let ax = &map.axes;
    let (x0, x1, y0, y1) = ax.frame;
    let root = BitMapBackend::new(path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let (main, bar) = root.split_horizontally(860);
    let vm: Vec<f64> = map
        .points
        .iter()
        .filter_map(|r| r.v_min)
        .filter(|v| v.is_finite())
        .collect();
    let (v0, v1) = vm
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let (v0, v1) = if vm.is_empty() {
        (0.0, 1.0)
    } else if v1 > v0 {
        (v0, v1)
    } else {
        (
            v0 - 0.5 * v0.abs().max(1e-12),
            v1 + 0.5 * v1.abs().max(1e-12),
        )
    };
    let (xl, yl) = (ax.x_log, ax.y_log);
    let ylabel = ax.y_name.clone().unwrap_or_default();
    let mut chart = ChartBuilder::on(&main)
        .caption(map.caption, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(ax.x_name.as_str())
        .y_desc(ylabel.as_str())
        .x_label_formatter(&|v| axis_tick(*v, xl))
        .y_label_formatter(&|v| {
            if ax.y_name.is_some() {
                axis_tick(*v, yl)
            } else {
                String::new()
            }
        })
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(e)?;
    let colour = |r: &MapPoint| match r.v_min {
        Some(v) if v.is_finite() => viridis((v - v0) / (v1 - v0)),
        _ => RGBColor(150, 150, 150),
    };
    let mut first = [true; 4];
    for r in &map.points {
        let (x, y) = (r.x, r.y);
        let c = colour(r);
        let k = r.marker.index();
        let label = first[k].then_some(r.outcome);
        first[k] = false;
        let s = match r.marker {
            Marker::Pass => chart
                .draw_series(std::iter::once(Circle::new((x, y), 7, c.filled())))
                .map_err(e)?,
            Marker::Stuck => chart
                .draw_series(std::iter::once(Cross::new((x, y), 7, c.stroke_width(3))))
                .map_err(e)?,
            Marker::Unstable => chart
                .draw_series(std::iter::once(TriangleMarker::new(
                    (x, y),
                    8,
                    RED.filled(),
                )))
                .map_err(e)?,
            Marker::Undecided => chart
                .draw_series(std::iter::once(
                    EmptyElement::at((x, y))
                        + Rectangle::new(
                            [(-6, -6), (6, 6)],
                            ShapeStyle::from(&BLACK).stroke_width(2),
                        ),
                ))
                .map_err(e)?,
        };
        if let Some(l) = label {
            let legend_c: RGBColor = match r.marker {
                Marker::Unstable => RED,
                Marker::Undecided => BLACK,
                _ => RGBColor(60, 60, 60),
            };
            s.label(l)
                .legend(move |(px, py)| -> DynElement<BitMapBackend, (i32, i32)> {
                    match k {
                        0 => Circle::new((px + 10, py), 5, legend_c.filled()).into_dyn(),
                        1 => Cross::new((px + 10, py), 5, legend_c.stroke_width(3)).into_dyn(),
                        2 => TriangleMarker::new((px + 10, py), 6, legend_c.filled()).into_dyn(),
                        _ => {
                            Rectangle::new([(px + 6, py - 4), (px + 14, py + 4)], legend_c.filled())
                                .into_dyn()
                        }
                    }
                });
        }
    }
    if let Some(lines) = &map.boundary {
        let curve: Vec<(f64, f64)> = lines.iter().map(|l| l.critical).collect();
        let blue = RGBColor(31, 119, 180);
        chart
            .draw_series(LineSeries::new(curve, blue.stroke_width(2)))
            .map_err(e)?
            .label("bisected boundary")
            .legend(move |(px, py)| {
                PathElement::new(vec![(px, py), (px + 20, py)], blue.stroke_width(2))
            });
        for l in lines {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![l.stuck, l.pass],
                    blue.stroke_width(4),
                )))
                .map_err(e)?;
        }
    }
    if let Some((label, ov)) = map.model {
        if !ov.is_empty() {
            let c = RGBColor(214, 39, 40);
            chart
                .draw_series(DashedLineSeries::new(
                    ov.iter().copied(),
                    8,
                    5,
                    c.stroke_width(2),
                ))
                .map_err(e)?
                .label(label)
                .legend(move |(px, py)| {
                    PathElement::new(vec![(px, py), (px + 20, py)], c.stroke_width(2))
                });
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(e)?;
    // Colour bar of v_min.
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(50)
        .margin_bottom(57)
        .margin_right(6)
        .margin_left(10)
        .right_y_label_area_size(70)
        .caption("v_min", ("sans-serif", 15))
        .build_cartesian_2d(0.0..1.0, v0..v1)
        .map_err(e)?;
    cb.configure_mesh()
        .disable_x_mesh()
        .disable_x_axis()
        .y_labels(6)
        .y_label_formatter(&|v| format!("{v:.1e}"))
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(e)?;
    let n = 100;
    cb.draw_series((0..n).map(|i| {
        let a = v0 + (v1 - v0) * i as f64 / n as f64;
        let b = v0 + (v1 - v0) * (i + 1) as f64 / n as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            viridis((i as f64 + 0.5) / n as f64).filled(),
        )
    }))
    .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

/// Draws `vmin.png`: each named curve of (x in plot coordinates, v_min), on the x range of
/// `axes.frame` (its y range is set by the curves). Written atomically.
pub fn vmin_chart(
    path: &Path,
    axes: &Axes,
    curves: &[(String, Vec<(f64, f64)>)],
) -> io::Result<()> {
    write_png(path, |tmp| draw_vmin_chart(tmp, axes, curves))
}

fn draw_vmin_chart(
    path: &Path,
    axes: &Axes,
    curves: &[(String, Vec<(f64, f64)>)],
) -> Result<(), String> {
    let xl = axes.x_log;
    let (x0, x1, _, _) = axes.frame;
    let all: Vec<f64> = curves
        .iter()
        .flat_map(|(_, s)| s.iter().map(|q| q.1))
        .collect();
    let (y0, y1) = all
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let (y0, y1) = if all.is_empty() {
        (0.0, 1.0)
    } else {
        let pad = 0.08 * (y1 - y0).max(y1.abs() * 0.05).max(1e-12);
        ((y0 - pad).min(0.0), y1 + pad)
    };
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "v_min of the passing runs (smallest centre-of-mass speed in the neck)",
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(85)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(axes.x_name.as_str())
        .y_desc("v_min (lattice units)")
        .x_label_formatter(&|v| axis_tick(*v, xl))
        .y_label_formatter(&|v| format!("{v:.2e}"))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .draw()
        .map_err(e)?;
    for (i, (name, pts)) in curves.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
            .map_err(e)?
            .label(name.as_str())
            .legend(move |(px, py)| {
                PathElement::new(vec![(px, py), (px + 20, py)], c.stroke_width(2))
            });
        chart
            .draw_series(pts.iter().map(|&q| Circle::new(q, 4, c.filled())))
            .map_err(e)?;
    }
    if !curves.is_empty() {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}
