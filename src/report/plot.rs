//! Figures drawn with plotters: SVG (vector, for the PDF and `figures/*.svg`) and PNG (for
//! `figures/*.png` and viewers without SVG), from the same drawing code.
//!
//! Fonts are the embedded DejaVu Sans (crate `dejavu`), registered once; no system font is
//! read. The y-axis label is written horizontally above the axis (the bitmap backend cannot
//! rotate text), so PNG and SVG look the same. PNGs are drawn at [`PNG_SCALE`] times the SVG
//! size, so they stay sharp in print.

use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use super::evidence::format_number;
use crate::results::{
    Figure, Heatmap, LinePlot, Plot, RegionKind, RegionPlot, Series, SeriesStyle,
};
use crate::{Error, Result};

/// Width of every figure in SVG pixels: with the PDF's text width of about 16 cm, the 16 px
/// tick labels print at about 8 pt.
pub const WIDTH: u32 = 960;
/// Height of a single line plot.
const HEIGHT_LINES: u32 = 560;
/// Height of one panel of a stacked figure, and the total that many panels share (so that a
/// stack of five still prints at a readable size).
const HEIGHT_PANEL: u32 = 340;
const HEIGHT_PANELS_MAX: u32 = 1250;
const HEIGHT_PANEL_MIN: u32 = 230;
/// Height of heat maps and region plots.
const HEIGHT_MAP: u32 = 640;
/// PNG resolution relative to the SVG (2 gives 1920 px across: 300 dpi at 16 cm).
pub const PNG_SCALE: u32 = 2;
/// Width of the colour-bar strip of a heat map.
const COLORBAR_WIDTH: u32 = 200;
/// Lines with more points are thinned to min/max pairs per bucket (keeps the envelope of
/// fast oscillations, bounds the SVG size).
const MAX_LINE_POINTS: usize = 4000;

/// Coordinates beyond this magnitude (and NaN) are left out of a plot: the axis arithmetic
/// (range, padding, ticks) must stay finite, and no axis of a report spans such numbers.
const MAX_PLOT_ABS: f64 = 1e100;

const TITLE_PX: f64 = 22.0;
const LABEL_PX: f64 = 18.0;
const TICK_PX: f64 = 16.0;
const LEGEND_PX: f64 = 16.0;

/// Tableau-10: distinguishable colours, also in grey-scale print for the first few.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
/// Colours of vertical markers (one per distinct marker label).
const MARKER_COLORS: [RGBColor; 3] = [
    RGBColor(0, 0, 0),
    RGBColor(120, 120, 120),
    RGBColor(140, 86, 75),
];

fn ierr<E: std::fmt::Debug>(e: E) -> Error {
    Error::Internal(format!("drawing a figure: {e:?}"))
}

fn ensure_fonts() -> Result<()> {
    static FONTS: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    FONTS
        .get_or_init(|| {
            plotters::style::register_font(
                "sans-serif",
                FontStyle::Normal,
                dejavu::sans::regular(),
            )
            .map_err(|_| "DejaVu Sans regular".to_string())?;
            plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold())
                .map_err(|_| "DejaVu Sans bold".to_string())
        })
        .clone()
        .map_err(|e| Error::Internal(format!("registering the embedded font {e}")))
}

/// The figure's size in SVG pixels.
pub fn figure_size(fig: &Figure) -> (u32, u32) {
    match &fig.plot {
        Plot::Lines(_) => (WIDTH, HEIGHT_LINES),
        Plot::Panels(p) => {
            let n = p.len().max(1) as u32;
            (
                WIDTH,
                n * (HEIGHT_PANELS_MAX / n).clamp(HEIGHT_PANEL_MIN, HEIGHT_PANEL),
            )
        }
        Plot::Heatmap(_) | Plot::Regions(_) => (WIDTH, HEIGHT_MAP),
    }
}

/// Draws a figure as an SVG document.
///
/// # Errors
/// [`Error::Internal`] if the font cannot be registered or drawing fails.
pub fn render_figure_svg(fig: &Figure) -> Result<String> {
    guarded(fig, || svg_of(fig))
}

