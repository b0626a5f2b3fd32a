//! A small SVG writer for Chapter 5's figures: MSE against the number of trajectories on
//! log–log axes, one line per series with its shaded 95% band, a legend and axis labels
//! (the style of Figs. 5.4–5.6).
//!
//! Written by hand rather than with a plotting crate: `plotters` and its font stack would
//! add a lot of build time for a few lines, rectangles and text.

use std::fmt::Write as _;

/// One series: a line through (m, MSE) with a band [lo, hi].
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// The legend's text.
    pub label: String,
    /// (x, y, lower, upper) per point, x increasing. Points with y ≤ 0 cannot be drawn on a
    /// log axis and are skipped; a lower bound ≤ 0 is drawn at the axis' bottom.
    pub points: Vec<(f64, f64, f64, f64)>,
    /// A dashed line (the OIS series, so the eye pairs each RIS line with its baseline).
    pub dashed: bool,
}

/// A figure: title, axis labels and its series.
#[derive(Debug, Clone, PartialEq)]
pub struct Plot {
    /// The title.
    pub title: String,
    /// The x axis' label.
    pub x_label: String,
    /// The y axis' label.
    pub y_label: String,
    /// The series, drawn in order.
    pub series: Vec<Series>,
    /// A linear y axis (values of any sign, e.g. returns), instead of a log one.
    pub linear_y: bool,
}

/// Colors of the series, in order (Tableau 10).
const PALETTE: [&str; 10] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf",
];

const WIDTH: f64 = 720.0;
const HEIGHT: f64 = 480.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 230.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 60.0;

/// The decades [10^lo, 10^hi] a log axis spans to hold every value in [min, max] (both > 0):
/// lo = ⌊log10 min⌋, hi = ⌈log10 max⌉, at least one decade apart.
///
/// # Example
/// ```
/// use ripe::experiments::svg::log_range;
/// assert_eq!(log_range(10.0, 2000.0), (1, 4));
/// assert_eq!(log_range(0.03, 0.05), (-2, -1));
/// assert_eq!(log_range(100.0, 100.0), (2, 3));
/// ```
pub fn log_range(min: f64, max: f64) -> (i32, i32) {
    let lo = min.log10().floor() as i32;
    let hi = (max.log10().ceil() as i32).max(lo + 1);
    (lo, hi)
}

/// The exponents of the labelled ticks on a log axis over decades lo..=hi: every power of
/// 10, or every k-th (k = ⌈decades / 8⌉) when the axis spans more than 8 decades.
///
/// # Example
/// ```
/// use ripe::experiments::svg::log_ticks;
/// assert_eq!(log_ticks(1, 4), vec![1, 2, 3, 4]);
/// assert_eq!(log_ticks(-30, 2), vec![-30, -26, -22, -18, -14, -10, -6, -2, 2]);
/// ```
pub fn log_ticks(lo: i32, hi: i32) -> Vec<i32> {
    let step = ((hi - lo) as f64 / 8.0).ceil().max(1.0) as i32;
    (lo..=hi).step_by(step as usize).collect()
}

/// Labelled ticks of an axis: (value, label).
pub type Ticks = Vec<(f64, String)>;

/// A linear axis holding [min, max]: its ends, padded to whole steps, and labelled ticks
/// every 1, 2 or 5 × 10^k, about five of them.
///
/// # Example
/// ```
/// use ripe::experiments::svg::linear_ticks;
/// let (lo, hi, ticks) = linear_ticks(-93.0, -41.0);
/// assert_eq!((lo, hi), (-100.0, -40.0));
/// assert_eq!(ticks.len(), 4);
/// ```
pub fn linear_ticks(min: f64, max: f64) -> (f64, f64, Ticks) {
    let span = (max - min).abs().max(f64::EPSILON * max.abs().max(1.0));
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|k| k * mag)
        .find(|&st| st >= raw)
        .unwrap_or(10.0 * mag);
    let (lo, hi) = ((min / step).floor() * step, (max / step).ceil() * step);
    let hi = if hi > lo { hi } else { lo + step };
    let n = ((hi - lo) / step).round() as usize;
    let ticks = (0..=n)
        .map(|i| {
            let v = lo + i as f64 * step;
            (v, format!("{}", (v / step).round() * step))
        })
        .collect();
    (lo, hi, ticks)
}

/// Position of `v` on a log axis over decades [lo, hi] mapped to pixels [a, b].
fn log_pos(v: f64, lo: i32, hi: i32, a: f64, b: f64) -> f64 {
    let t = (v.log10() - lo as f64) / (hi - lo) as f64;
    a + t * (b - a)
}

/// `10^e` as tick text.
fn power_label(e: i32) -> String {
    match e {
        0 => "1".into(),
        1 => "10".into(),
        _ => format!("1e{e}"),
    }
}

