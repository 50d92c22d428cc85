//! The palette, the colour map and the tick labels of every figure.

use plotters::prelude::*;

/// The line colours of every plot (the first eight of the usual category palette), in the order
/// the curves are drawn.
pub const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// The colour of `t` in 0..1 on the viridis map (clamped).
pub fn viridis(t: f64) -> RGBColor {
    let c = ViridisRGB::get_color(t.clamp(0.0, 1.0));
    RGBColor(c.0, c.1, c.2)
}

/// A tick label: plain for moderate magnitudes (three decimals, trailing zeros dropped),
/// scientific otherwise (SI values are tiny).
pub fn tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-2..1e4).contains(&a) {
        format!("{v:.2e}")
    } else {
        plain(v)
    }
}

/// The tick label of plot coordinate `v` on an axis drawn as `log10` of its value when `log`:
/// the value itself, with one decimal in scientific form on a log axis.
pub fn axis_tick(v: f64, log: bool) -> String {
    if !log {
        return tick(v);
    }
    let v = 10f64.powf(v);
    if (1e-2..1e4).contains(&v.abs()) {
        plain(v)
    } else {
        format!("{v:.1e}")
    }
}

fn plain(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The finite range of `v` grown by 5 % each side ((0, 1) when empty).
pub fn padded_range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
    if lo > hi {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-12 + hi.abs() * 1e-6);
    (lo - pad, hi + pad)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_plain_or_scientific() {
        assert_eq!(tick(0.0), "0");
        assert_eq!(tick(0.5), "0.5");
        assert_eq!(tick(12.0), "12");
        assert_eq!(tick(3.6e-8), "3.60e-8");
        assert_eq!(axis_tick(2.0, true), "100");
        assert_eq!(axis_tick(-5.0, true), "1.0e-5");
        assert_eq!(axis_tick(0.25, false), "0.25");
    }
}