/// Runs a drawing call, turning a panic inside plotters into [`Error::Internal`] (so one bad
/// figure fails the run with a message instead of aborting it).
fn guarded<T>(fig: &Figure, f: impl FnOnce() -> Result<T>) -> Result<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|_| {
        Err(Error::Internal(format!(
            "drawing figure `{}` panicked",
            fig.name
        )))
    })
}

fn svg_of(fig: &Figure) -> Result<String> {
    ensure_fonts()?;
    let (w, h) = figure_size(fig);
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (w, h)).into_drawing_area();
        draw(&root, fig, 1.0)?;
        root.present().map_err(ierr)?;
    }
    Ok(s)
}

/// Draws a figure as a PNG image ([`PNG_SCALE`] times the SVG size).
///
/// # Errors
/// [`Error::Internal`] if the font cannot be registered, drawing or PNG encoding fails.
pub fn render_figure_png(fig: &Figure) -> Result<Vec<u8>> {
    guarded(fig, || png_of(fig))
}

fn png_of(fig: &Figure) -> Result<Vec<u8>> {
    ensure_fonts()?;
    let (w, h) = figure_size(fig);
    let (w, h) = (w * PNG_SCALE, h * PNG_SCALE);
    let mut buf = vec![0u8; (w as usize) * (h as usize) * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw(&root, fig, f64::from(PNG_SCALE))?;
        root.present().map_err(ierr)?;
    }
    let mut out = Vec::new();
    {
        use image::ImageEncoder;
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(&buf, w, h, image::ExtendedColorType::Rgb8)
            .map_err(ierr)?;
    }
    Ok(out)
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Figure, s: f64) -> Result<()> {
    root.fill(&WHITE).map_err(ierr)?;
    match &fig.plot {
        Plot::Lines(p) => draw_lines(root, p, s),
        Plot::Panels(ps) => {
            let areas = root.split_evenly((ps.len().max(1), 1));
            for (a, p) in areas.iter().zip(ps) {
                draw_lines(a, p, s)?;
            }
            Ok(())
        }
        Plot::Heatmap(h) => draw_heatmap(root, h, s),
        Plot::Regions(r) => draw_regions(root, r, s),
    }
}

fn font(px: f64, s: f64) -> TextStyle<'static> {
    ("sans-serif", px * s).into_font().color(&BLACK)
}

fn px(v: f64, s: f64) -> u32 {
    (v * s).round() as u32
}

/// Tick label: numbers at report precision, with round-off noise removed.
fn tick(v: f64, span: f64) -> String {
    if v.abs() < span * 1e-9 {
        return "0".into();
    }
    let digits = 10f64.powi(12 - span.abs().max(1e-300).log10().ceil() as i32);
    let r = if digits.is_finite() && digits > 0.0 {
        (v * digits).round() / digits
    } else {
        v
    };
    format_number(r)
}

fn superscript(n: i64) -> String {
    let map = |c: char| match c {
        '-' => '\u{207b}',
        '0' => '\u{2070}',
        '1' => '\u{b9}',
        '2' => '\u{b2}',
        '3' => '\u{b3}',
        d => char::from_u32(0x2070 + d.to_digit(10).unwrap_or(0)).unwrap_or(d),
    };
    n.to_string().chars().map(map).collect()
}

