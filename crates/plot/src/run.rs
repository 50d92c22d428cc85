//! A coupled run's figures: `trajectory.png` (the centre of mass's x(t) and v_x(t), the neck's
//! entry and exit marked) and `shape.png` (the membrane's outline at recorded instants in a side
//! view of the channel).

use std::io;
use std::path::Path;

use plotters::prelude::*;

use crate::style::padded_range;
use crate::{e, write_png};

/// One sample of a trajectory: step, centre-of-mass x, centre-of-mass v_x.
#[derive(Clone, Copy, Debug)]
pub struct TrackPoint {
    pub step: f64,
    pub x: f64,
    pub v: f64,
}

/// x(t) and v(t) of the centre of mass, with the neck entry and exit (`neck`: x of each) marked.
/// Written atomically.
pub fn trajectory(path: &Path, track: &[TrackPoint], neck: Option<(f64, f64)>) -> io::Result<()> {
    write_png(path, |tmp| draw_trajectory(tmp, track, neck))
}

fn draw_trajectory(
    path: &Path,
    track: &[TrackPoint],
    neck: Option<(f64, f64)>,
) -> Result<(), String> {
    let root = BitMapBackend::new(path, (900, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let (top, bottom) = root.split_vertically(350);
    let tmax = track.last().map(|s| s.step).unwrap_or(1.0).max(1.0);
    let (x0, x1) = padded_range(
        track
            .iter()
            .map(|s| s.x)
            .chain(neck.iter().flat_map(|&(a, b)| [a, b])),
    );
    let mut c = ChartBuilder::on(&top)
        .caption("centre of mass", ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..tmax, x0..x1)
        .map_err(e)?;
    c.configure_mesh()
        .x_desc("step")
        .y_desc("x")
        .draw()
        .map_err(e)?;
    c.draw_series(LineSeries::new(track.iter().map(|s| (s.step, s.x)), &BLUE))
        .map_err(e)?;
    if let Some((x_in, x_out)) = neck {
        let exit_colour = RGBColor(0, 140, 0);
        for (x, label, colour) in [(x_in, "neck entry", RED), (x_out, "neck exit", exit_colour)] {
            c.draw_series(LineSeries::new([(0.0, x), (tmax, x)], colour.mix(0.7)))
                .map_err(e)?
                .label(label)
                .legend(move |(a, b)| PathElement::new([(a, b), (a + 20, b)], colour));
        }
        c.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(e)?;
    }
    let (v0, v1) = padded_range(track.iter().map(|s| s.v));
    let mut c = ChartBuilder::on(&bottom)
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..tmax, v0.min(0.0)..v1)
        .map_err(e)?;
    c.configure_mesh()
        .x_desc("step")
        .y_desc("v_x")
        .draw()
        .map_err(e)?;
    c.draw_series(LineSeries::new(track.iter().map(|s| (s.step, s.v)), &BLUE))
        .map_err(e)?;
    root.present().map_err(e)
}

/// One membrane outline of a side view: its legend label and its segments, as (x, z) pairs.
pub struct Outline {
    pub label: String,
    pub segments: Vec<[(f64, f64); 2]>,
}

/// A side view of the channel (the x-z plane through its axis): the plotted ranges, the solid
/// regions as rectangles (opposite corners), and the membrane outlines in the order recorded.
pub struct SideView {
    pub x: (f64, f64),
    pub z: (f64, f64),
    pub solid: Vec<[(f64, f64); 2]>,
    pub outlines: Vec<Outline>,
}

/// The side view, 1200 pixels wide and as tall as the ranges' aspect asks (200 to 900 pixels
/// for the plot). Written atomically.
pub fn side_view(path: &Path, view: &SideView) -> io::Result<()> {
    write_png(path, |tmp| draw_side_view(tmp, view))
}

fn draw_side_view(path: &Path, view: &SideView) -> Result<(), String> {
    let ((xa, xb), (za, zb)) = (view.x, view.z);
    let w = 1200u32;
    let h = ((w as f64) * (zb - za) / (xb - xa)).clamp(200.0, 900.0) as u32 + 60;
    let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let mut c = ChartBuilder::on(&root)
        .caption("side view through the axis (y = y_c)", ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(xa..xb, za..zb)
        .map_err(e)?;
    c.configure_mesh()
        .disable_mesh()
        .x_desc("x")
        .y_desc("z")
        .draw()
        .map_err(e)?;
    let grey = RGBColor(170, 170, 170).filled();
    for r in view.solid.chunks(2) {
        c.draw_series(r.iter().map(|&[a, b]| Rectangle::new([a, b], grey)))
            .map_err(e)?;
    }
    for (k, o) in view.outlines.iter().enumerate() {
        let color = Palette99::pick(k).stroke_width(2);
        c.draw_series(
            o.segments
                .iter()
                .map(|seg| PathElement::new(seg.to_vec(), color)),
        )
        .map_err(e)?
        .label(o.label.as_str())
        .legend(move |(a, b)| {
            PathElement::new([(a, b), (a + 20, b)], Palette99::pick(k).stroke_width(2))
        });
    }
    if !view.outlines.is_empty() {
        c.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)
}