/// Escapes text for XML.
fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The figure as an SVG document: one `<polygon>` (band) and one `<polyline>` (line) per
/// series with a drawable point, legend swatches as `<line>`s.
pub fn render(plot: &Plot) -> String {
    let linear = plot.linear_y;
    let drawable =
        |p: &&(f64, f64, f64, f64)| p.0 > 0.0 && (linear || p.1 > 0.0) && p.1.is_finite();
    let pts: Vec<&(f64, f64, f64, f64)> = plot
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(drawable)
        .collect();
    let (x_min, x_max) = min_max_positive(pts.iter().map(|p| p.0)).unwrap_or((1.0, 10.0));
    let lowest = |p: &&&(f64, f64, f64, f64)| if linear { p.2.min(p.1) } else { p.1 };
    let (y_min, _) = extremes(pts.iter().map(|p| lowest(&p)), linear).unwrap_or((1.0, 10.0));
    let (_, y_max) = extremes(pts.iter().map(|p| p.3.max(p.1)), linear).unwrap_or((1.0, 10.0));
    let (xl, xh) = log_range(x_min, x_max);
    let (px0, px1) = (LEFT, WIDTH - RIGHT);
    let (py0, py1) = (HEIGHT - BOTTOM, TOP);
    let xp = |x: f64| log_pos(x, xl, xh, px0, px1);
    let (yp, y_ticks): (Box<dyn Fn(f64) -> f64>, Ticks) = if linear {
        let (lo, hi, ticks) = linear_ticks(y_min, y_max);
        (
            Box::new(move |y: f64| py0 + (y.clamp(lo, hi) - lo) / (hi - lo) * (py1 - py0)),
            ticks,
        )
    } else {
        let (yl, yh) = log_range(y_min, y_max);
        let y_floor = 10f64.powi(yl);
        (
            Box::new(move |y: f64| log_pos(y.max(y_floor), yl, yh, py0, py1)),
            log_ticks(yl, yh)
                .into_iter()
                .map(|e| (10f64.powi(e), power_label(e)))
                .collect(),
        )
    };

    let mut s = open(&plot.title);
    // Grid and ticks.
    for e in log_ticks(xl, xh) {
        let x = xp(10f64.powi(e));
        let _ = writeln!(
            s,
            r##"<line x1="{x:.1}" y1="{py1:.1}" x2="{x:.1}" y2="{py0:.1}" stroke="#dddddd"/>"##
        );
        let _ = writeln!(
            s,
            r#"<text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            py0 + 16.0,
            power_label(e)
        );
    }
    y_axis_and_frame(&mut s, &y_ticks, &yp, (&plot.x_label, &plot.y_label));
    // Series: band, then line.
    for (i, series) in plot.series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let points: Vec<&(f64, f64, f64, f64)> = series.points.iter().filter(drawable).collect();
        if points.is_empty() {
            continue;
        }
        let mut band: Vec<String> = points
            .iter()
            .map(|p| format!("{:.1},{:.1}", xp(p.0), yp(p.3.max(p.1))))
            .collect();
        band.extend(
            points
                .iter()
                .rev()
                .map(|p| format!("{:.1},{:.1}", xp(p.0), yp(p.2.min(p.1)))),
        );
        let _ = writeln!(
            s,
            r#"<polygon points="{}" fill="{color}" fill-opacity="0.15" stroke="none"/>"#,
            band.join(" ")
        );
        let line: Vec<String> = points
            .iter()
            .map(|p| format!("{:.1},{:.1}", xp(p.0), yp(p.1)))
            .collect();
        let dash = if series.dashed {
            r#" stroke-dasharray="6 4""#
        } else {
            ""
        };
        let _ = writeln!(
            s,
            r#"<polyline points="{}" fill="none" stroke="{color}" stroke-width="2"{dash}/>"#,
            line.join(" ")
        );
    }
    legend(&mut s, &plot.series);
    s.push_str("</svg>\n");
    s
}

/// The document's opening: size, white background and `title`.
fn open(title: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(
        s,
        r#"<rect x="0" y="0" width="{WIDTH}" height="{HEIGHT}" fill="white"/>"#
    );
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="22" text-anchor="middle" font-size="14">{}</text>"#,
        (LEFT + WIDTH - RIGHT) / 2.0,
        escape(title)
    );
    s
}