/// Tick label on a log10 axis: `10⁻³` at integer exponents, the value otherwise.
fn log_tick(v: f64) -> String {
    let n = v.round();
    if (v - n).abs() < 1e-9 {
        format!("10{}", superscript(n as i64))
    } else {
        // Between decades: the value to three significant digits (2.51, 0.631).
        let x = 10f64.powf(v);
        let digits = (2 - x.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Range2 {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

fn span_of(points: impl Iterator<Item = (f64, f64)>) -> Option<Range2> {
    let mut r: Option<Range2> = None;
    for (x, y) in points {
        if !x.is_finite() || !y.is_finite() {
            continue;
        }
        r = Some(match r {
            None => Range2 {
                x0: x,
                x1: x,
                y0: y,
                y1: y,
            },
            Some(r) => Range2 {
                x0: r.x0.min(x),
                x1: r.x1.max(x),
                y0: r.y0.min(y),
                y1: r.y1.max(y),
            },
        });
    }
    r
}

/// Widens a degenerate interval and adds `pad` of its length on both sides.
fn padded(a: f64, b: f64, pad: f64) -> (f64, f64) {
    let (a, b) = if b - a <= f64::EPSILON * a.abs().max(b.abs()).max(1e-300) {
        let d = if a.abs() > 0.0 { a.abs() * 0.1 } else { 1.0 };
        (a - d, b + d)
    } else {
        (a, b)
    };
    let d = (b - a) * pad;
    (a - d, b + d)
}

/// Min/max decimation for long lines (see [`MAX_LINE_POINTS`]).
fn thin(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    if points.len() <= MAX_LINE_POINTS {
        return points.to_vec();
    }
    let bucket = points.len().div_ceil(MAX_LINE_POINTS / 2);
    let mut out = Vec::with_capacity(MAX_LINE_POINTS + 3);
    out.push(points[0]);
    for chunk in points.chunks(bucket) {
        let (mut imin, mut imax) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[imin].1 {
                imin = i;
            }
            if p.1 > chunk[imax].1 {
                imax = i;
            }
        }
        let (a, b) = if imin <= imax {
            (imin, imax)
        } else {
            (imax, imin)
        };
        for k in [a, b] {
            if out.last() != Some(&chunk[k]) {
                out.push(chunk[k]);
            }
        }
    }
    if let (Some(last), Some(&end)) = (out.last(), points.last())
        && *last != end
    {
        out.push(end);
    }
    out
}

/// The series' points as plotted: finite, and on a log axis positive and in log10.
fn plotted(series: &Series, log_y: bool) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = series
        .points
        .iter()
        .filter(|(x, y)| x.abs() < MAX_PLOT_ABS && y.abs() < MAX_PLOT_ABS && (!log_y || *y > 0.0))
        .map(|&(x, y)| if log_y { (x, y.log10()) } else { (x, y) })
        .collect();
    if series.style == SeriesStyle::Points {
        pts
    } else {
        thin(&pts)
    }
}

/// The corner of the plot with the fewest points, for the legend.
fn legend_corner(all: &[(f64, f64)], r: Range2) -> SeriesLabelPosition {
    let fx = |x: f64| (x - r.x0) / (r.x1 - r.x0);
    let fy = |y: f64| (y - r.y0) / (r.y1 - r.y0);
    let corners = [
        (SeriesLabelPosition::UpperRight, 0.55, 1.0, 0.6, 1.0),
        (SeriesLabelPosition::UpperLeft, 0.0, 0.45, 0.6, 1.0),
        (SeriesLabelPosition::LowerRight, 0.55, 1.0, 0.0, 0.4),
        (SeriesLabelPosition::LowerLeft, 0.0, 0.45, 0.0, 0.4),
    ];
    let mut best = (usize::MAX, SeriesLabelPosition::UpperRight);
    for (pos, x0, x1, y0, y1) in corners {
        let n = all
            .iter()
            .filter(|&&(x, y)| (x0..=x1).contains(&fx(x)) && (y0..=y1).contains(&fy(y)))
            .count();
        if n < best.0 {
            best = (n, pos);
        }
    }
    best.1
}

/// Draws the title centred at the top of `area` and returns the top margin for the chart
/// (in backend pixels): the title row, then a row for the horizontal y-axis label.
fn title_and_top<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    s: f64,
) -> Result<f64> {
    let label_row = (LABEL_PX + 16.0) * s;
    if title.is_empty() {
        return Ok(label_row);
    }
    let (w, _) = area.dim_in_pixel();
    let st = font(TITLE_PX, s).pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Center,
        plotters::style::text_anchor::VPos::Top,
    ));
    area.draw_text(title, &st, ((w / 2) as i32, (8.0 * s) as i32))
        .map_err(ierr)?;
    Ok(TITLE_PX * 1.5 * s + label_row)
}

/// Writes the y-axis label horizontally above the top-left corner of the plotting area.
fn y_label<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    plot_px: (std::ops::Range<i32>, std::ops::Range<i32>),
    label: &str,
    s: f64,
) -> Result<()> {
    if label.is_empty() {
        return Ok(());
    }
    let (xr, yr) = plot_px;
    let st = font(LABEL_PX, s).pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Left,
        plotters::style::text_anchor::VPos::Bottom,
    ));
    // `draw_text` takes coordinates relative to the area; the plot's pixel range is absolute.
    let (bx, by) = area.get_base_pixel();
    let x = (xr.start - (40.0 * s) as i32 - bx).max(4);
    area.draw_text(label, &st, (x, yr.start - (8.0 * s) as i32 - by))
        .map_err(ierr)
}

/// Legend marker pieces for a series style: two path pieces and a dot (unused pieces empty or
/// transparent, so every style has the same element type).
type LegendParts = (
    Vec<(i32, i32)>,
    Vec<(i32, i32)>,
    i32,
    ShapeStyle,
    ShapeStyle,
);

fn legend_parts(color: RGBColor, style: SeriesStyle, s: f64) -> LegendParts {
    let w = (2.5 * s).max(1.0) as u32;
    let st = ShapeStyle::from(&color).stroke_width(w);
    let none = ShapeStyle::from(&TRANSPARENT);
    let l = (22.0 * s) as i32;
    let r = (3.5 * s) as i32;
    match style {
        SeriesStyle::Line => (vec![(0, 0), (l, 0)], vec![], 0, st, none),
        SeriesStyle::Dashed => (
            vec![(0, 0), (l * 2 / 5, 0)],
            vec![(l * 3 / 5, 0), (l, 0)],
            0,
            st,
            none,
        ),
        SeriesStyle::Points => (vec![], vec![], r, st, st.filled()),
    }
}

macro_rules! legend_marker {
    ($color:expr, $style:expr, $s:expr) => {{
        let (a, b, r, st, dot) = legend_parts($color, $style, $s);
        let mid = (22.0 * $s) as i32 / 2;
        move |(x, y): (i32, i32)| {
            EmptyElement::at((x, y))
                + PathElement::new(a.clone(), st)
                + PathElement::new(b.clone(), st)
                + Circle::new((mid, 0), r, dot)
        }
    }};
}