/// The y axis' labelled ticks with their grid lines, the plot's frame and the axis labels.
fn y_axis_and_frame(
    s: &mut String,
    ticks: &[(f64, String)],
    yp: &dyn Fn(f64) -> f64,
    (x_label, y_label): (&str, &str),
) {
    let (px0, px1) = (LEFT, WIDTH - RIGHT);
    let (py0, py1) = (HEIGHT - BOTTOM, TOP);
    for (value, label) in ticks {
        let y = yp(*value);
        let _ = writeln!(
            s,
            r##"<line x1="{px0:.1}" y1="{y:.1}" x2="{px1:.1}" y2="{y:.1}" stroke="#dddddd"/>"##
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            px0 - 6.0,
            y + 4.0,
            escape(label)
        );
    }
    let _ = writeln!(
        s,
        r#"<rect x="{px0:.1}" y="{py1:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="black"/>"#,
        px1 - px0,
        py0 - py1
    );
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
        (px0 + px1) / 2.0,
        HEIGHT - 18.0,
        escape(x_label)
    );
    let _ = writeln!(
        s,
        r#"<text x="18" y="{:.1}" text-anchor="middle" transform="rotate(-90 18 {:.1})">{}</text>"#,
        (py0 + py1) / 2.0,
        (py0 + py1) / 2.0,
        escape(y_label)
    );
}

/// The series' legend to the right of the plot: a swatch and the label per series.
fn legend(s: &mut String, series: &[Series]) {
    let x = WIDTH - RIGHT + 15.0;
    for (i, series) in series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let y = TOP + 10.0 + 20.0 * i as f64;
        let dash = if series.dashed {
            r#" stroke-dasharray="6 4""#
        } else {
            ""
        };
        let _ = writeln!(
            s,
            r#"<line x1="{x:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{color}" stroke-width="2"{dash}/>"#,
            x + 25.0
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}">{}</text>"#,
            x + 32.0,
            y + 4.0,
            escape(&series.label)
        );
    }
}

/// Lines over linear x and y axes, without bands (a signal over time, as in Figs. 7.6–7.7);
/// each series' points are (x, y, ·, ·) and only x and y are drawn.
pub fn time_series(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> String {
    let finite = |p: &&(f64, f64, f64, f64)| p.0.is_finite() && p.1.is_finite();
    let pts = || series.iter().flat_map(|s| s.points.iter()).filter(finite);
    let (x_lo, x_hi, x_ticks) = match extremes(pts().map(|p| p.0), true) {
        Some((a, b)) => linear_ticks(a, b),
        None => linear_ticks(0.0, 1.0),
    };
    let (y_lo, y_hi, y_ticks) = match extremes(pts().map(|p| p.1), true) {
        Some((a, b)) => linear_ticks(a, b),
        None => linear_ticks(0.0, 1.0),
    };
    let (px0, px1) = (LEFT, WIDTH - RIGHT);
    let (py0, py1) = (HEIGHT - BOTTOM, TOP);
    let xp = |x: f64| px0 + (x.clamp(x_lo, x_hi) - x_lo) / (x_hi - x_lo) * (px1 - px0);
    let yp = |y: f64| py0 + (y.clamp(y_lo, y_hi) - y_lo) / (y_hi - y_lo) * (py1 - py0);
    let mut s = open(title);
    for (value, label) in &x_ticks {
        let x = xp(*value);
        let _ = writeln!(
            s,
            r##"<line x1="{x:.1}" y1="{py1:.1}" x2="{x:.1}" y2="{py0:.1}" stroke="#dddddd"/>"##
        );
        let _ = writeln!(
            s,
            r#"<text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            py0 + 16.0,
            escape(label)
        );
    }
    y_axis_and_frame(&mut s, &y_ticks, &yp, (x_label, y_label));
    for (i, one) in series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let line: Vec<String> = one
            .points
            .iter()
            .filter(finite)
            .map(|p| format!("{:.1},{:.1}", xp(p.0), yp(p.1)))
            .collect();
        if line.is_empty() {
            continue;
        }
        let dash = if one.dashed {
            r#" stroke-dasharray="6 4""#
        } else {
            ""
        };
        let _ = writeln!(
            s,
            r#"<polyline points="{}" fill="none" stroke="{color}" stroke-width="2"{dash}/>"#,
            line.join(" ")
        );
    }
    legend(&mut s, series);
    s.push_str("</svg>\n");
    s
}

/// One bar of [`bars`]: its label, value and 95% half-width.
#[derive(Debug, Clone, PartialEq)]
pub struct Bar {
    /// The label under the bar.
    pub label: String,
    /// Its height (> 0 to be drawn on the log axis).
    pub value: f64,
    /// The half-width of its error bar.
    pub ci95: f64,
    /// Drawn darker (the case the figure is about, as the darker pair of Fig. 5.7).
    pub highlight: bool,
}