fn draw_lines<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &LinePlot,
    s: f64,
) -> Result<()> {
    let series: Vec<Vec<(f64, f64)>> = p.series.iter().map(|se| plotted(se, p.log_y)).collect();
    let all: Vec<(f64, f64)> = series.iter().flatten().copied().collect();
    let data = span_of(all.iter().copied()).unwrap_or(Range2 {
        x0: 0.0,
        x1: 1.0,
        y0: 0.0,
        y1: 1.0,
    });
    let (mut x0, mut x1) = (data.x0, data.x1);
    for (x, _) in &p.vlines {
        if x.is_finite() {
            x0 = x0.min(*x);
            x1 = x1.max(*x);
        }
    }
    let (mut x0, mut x1) = padded(x0, x1, if p.equal_aspect { 0.05 } else { 0.0 });
    let (mut y0, mut y1) = padded(data.y0, data.y1, 0.06);

    let (w, h) = area.dim_in_pixel();
    let top = title_and_top(area, &p.title, s)?;
    let (left, bottom, right) = (80.0 * s, 60.0 * s, 24.0 * s);
    if p.equal_aspect {
        let pw = f64::from(w) - left - right;
        let ph = f64::from(h) - bottom - top;
        let upp = ((x1 - x0) / pw).max((y1 - y0) / ph);
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        (x0, x1) = (cx - upp * pw / 2.0, cx + upp * pw / 2.0);
        (y0, y1) = (cy - upp * ph / 2.0, cy + upp * ph / 2.0);
    }
    let r = Range2 { x0, x1, y0, y1 };

    let mut chart = ChartBuilder::on(area)
        .margin_top(top.round() as u32)
        .margin_right(px(right / s, s))
        .margin_left(px(8.0, s))
        .margin_bottom(px(4.0, s))
        .x_label_area_size(px(bottom / s, s))
        .y_label_area_size(px((left - 8.0 * s) / s, s))
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(ierr)?;
    let (xs, ys) = (x1 - x0, y1 - y0);
    let xf = move |v: &f64| tick(*v, xs);
    let yf = move |v: &f64| if p.log_y { log_tick(*v) } else { tick(*v, ys) };
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .axis_desc_style(font(LABEL_PX, s))
        .label_style(font(TICK_PX, s))
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .x_labels(8)
        .y_labels(7)
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(BLACK.mix(0.04))
        .axis_style(ShapeStyle::from(&BLACK).stroke_width(px(1.0, s).max(1)))
        .draw()
        .map_err(ierr)?;

    let lw = px(2.0, s).max(1);
    let mut labelled = false;
    for (i, (se, pts)) in p.series.iter().zip(&series).enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let st = ShapeStyle::from(&color).stroke_width(lw);
        let anno = match se.style {
            SeriesStyle::Line => chart
                .draw_series(LineSeries::new(pts.iter().copied(), st))
                .map_err(ierr)?,
            SeriesStyle::Dashed => chart
                .draw_series(DashedLineSeries::new(
                    pts.iter().copied(),
                    (10.0 * s) as i32,
                    (6.0 * s) as i32,
                    st,
                ))
                .map_err(ierr)?,
            SeriesStyle::Points => chart
                .draw_series(
                    pts.iter()
                        .map(|&q| Circle::new(q, (3.0 * s) as i32, st.filled())),
                )
                .map_err(ierr)?,
        };
        if !se.label.is_empty() {
            labelled = true;
            let style = se.style;
            anno.label(se.label.as_str())
                .legend(legend_marker!(color, style, s));
        }
    }
    // Vertical markers: one colour and one legend entry per distinct label.
    let mut marker_labels: Vec<&str> = Vec::new();
    for (x, label) in &p.vlines {
        if !x.is_finite() {
            continue;
        }
        let (k, first) = match marker_labels.iter().position(|l| l == label) {
            Some(k) => (k, false),
            None => {
                marker_labels.push(label);
                (marker_labels.len() - 1, true)
            }
        };
        let color = MARKER_COLORS[k % MARKER_COLORS.len()];
        let st = ShapeStyle::from(&color.mix(0.8)).stroke_width(px(1.5, s).max(1));
        let anno = chart
            .draw_series(DashedLineSeries::new(
                vec![(*x, y0), (*x, y1)],
                (6.0 * s) as i32,
                (4.0 * s) as i32,
                st,
            ))
            .map_err(ierr)?;
        if first && !label.is_empty() {
            labelled = true;
            anno.label(label.as_str())
                .legend(legend_marker!(color, SeriesStyle::Dashed, s));
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .position(legend_corner(&all, r))
            .background_style(WHITE.mix(0.88))
            .border_style(BLACK.mix(0.4))
            .label_font(font(LEGEND_PX, s))
            .legend_area_size(px(30.0, s))
            .margin(px(10.0, s))
            .draw()
            .map_err(ierr)?;
    }
    let label = if p.log_y && !p.y_label.is_empty() {
        format!("{} (log scale)", p.y_label)
    } else {
        p.y_label.clone()
    };
    y_label(area, chart.plotting_area().get_pixel_range(), &label, s)
}

/// A perceptually ordered colour map (viridis, sampled at nine stops).
fn colormap(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let lerp = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * f).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}

/// Cell edges from cell centres (midpoints; the outer cells mirrored).
fn edges(c: &[f64]) -> Vec<f64> {
    match c.len() {
        0 => vec![0.0, 1.0],
        1 => vec![c[0] - 0.5, c[0] + 0.5],
        n => {
            let mut e = Vec::with_capacity(n + 1);
            e.push(c[0] - (c[1] - c[0]) / 2.0);
            for i in 0..n - 1 {
                e.push((c[i] + c[i + 1]) / 2.0);
            }
            e.push(c[n - 1] + (c[n - 1] - c[n - 2]) / 2.0);
            e
        }
    }
}

/// Marching squares on the grid of cell centres: the segments of `z = level`.
pub fn contour_segments(x: &[f64], y: &[f64], z: &[Vec<f64>], level: f64) -> Vec<[(f64, f64); 2]> {
    let mut segs = Vec::new();
    let at = |ix: usize, iy: usize| {
        z.get(iy)
            .and_then(|r| r.get(ix))
            .copied()
            .unwrap_or(f64::NAN)
    };
    for iy in 0..y.len().saturating_sub(1) {
        for ix in 0..x.len().saturating_sub(1) {
            let corners = [
                (x[ix], y[iy], at(ix, iy)),
                (x[ix + 1], y[iy], at(ix + 1, iy)),
                (x[ix + 1], y[iy + 1], at(ix + 1, iy + 1)),
                (x[ix], y[iy + 1], at(ix, iy + 1)),
            ];
            if corners.iter().any(|c| !c.2.is_finite()) {
                continue;
            }
            let mut cuts = Vec::with_capacity(4);
            for k in 0..4 {
                let (a, b) = (corners[k], corners[(k + 1) % 4]);
                let (da, db) = (a.2 - level, b.2 - level);
                if (da < 0.0) != (db < 0.0) {
                    let t = da / (da - db);
                    cuts.push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
                }
            }
            match cuts.len() {
                2 => segs.push([cuts[0], cuts[1]]),
                4 => {
                    // Saddle: pair the cuts by the centre value.
                    let centre = corners.iter().map(|c| c.2).sum::<f64>() / 4.0 - level;
                    let c0_below = corners[0].2 - level < 0.0;
                    if (centre < 0.0) == c0_below {
                        segs.push([cuts[0], cuts[1]]);
                        segs.push([cuts[2], cuts[3]]);
                    } else {
                        segs.push([cuts[0], cuts[3]]);
                        segs.push([cuts[1], cuts[2]]);
                    }
                }
                _ => {}
            }
        }
    }
    segs
}

fn draw_heatmap<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    h: &Heatmap,
    s: f64,
) -> Result<()> {
    let (w, _) = root.dim_in_pixel();
    let (main, bar) = root.split_horizontally(w.saturating_sub(px(f64::from(COLORBAR_WIDTH), s)));
    let (xe, ye) = (edges(&h.x), edges(&h.y));
    let finite: Vec<f64> =
        h.z.iter()
            .flatten()
            .copied()
            .filter(|v| v.is_finite())
            .collect();
    let zmin = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let zmax = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (zmin, zmax) = if finite.is_empty() {
        (0.0, 1.0)
    } else {
        padded(zmin, zmax, 0.0)
    };
    let norm = |z: f64| (z - zmin) / (zmax - zmin);

    let (x0, x1) = (xe[0], xe[xe.len() - 1]);
    let (y0, y1) = (ye[0], ye[ye.len() - 1]);
    let top = title_and_top(&main, &h.title, s)?;
    let mut chart = ChartBuilder::on(&main)
        .margin_top(top.round() as u32)
        .margin_right(px(16.0, s))
        .margin_left(px(8.0, s))
        .x_label_area_size(px(60.0, s))
        .y_label_area_size(px(72.0, s))
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(ierr)?;
    let (xs, ys) = (x1 - x0, y1 - y0);
    let xf = move |v: &f64| tick(*v, xs);
    let yf = move |v: &f64| tick(*v, ys);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(h.x_label.as_str())
        .axis_desc_style(font(LABEL_PX, s))
        .label_style(font(TICK_PX, s))
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .x_labels(8)
        .y_labels(7)
        .draw()
        .map_err(ierr)?;
    // One rectangle per run of equal colour along a row: the same picture, a much smaller
    // SVG for fine grids.
    let mut cells = Vec::new();
    for (iy, row) in h.z.iter().enumerate().take(h.y.len()) {
        let colors: Vec<RGBColor> = row
            .iter()
            .take(h.x.len())
            .map(|&z| {
                if z.is_finite() {
                    colormap(norm(z))
                } else {
                    RGBColor(220, 220, 220)
                }
            })
            .collect();
        let mut start = 0;
        for ix in 1..=colors.len() {
            if ix == colors.len() || colors[ix] != colors[start] {
                cells.push(Rectangle::new(
                    [(xe[start], ye[iy]), (xe[ix], ye[iy + 1])],
                    colors[start].filled(),
                ));
                start = ix;
            }
        }
    }
    chart.draw_series(cells).map_err(ierr)?;
    if let Some(level) = h.level.filter(|l| l.is_finite()) {
        let segs = contour_segments(&h.x, &h.y, &h.z, level);
        let halo = ShapeStyle::from(&WHITE).stroke_width(px(5.0, s));
        let line = ShapeStyle::from(&BLACK).stroke_width(px(2.5, s));
        chart
            .draw_series(segs.iter().map(|sg| PathElement::new(sg.to_vec(), halo)))
            .map_err(ierr)?;
        let anno = chart
            .draw_series(segs.iter().map(|sg| PathElement::new(sg.to_vec(), line)))
            .map_err(ierr)?;
        let name = if h.z_label.is_empty() {
            "z".to_string()
        } else {
            h.z_label.clone()
        };
        anno.label(format!("{name} = {}", format_number(level)))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + (22.0 * s) as i32, y)], line));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.88))
            .border_style(BLACK.mix(0.4))
            .label_font(font(LEGEND_PX, s))
            .legend_area_size(px(30.0, s))
            .margin(px(10.0, s))
            .draw()
            .map_err(ierr)?;
    }
    y_label(
        &main,
        chart.plotting_area().get_pixel_range(),
        &h.y_label,
        s,
    )?;

    // Colour bar, aligned with the plotting area.
    let (_, prange) = chart.plotting_area().get_pixel_range();
    let (_, root_h) = root.dim_in_pixel();
    let top = (prange.start - root.get_base_pixel().1).max(0) as u32;
    let bottom = root_h.saturating_sub((prange.end - root.get_base_pixel().1).max(0) as u32);
    let bar = bar.margin(top, bottom, px(10.0, s), px(10.0, s));
    let mut cb = ChartBuilder::on(&bar)
        .set_label_area_size(LabelAreaPosition::Right, px(90.0, s))
        .set_label_area_size(LabelAreaPosition::Left, 0)
        .margin_right(px(8.0, s))
        .build_cartesian_2d(0.0..1.0, zmin..zmax)
        .map_err(ierr)?;
    let zs = zmax - zmin;
    let zf = move |v: &f64| tick(*v, zs);
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .label_style(font(TICK_PX, s))
        .y_label_formatter(&zf)
        .y_labels(6)
        .draw()
        .map_err(ierr)?;
    let steps = 128;
    cb.draw_series((0..steps).map(|i| {
        let a = zmin + zs * f64::from(i) / f64::from(steps);
        let b = zmin + zs * f64::from(i + 1) / f64::from(steps);
        Rectangle::new([(0.0, a), (1.0, b)], colormap(norm((a + b) / 2.0)).filled())
    }))
    .map_err(ierr)?;
    if let Some(level) = h.level.filter(|l| (zmin..=zmax).contains(l)) {
        cb.draw_series(std::iter::once(PathElement::new(
            vec![(0.0, level), (1.0, level)],
            ShapeStyle::from(&BLACK).stroke_width(px(3.0, s)),
        )))
        .map_err(ierr)?;
    }
    let st = font(TICK_PX, s).pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Left,
        plotters::style::text_anchor::VPos::Bottom,
    ));
    let (bx, by) = cb.plotting_area().get_pixel_range();
    let (ox, oy) = root.get_base_pixel();
    root.draw_text(
        &h.z_label,
        &st,
        (bx.start - ox, by.start - (8.0 * s) as i32 - oy),
    )
    .map_err(ierr)
}