/// A bar chart on a log y axis with 95% error bars (Fig. 5.7's style).
pub fn bars(title: &str, y_label: &str, bars: &[Bar]) -> String {
    let drawable: Vec<&Bar> = bars
        .iter()
        .filter(|b| b.value > 0.0 && b.value.is_finite())
        .collect();
    let (y_min, _) = min_max_positive(drawable.iter().map(|b| b.value)).unwrap_or((1.0, 10.0));
    let (_, y_max) =
        min_max_positive(drawable.iter().map(|b| b.value + b.ci95)).unwrap_or((1.0, 10.0));
    let (yl, yh) = log_range(y_min, y_max);
    let (px0, px1) = (LEFT, WIDTH - RIGHT);
    let py0 = HEIGHT - BOTTOM;
    let yp = |y: f64| log_pos(y.max(10f64.powi(yl)), yl, yh, py0, TOP);
    let mut s = open(title);
    let ticks: Vec<(f64, String)> = log_ticks(yl, yh)
        .into_iter()
        .map(|e| (10f64.powi(e), power_label(e)))
        .collect();
    y_axis_and_frame(&mut s, &ticks, &yp, ("", y_label));
    let slot = (px1 - px0) / bars.len().max(1) as f64;
    for (i, bar) in bars.iter().enumerate() {
        let x = px0 + slot * (i as f64 + 0.5);
        let _ = writeln!(
            s,
            r#"<text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            py0 + 16.0,
            escape(&bar.label)
        );
        if !(bar.value > 0.0 && bar.value.is_finite()) {
            continue;
        }
        let (top, w) = (yp(bar.value), slot * 0.6);
        let color = if bar.highlight { PALETTE[0] } else { "#aec7e8" };
        let _ = writeln!(
            s,
            r#"<rect x="{:.1}" y="{top:.1}" width="{w:.1}" height="{:.1}" fill="{color}"/>"#,
            x - w / 2.0,
            py0 - top
        );
        let (hi, lo) = (yp(bar.value + bar.ci95), yp(bar.value - bar.ci95));
        let _ = writeln!(
            s,
            r#"<line x1="{x:.1}" y1="{hi:.1}" x2="{x:.1}" y2="{lo:.1}" stroke="black"/>"#
        );
    }
    s.push_str("</svg>\n");
    s
}

/// The extremes of the positive finite values (what a log axis can show).
fn min_max_positive(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    extremes(values, false)
}

/// The extremes of the finite values (only the positive ones unless `any_sign`).
fn extremes(values: impl Iterator<Item = f64>, any_sign: bool) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite() && (any_sign || *v > 0.0))
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((a, b)) => Some((a.min(v), b.max(v))),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_sit_at_powers_of_ten() {
        // m from 10 to 2000 spans decades 1..4; 10^1 at the left edge, 10^4 at the right.
        let (lo, hi) = log_range(10.0, 2000.0);
        assert_eq!(log_ticks(lo, hi), vec![1, 2, 3, 4]);
        assert_eq!(log_pos(10.0, lo, hi, 0.0, 300.0), 0.0);
        assert!((log_pos(100.0, lo, hi, 0.0, 300.0) - 100.0).abs() < 1e-9);
        assert!((log_pos(1e4, lo, hi, 0.0, 300.0) - 300.0).abs() < 1e-9);
        // An exact power of ten is its own bound.
        assert_eq!(log_range(1.0, 1000.0), (0, 3));
        assert_eq!(log_range(0.5, 0.5), (-1, 0));
        // Wide ranges keep ticks at powers of ten, fewer of them.
        let t = log_ticks(-31, 3);
        assert!(t.len() <= 9 && t[0] == -31, "{t:?}");
    }

    #[test]
    fn one_polyline_per_series() {
        let series = |label: &str, y: f64| Series {
            label: label.into(),
            points: vec![(10.0, y, y / 2.0, 2.0 * y), (100.0, y / 10.0, 0.0, y / 5.0)],
            dashed: false,
        };
        let plot = Plot {
            title: "a <b> & c".into(),
            x_label: "m".into(),
            y_label: "MSE".into(),
            series: vec![series("IS (OIS)", 1.0), series("IS (RIS(0))", 0.5)],
            linear_y: false,
        };
        let svg = render(&plot);
        assert!(svg.starts_with("<svg"));
        assert!(svg.trim_end().ends_with("</svg>"));
        assert_eq!(svg.matches("<polyline").count(), 2);
        assert_eq!(svg.matches("<polygon").count(), 2);
        assert!(svg.contains("a &lt;b&gt; &amp; c"));
        assert!(svg.contains("IS (RIS(0))"));
        // On a linear axis negative values are drawn too, with plain tick labels.
        let negative = Plot {
            series: vec![series("bound", -40.0)],
            linear_y: true,
            ..plot
        };
        let svg = render(&negative);
        assert_eq!(svg.matches("<polyline").count(), 1);
        assert!(svg.contains(">-40<") || svg.contains(">-50<"), "{svg}");
    }
}