fn region_color(k: RegionKind) -> (RGBColor, &'static str) {
    match k {
        RegionKind::Certified => (RGBColor(44, 160, 44), "certified"),
        RegionKind::Rejected => (RGBColor(214, 39, 40), "rejected"),
        RegionKind::Undecided => (RGBColor(160, 160, 160), "undecided"),
    }
}

fn draw_regions<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    r: &RegionPlot,
    s: f64,
) -> Result<()> {
    let corners = r.boxes.iter().flat_map(|b| [(b.0, b.2), (b.1, b.3)]);
    let curve_pts: Vec<Vec<(f64, f64)>> = r.curves.iter().map(|c| plotted(c, false)).collect();
    let data = span_of(corners.chain(curve_pts.iter().flatten().copied())).unwrap_or(Range2 {
        x0: 0.0,
        x1: 1.0,
        y0: 0.0,
        y1: 1.0,
    });
    let (x0, x1) = padded(data.x0, data.x1, 0.02);
    let (y0, y1) = padded(data.y0, data.y1, 0.02);
    let top = title_and_top(root, &r.title, s)?;
    let mut chart = ChartBuilder::on(root)
        .margin_top(top.round() as u32)
        .margin_right(px(24.0, s))
        .margin_left(px(8.0, s))
        .x_label_area_size(px(60.0, s))
        .y_label_area_size(px(72.0, s))
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(ierr)?;
    let (xs, ys) = (x1 - x0, y1 - y0);
    let xf = move |v: &f64| tick(*v, xs);
    let yf = move |v: &f64| tick(*v, ys);
    chart
        .configure_mesh()
        .x_desc(r.x_label.as_str())
        .axis_desc_style(font(LABEL_PX, s))
        .label_style(font(TICK_PX, s))
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .x_labels(8)
        .y_labels(7)
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(BLACK.mix(0.04))
        .draw()
        .map_err(ierr)?;
    let mut labelled = false;
    for kind in [
        RegionKind::Certified,
        RegionKind::Rejected,
        RegionKind::Undecided,
    ] {
        let (color, name) = region_color(kind);
        let boxes: Vec<_> = r.boxes.iter().filter(|b| b.4 == kind).collect();
        if boxes.is_empty() {
            continue;
        }
        let fill = color.mix(0.55).filled();
        let edge = ShapeStyle::from(&color).stroke_width(px(1.0, s).max(1));
        chart
            .draw_series(
                boxes
                    .iter()
                    .map(|b| Rectangle::new([(b.0, b.2), (b.1, b.3)], fill)),
            )
            .map_err(ierr)?;
        let anno = chart
            .draw_series(
                boxes
                    .iter()
                    .map(|b| Rectangle::new([(b.0, b.2), (b.1, b.3)], edge)),
            )
            .map_err(ierr)?;
        labelled = true;
        let d = (7.0 * s) as i32;
        anno.label(name).legend(move |(x, y)| {
            Rectangle::new([(x, y - d), (x + 3 * d, y + d)], color.mix(0.55).filled())
        });
    }
    for (i, (c, pts)) in r.curves.iter().zip(&curve_pts).enumerate() {
        let color = if i == 0 {
            BLACK
        } else {
            PALETTE[(i - 1) % PALETTE.len()]
        };
        let st = ShapeStyle::from(&color).stroke_width(px(2.5, s));
        let anno = match c.style {
            SeriesStyle::Dashed => chart
                .draw_series(DashedLineSeries::new(
                    pts.iter().copied(),
                    (10.0 * s) as i32,
                    (6.0 * s) as i32,
                    st,
                ))
                .map_err(ierr)?,
            SeriesStyle::Points => chart
                .draw_series(
                    pts.iter()
                        .map(|&q| Circle::new(q, (3.0 * s) as i32, st.filled())),
                )
                .map_err(ierr)?,
            SeriesStyle::Line => chart
                .draw_series(LineSeries::new(pts.iter().copied(), st))
                .map_err(ierr)?,
        };
        if !c.label.is_empty() {
            labelled = true;
            let style = c.style;
            anno.label(c.label.as_str())
                .legend(legend_marker!(color, style, s));
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK.mix(0.4))
            .label_font(font(LEGEND_PX, s))
            .legend_area_size(px(34.0, s))
            .margin(px(10.0, s))
            .draw()
            .map_err(ierr)?;
    }
    y_label(root, chart.plotting_area().get_pixel_range(), &r.y_label, s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contour_of_a_plane_is_a_straight_line() {
        let x: Vec<f64> = (0..5).map(f64::from).collect();
        let y = x.clone();
        let z: Vec<Vec<f64>> = y.iter().map(|_| x.to_vec()).collect();
        let segs = contour_segments(&x, &y, &z, 1.5);
        assert_eq!(segs.len(), 4);
        for sg in segs {
            for p in sg {
                assert!((p.0 - 1.5).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn thinning_keeps_extremes_and_ends() {
        let pts: Vec<(f64, f64)> = (0..100_000)
            .map(|i| (f64::from(i), (f64::from(i) * 0.37).sin()))
            .collect();
        let t = thin(&pts);
        assert!(t.len() <= MAX_LINE_POINTS + 3);
        assert_eq!(t.first(), pts.first());
        assert_eq!(t.last(), pts.last());
        let max = t.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        assert!(max > 0.999);
    }

    #[test]
    fn log_ticks_use_superscripts() {
        assert_eq!(log_tick(-3.0), "10\u{207b}\u{b3}");
        assert_eq!(log_tick(2.0), "10\u{b2}");
        assert_eq!(log_tick(0.4), "2.51");
        assert_eq!(log_tick(-0.2), "0.631");
        assert_eq!(log_tick(2.5), "316");
    }
}
