//! Drawing [`Figure`]s (cargo feature `plot`): panels of time series with a legend, written
//! as SVG or PNG (chosen by the file extension).
//!
//! ```no_run
//! use flexid_host::plot::{Figure, Panel, Series, render};
//! let t: Vec<f64> = (0..1000).map(|i| i as f64 * 1e-3).collect();
//! let est: Vec<f64> = t.iter().map(|t| 0.5 + (-t / 0.1f64).exp()).collect();
//! let fig = Figure::new("Payload estimate")
//!     .with_panel(
//!         Panel::new("m = 0.5 kg", "time [s]", "estimate [kg]")
//!             .with_series(Series::new("estimate", t.clone(), est))
//!             .with_hline("true payload", 0.5),
//!     );
//! render(&fig, std::path::Path::new("out/fig5.png")).unwrap();
//! ```
//!
//! Layout: panels fill a grid of `columns` columns (0 counts as 1), row by
//! row. The image is 1200×800 for one panel and grows with the grid: each cell
//! is at least 560×320 px, so a 2×5 grid is 1200×1650 (with a figure title).
//! Each panel has its title on top, axis labels, light grid lines, and its
//! legend in a column to the right of the plot (never over the data): one
//! entry per series (solid, a distinct colour each, cycling through a
//! 10-colour palette) and one per horizontal line (dashed). Horizontal lines
//! take the colour of the series with the same index when a panel has as many
//! hlines as series (e.g. one true payload per estimate), black otherwise.
//!
//! Data handling: a point whose x or y is NaN/±inf (or y <= 0 on a `log_y`
//! panel) is skipped and breaks the line; an isolated valid point is drawn
//! as a dot; lines are clipped at the plot frame; empty series are allowed
//! (they appear in the legend only). `x` and `y` of a series must have the same
//! length. Long monotone-in-x series are reduced to the first/min/max/last
//! point of each pixel column, which keeps the picture and keeps SVGs small.
//!
//! Axis ranges: x spans the finite x of the drawable points. y is
//! `Panel::y_range` when given, otherwise [`auto_y_range`]: the finite values
//! (and the hlines), robust to huge outliers, see there.
//!
//! Text: fonts are the DejaVu Sans faces bundled by the `dejavu` crate and
//! rasterised by plotters' `ab_glyph` feature, so PNG text needs no system
//! fonts or fontconfig. SVG files carry real `<text>` elements in the generic
//! `sans-serif` family (laid out with the DejaVu metrics).

use std::path::Path;

pub use crate::figure::{Figure, Panel, Series};

use plotters::coord::Shift;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Renders `fig` to `path`: SVG for `.svg`, PNG for `.png` (case-insensitive);
/// any other extension is an error. Parent directories are created. Every
/// error message names `path`.
pub fn render(fig: &Figure, path: &Path) -> Result<(), String> {
    let shown = path.display();
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    let svg = match ext.as_deref() {
        Some("svg") => true,
        Some("png") => false,
        Some(other) => {
            return Err(format!(
                "{shown}: unsupported plot file extension '.{other}' (use .svg or .png)"
            ));
        }
        None => {
            return Err(format!(
                "{shown}: plot file name has no extension (use .svg or .png)"
            ));
        }
    };
    register_fonts().map_err(|e| format!("{shown}: {e}"))?;
    let lay = layout(fig);
    let prepared = fig
        .panels
        .iter()
        .enumerate()
        .map(|(i, p)| {
            prepare(p, lay.cell_w).map_err(|e| format!("{shown}: panel {i} ('{}'): {e}", p.title))
        })
        .collect::<Result<Vec<_>, _>>()?;
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .map_err(|e| format!("{shown}: cannot create directory {}: {e}", parent.display()))?;
    }
    let size = (lay.width, lay.height);
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        if svg {
            let root = SVGBackend::new(path, size).into_drawing_area();
            draw_figure(&root, fig, &lay, prepared)?;
            root.present().map_err(|e| e.to_string())
        } else {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            draw_figure(&root, fig, &lay, prepared)?;
            root.present().map_err(|e| e.to_string())
        }
    }));
    match result {
        Ok(r) => r.map_err(|e| format!("{shown}: {e}")),
        Err(panic) => {
            let msg = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            Err(format!("{shown}: plotting failed (internal panic: {msg})"))
        }
    }
}

/// The y range [`render`] uses for `panel` when `panel.y_range` is `None`, in
/// data units.
///
/// It covers the finite y values (only the positive ones on a log panel,
/// where the computation runs on log10 y) and all hlines, plus a 5 % margin.
/// Huge outliers are excluded: with `w` the width of the 1st–99th percentile
/// band, values more than `w/2` beyond the band are outliers; when an end of
/// the data has outliers, that end of the range is the band widened by 10 %
/// of `w`, or further out to the most extreme inlier on that side (so a
/// legitimate transient just outside the band stays visible). Lines leaving
/// the range are cut at the frame. Without data
/// it is (0, 1), or (0.1, 10) on a log panel.
pub fn auto_y_range(panel: &Panel) -> (f64, f64) {
    let (lo, hi) = auto_plot_range(panel);
    if panel.log_y {
        (10f64.powf(lo), 10f64.powf(hi))
    } else {
        (lo, hi)
    }
}

// ---------------------------------------------------------------------------
// Data preparation (pure, no plotters).

/// y in plot space (log10 on a log panel), `None` when not drawable.
fn to_plot(y: f64, log: bool) -> Option<f64> {
    if !y.is_finite() {
        None
    } else if log {
        (y > 0.0).then(|| y.log10())
    } else {
        Some(y)
    }
}

/// Linear-interpolated quantile of sorted, non-empty `v`.
fn quantile(v: &[f64], q: f64) -> f64 {
    let pos = q * (v.len() - 1) as f64;
    let i = pos.floor() as usize;
    let j = (i + 1).min(v.len() - 1);
    let f = pos - i as f64;
    v[i] + (v[j] - v[i]) * f
}

/// Robust (lo, hi) of finite values, see [`auto_y_range`]; `None` if none.
fn robust_range(mut v: Vec<f64>) -> Option<(f64, f64)> {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let (min, max) = (v[0], v[v.len() - 1]);
    let (p1, p99) = (quantile(&v, 0.01), quantile(&v, 0.99));
    let w = p99 - p1;
    // Inliers: within the band widened by 50 % of its width on each side.
    let (lo_fence, hi_fence) = (p1 - 0.5 * w, p99 + 0.5 * w);
    if min >= lo_fence && max <= hi_fence {
        return Some((min, max));
    }
    let lo_in = v.iter().copied().find(|x| *x >= lo_fence).unwrap_or(p1);
    let hi_in = v
        .iter()
        .rev()
        .copied()
        .find(|x| *x <= hi_fence)
        .unwrap_or(p99);
    // With outliers: at least the band widened by 10 %, and every inlier.
    let lo = if min < lo_fence {
        lo_in.min(p1 - 0.1 * w)
    } else {
        min
    };
    let hi = if max > hi_fence {
        hi_in.max(p99 + 0.1 * w)
    } else {
        max
    };
    Some((lo, hi))
}

/// Widens (lo, hi) by 5 % each side, or around a single value.
fn pad(lo: f64, hi: f64, log: bool) -> (f64, f64) {
    let span = hi - lo;
    let scale = lo.abs().max(hi.abs());
    if span.is_finite() && span > 1e-12 * scale && span > 0.0 {
        let m = 0.05 * span;
        if (lo - m).is_finite() && (hi + m).is_finite() {
            return (lo - m, hi + m);
        }
        return (lo, hi);
    }
    let c = 0.5 * lo + 0.5 * hi;
    let d = if log {
        0.5
    } else if c == 0.0 {
        1.0
    } else {
        0.1 * c.abs()
    };
    (c - d, c + d)
}

fn auto_plot_range(panel: &Panel) -> (f64, f64) {
    let log = panel.log_y;
    let values: Vec<f64> = panel
        .series
        .iter()
        .flat_map(|s| s.x.iter().zip(&s.y))
        .filter(|(x, _)| x.is_finite())
        .filter_map(|(_, y)| to_plot(*y, log))
        .collect();
    let mut range = robust_range(values);
    for (_, h) in &panel.hlines {
        if let Some(h) = to_plot(*h, log) {
            range = Some(match range {
                None => (h, h),
                Some((a, b)) => (a.min(h), b.max(h)),
            });
        }
    }
    match range {
        Some((lo, hi)) => pad(lo, hi, log),
        None if log => (-1.0, 1.0),
        None => (0.0, 1.0),
    }
}

/// The y range in plot space: explicit (validated) or automatic.
fn plot_y_range(panel: &Panel) -> Result<(f64, f64), String> {
    let Some((lo, hi)) = panel.y_range else {
        return Ok(auto_plot_range(panel));
    };
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(format!("invalid y_range ({lo}, {hi}): need finite lo < hi"));
    }
    if panel.log_y {
        if lo <= 0.0 {
            return Err(format!(
                "invalid y_range ({lo}, {hi}) for a log axis: need lo > 0"
            ));
        }
        return Ok((lo.log10(), hi.log10()));
    }
    Ok((lo, hi))
}

/// x range of the drawable points (all finite x if none is drawable).
fn plot_x_range(panel: &Panel) -> (f64, f64) {
    let log = panel.log_y;
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for s in &panel.series {
        for (x, y) in s.x.iter().zip(&s.y) {
            if x.is_finite() && to_plot(*y, log).is_some() {
                lo = lo.min(*x);
                hi = hi.max(*x);
            }
        }
    }
    if lo > hi {
        for x in panel
            .series
            .iter()
            .flat_map(|s| s.x.iter())
            .filter(|x| x.is_finite())
        {
            lo = lo.min(*x);
            hi = hi.max(*x);
        }
    }
    if lo > hi {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span.is_finite() && span > 1e-12 * lo.abs().max(hi.abs()) && span > 0.0 {
        (lo, hi)
    } else {
        pad(lo, hi, false)
    }
}

#[derive(Debug, Clone, Copy)]
struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

/// Liang–Barsky: the part of segment a→b inside the frame (endpoints kept
/// exactly when inside).
fn clip(a: (f64, f64), b: (f64, f64), f: Frame) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    if !(dx.is_finite() && dy.is_finite()) {
        return None;
    }
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - f.x0),
        (dx, f.x1 - a.0),
        (-dy, a.1 - f.y0),
        (dy, f.y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                if r > t1 {
                    return None;
                }
                t0 = t0.max(r);
            } else {
                if r < t0 {
                    return None;
                }
                t1 = t1.min(r);
            }
        }
    }
    let pa = if t0 == 0.0 {
        a
    } else {
        (a.0 + t0 * dx, a.1 + t0 * dy)
    };
    let pb = if t1 == 1.0 {
        b
    } else {
        (a.0 + t1 * dx, a.1 + t1 * dy)
    };
    Some((pa, pb))
}

fn inside(p: (f64, f64), f: Frame) -> bool {
    p.0 >= f.x0 && p.0 <= f.x1 && p.1 >= f.y0 && p.1 <= f.y1
}

/// The drawable polylines of a series in plot space: broken at non-drawable
/// points, clipped to the frame.
fn polylines(s: &Series, log: bool, f: Frame) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let mut prev: Option<(f64, f64)> = None;
    for (&x, &y) in s.x.iter().zip(&s.y) {
        let p = if x.is_finite() {
            to_plot(y, log).map(|y| (x, y))
        } else {
            None
        };
        match (prev, p) {
            (_, None) => {
                if !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
            }
            (None, Some(p)) => {
                if inside(p, f) {
                    cur.push(p);
                }
            }
            (Some(a), Some(b)) => match clip(a, b, f) {
                None => {
                    if !cur.is_empty() {
                        out.push(std::mem::take(&mut cur));
                    }
                }
                Some((c, d)) => {
                    if cur.last() != Some(&c) {
                        if !cur.is_empty() {
                            out.push(std::mem::take(&mut cur));
                        }
                        cur.push(c);
                    }
                    cur.push(d);
                }
            },
        }
        prev = p;
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Keeps the first, min, max and last point of each of `columns` x buckets
/// when the line is long and monotone in x; otherwise returns it unchanged.
fn decimate(line: Vec<(f64, f64)>, x0: f64, x1: f64, columns: usize) -> Vec<(f64, f64)> {
    let columns = columns.max(1);
    let positive_span = x1 > x0;
    if line.len() <= 4 * columns || !line.windows(2).all(|w| w[0].0 <= w[1].0) || !positive_span {
        return line;
    }
    let scale = columns as f64 / (x1 - x0);
    let bucket = |x: f64| ((x - x0) * scale).floor();
    let mut out = Vec::with_capacity(4 * columns + 4);
    let mut i = 0;
    while i < line.len() {
        let b = bucket(line[i].0);
        let (mut j, mut imin, mut imax) = (i, i, i);
        while j < line.len() && bucket(line[j].0) == b {
            if line[j].1 < line[imin].1 {
                imin = j;
            }
            if line[j].1 > line[imax].1 {
                imax = j;
            }
            j += 1;
        }
        let mut idx = [i, imin, imax, j - 1];
        idx.sort_unstable();
        let mut last = usize::MAX;
        for k in idx {
            if k != last {
                out.push(line[k]);
                last = k;
            }
        }
        i = j;
    }
    out
}

/// A panel ready to draw (plot-space coordinates).
struct Prepared {
    frame: Frame,
    lines: Vec<Vec<Vec<(f64, f64)>>>,
    hlines: Vec<Option<f64>>,
}

fn prepare(panel: &Panel, cell_w: u32) -> Result<Prepared, String> {
    for (k, s) in panel.series.iter().enumerate() {
        if s.x.len() != s.y.len() {
            return Err(format!(
                "series {k} ('{}') has {} x values but {} y values",
                s.label,
                s.x.len(),
                s.y.len()
            ));
        }
    }
    let (x0, x1) = plot_x_range(panel);
    let (y0, y1) = plot_y_range(panel)?;
    let frame = Frame { x0, x1, y0, y1 };
    let lines = panel
        .series
        .iter()
        .map(|s| {
            polylines(s, panel.log_y, frame)
                .into_iter()
                .map(|l| decimate(l, x0, x1, cell_w as usize))
                .collect()
        })
        .collect();
    let hlines = panel
        .hlines
        .iter()
        .map(|(_, h)| to_plot(*h, panel.log_y).filter(|h| *h >= y0 && *h <= y1))
        .collect();
    Ok(Prepared {
        frame,
        lines,
        hlines,
    })
}

// ---------------------------------------------------------------------------
// Tick labels.

/// Labels for linear ticks: the fewest decimals that show every tick exactly
/// (to 1e-6 of the step); scientific for very large or small magnitudes.
struct TickFmt {
    log: bool,
    decimals: usize,
    sci: bool,
    zero_below: f64,
}

impl TickFmt {
    fn new(ticks: &[f64], span: f64, log: bool) -> Self {
        let step = ticks
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .filter(|d| *d > 0.0)
            .fold(f64::INFINITY, f64::min);
        let step = if step.is_finite() {
            step
        } else {
            span.abs().max(f64::MIN_POSITIVE) / 5.0
        };
        let zero_below = step * 1e-9;
        let max_abs = ticks.iter().fold(0.0f64, |m, t| m.max(t.abs()));
        let sci = !log && (max_abs >= 1e5 || (max_abs > 0.0 && max_abs < 1e-3));
        let decimals = if sci {
            let ratio = max_abs / step;
            (ratio.log10().ceil().max(0.0) as usize).min(6)
        } else {
            (0..=10)
                .find(|&d| {
                    let p = 10f64.powi(d as i32);
                    ticks
                        .iter()
                        .all(|t| ((t * p).round() / p - t).abs() <= 1e-6 * step)
                })
                .unwrap_or(10)
        };
        Self {
            log,
            decimals,
            sci,
            zero_below,
        }
    }

    fn format(&self, v: f64) -> String {
        if self.log {
            return log_label(v);
        }
        let v = if v.abs() < self.zero_below { 0.0 } else { v };
        if self.sci {
            if v == 0.0 {
                "0".to_string()
            } else {
                format!("{:.*e}", self.decimals, v)
            }
        } else {
            format!("{:.*}", self.decimals, v)
        }
    }
}

/// Label of a log-axis tick at log10 value `v`.
fn log_label(v: f64) -> String {
    let k = v.round();
    if (v - k).abs() < 1e-9 {
        let k = k as i32;
        if (-4..=5).contains(&k) {
            format!("{:.*}", (-k).max(0) as usize, 10f64.powi(k))
        } else {
            format!("1e{k}")
        }
    } else {
        let val = 10f64.powf(v);
        if (1e-3..1e5).contains(&val) {
            let d = (1 - val.log10().floor() as i32).max(0) as usize;
            format!("{val:.d$}")
        } else {
            format!("{val:.1e}")
        }
    }
}

// ---------------------------------------------------------------------------
// Drawing.

const FONT: &str = "sans-serif";
const TITLE_PX: u32 = 28;
const PANEL_TITLE_PX: u32 = 20;
const TICK_PX: u32 = 16;
const DESC_PX: u32 = 18;
const LEGEND_PX: u32 = 16;
const LEGEND_ROW: i32 = 24;

/// Tableau-10: distinct, colour-blind-friendlier than pure RGB.
const PALETTE: [RGBColor; 10] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x7f, 0x7f, 0x7f),
    RGBColor(0xbc, 0xbd, 0x22),
    RGBColor(0x17, 0xbe, 0xcf),
];

/// Registers the bundled DejaVu Sans as plotters' "sans-serif" (once).
fn register_fonts() -> Result<(), String> {
    static DONE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
            .map_err(|_| "cannot load the bundled DejaVu Sans font".to_string())?;
        plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold())
            .map_err(|_| "cannot load the bundled DejaVu Sans Bold font".to_string())?;
        Ok(())
    })
    .clone()
}

struct Layout {
    width: u32,
    height: u32,
    rows: usize,
    cols: usize,
    cell_w: u32,
}

fn layout(fig: &Figure) -> Layout {
    let n = fig.panels.len().max(1);
    let cols = fig.columns.clamp(1, n);
    let rows = n.div_ceil(cols);
    let cell_w = (1200 / cols as u32).max(560);
    let cell_h = (800 / rows as u32).max(320);
    let title_h = if fig.title.is_empty() { 0 } else { 50 };
    Layout {
        width: cell_w * cols as u32,
        height: cell_h * rows as u32 + title_h,
        rows,
        cols,
        cell_w,
    }
}

/// The bold face (`FontDesc::style` would keep the regular glyphs).
fn bold(px: u32) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FONT), px as f64, FontStyle::Bold)
}

fn legend_font() -> TextStyle<'static> {
    (FONT, LEGEND_PX)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center))
}

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
    lay: &Layout,
    prepared: Vec<Prepared>,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(err)?;
    let body = if fig.title.is_empty() {
        root.clone()
    } else {
        let (_, h) = root.dim_in_pixel();
        let (top, rest) = root.split_vertically(50.min(h));
        top.draw(&Text::new(
            fig.title.clone(),
            ((lay.width / 2) as i32, 25),
            bold(TITLE_PX)
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Center)),
        ))
        .map_err(err)?;
        rest
    };
    let cells = body.split_evenly((lay.rows, lay.cols));
    // One legend width per grid column, so that the plots of a column align.
    let mut legend_w = vec![0u32; lay.cols];
    for (i, panel) in fig.panels.iter().enumerate() {
        let c = i % lay.cols;
        legend_w[c] = legend_w[c].max(legend_width(root, panel, lay.cell_w));
    }
    for (i, ((panel, prep), cell)) in fig.panels.iter().zip(prepared).zip(&cells).enumerate() {
        draw_panel(cell, panel, prep, legend_w[i % lay.cols])?;
    }
    Ok(())
}

struct LegendEntry {
    label: String,
    color: RGBColor,
    dashed: bool,
}

fn hline_color(panel: &Panel, i: usize) -> RGBColor {
    if panel.hlines.len() == panel.series.len() && panel.series.len() > 1 {
        PALETTE[i % PALETTE.len()]
    } else {
        BLACK
    }
}

fn legend_entries(panel: &Panel) -> Vec<LegendEntry> {
    let mut entries: Vec<LegendEntry> = panel
        .series
        .iter()
        .enumerate()
        .map(|(i, s)| LegendEntry {
            label: s.label.clone(),
            color: PALETTE[i % PALETTE.len()],
            dashed: false,
        })
        .collect();
    entries.extend(
        panel
            .hlines
            .iter()
            .enumerate()
            .map(|(i, (l, _))| LegendEntry {
                label: l.clone(),
                color: hline_color(panel, i),
                dashed: true,
            }),
    );
    entries.retain(|e| !e.label.is_empty());
    entries
}

/// Width of a panel's legend column: from its widest label, at most 40 % of
/// the cell; 0 without entries.
fn legend_width<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    cell_w: u32,
) -> u32 {
    let font = legend_font();
    let widest = legend_entries(panel)
        .iter()
        .map(|e| {
            area.estimate_text_size(&e.label, &font)
                .map(|(w, _)| w)
                .unwrap_or(0)
        })
        .max();
    widest.map_or(0, |w| (w + 60).min(cell_w * 2 / 5))
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    prep: Prepared,
    legend_w: u32,
) -> Result<(), String> {
    let (w, h) = area.dim_in_pixel();
    let entries = legend_entries(panel);
    let legend_font = legend_font();
    let text_w = |s: &str| {
        area.estimate_text_size(s, &legend_font)
            .map(|(w, _)| w)
            .unwrap_or(0)
    };
    let legend_w = if entries.is_empty() {
        0
    } else {
        legend_w.min(w * 2 / 5)
    };
    let (plot_area, legend_area) = area.split_horizontally(w.saturating_sub(legend_w));

    let f = prep.frame;
    // Tick labels, computed like plotters' mesh does, to size the y label area.
    let (_, ph) = plot_area.dim_in_pixel();
    let n_y = ((ph / 45) as usize).clamp(3, 10);
    let n_y = if panel.log_y && f.y1 - f.y0 >= 2.0 {
        n_y.min((f.y1 - f.y0).floor() as usize + 1)
    } else {
        n_y
    };
    let n_x = ((plot_area.dim_in_pixel().0 / 90) as usize).clamp(3, 12);
    let y_ticks = RangedCoordf64::from(f.y0..f.y1).key_points(n_y);
    let x_ticks = RangedCoordf64::from(f.x0..f.x1).key_points(n_x);
    let y_fmt = TickFmt::new(&y_ticks, f.y1 - f.y0, panel.log_y);
    let x_fmt = TickFmt::new(&x_ticks, f.x1 - f.x0, false);
    let tick_font = (FONT, TICK_PX).into_font().color(&BLACK);
    let y_tick_w = y_ticks
        .iter()
        .map(|t| {
            plot_area
                .estimate_text_size(&y_fmt.format(*t), &tick_font)
                .map(|(w, _)| w)
                .unwrap_or(0)
        })
        .max()
        .unwrap_or(0);
    let y_area = y_tick_w
        + if panel.y_label.is_empty() {
            14
        } else {
            14 + DESC_PX + 10
        };
    let x_area = TICK_PX
        + 12
        + if panel.x_label.is_empty() {
            0
        } else {
            DESC_PX + 10
        };

    let mut builder = ChartBuilder::on(&plot_area);
    builder
        .margin(8)
        .margin_right(14)
        .x_label_area_size(x_area)
        .y_label_area_size(y_area);
    if !panel.title.is_empty() {
        builder.caption(&panel.title, bold(PANEL_TITLE_PX));
    }
    let mut chart = builder
        .build_cartesian_2d(f.x0..f.x1, f.y0..f.y1)
        .map_err(err)?;
    let xf = |v: &f64| x_fmt.format(*v);
    let yf = |v: &f64| y_fmt.format(*v);
    let mut mesh = chart.configure_mesh();
    mesh.x_labels(n_x)
        .y_labels(n_y)
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .label_style((FONT, TICK_PX))
        .axis_desc_style((FONT, DESC_PX))
        .bold_line_style(RGBColor(0xdd, 0xdd, 0xdd))
        .light_line_style(RGBColor(0xf3, 0xf3, 0xf3));
    if panel.log_y {
        // Light lines between decades would be at linear-in-log positions: omit.
        mesh.max_light_lines(0);
    }
    if !panel.x_label.is_empty() {
        mesh.x_desc(panel.x_label.as_str());
    }
    if !panel.y_label.is_empty() {
        mesh.y_desc(panel.y_label.as_str());
    }
    mesh.draw().map_err(err)?;

    for (i, lines) in prep.lines.into_iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let style = ShapeStyle {
            color: color.to_rgba(),
            filled: false,
            stroke_width: 2,
        };
        for line in lines {
            if line.len() == 1 {
                chart
                    .draw_series(std::iter::once(Circle::new(line[0], 2, color.filled())))
                    .map_err(err)?;
            } else {
                chart
                    .draw_series(std::iter::once(PathElement::new(line, style)))
                    .map_err(err)?;
            }
        }
    }
    for (i, h) in prep.hlines.iter().enumerate() {
        if let Some(h) = *h {
            let style = ShapeStyle {
                color: hline_color(panel, i).to_rgba(),
                filled: false,
                stroke_width: 2,
            };
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(f.x0, h), (f.x1, h)],
                    10,
                    6,
                    style,
                ))
                .map_err(err)?;
        }
    }

    if entries.is_empty() {
        return Ok(());
    }
    // Legend: aligned with the top of the plot frame.
    let top = 8 + if panel.title.is_empty() {
        0
    } else {
        PANEL_TITLE_PX as i32 + 12
    };
    let avail_rows = ((h as i32 - top - 8) / LEGEND_ROW).max(1) as usize;
    let shown = if entries.len() > avail_rows {
        avail_rows.saturating_sub(1)
    } else {
        entries.len()
    };
    let text_room = legend_w.saturating_sub(48);
    for (k, e) in entries.iter().take(shown).enumerate() {
        let y = top + LEGEND_ROW / 2 + k as i32 * LEGEND_ROW;
        let style = ShapeStyle {
            color: e.color.to_rgba(),
            filled: false,
            stroke_width: 2,
        };
        if e.dashed {
            for x in [6, 18, 30] {
                legend_area
                    .draw(&PathElement::new(vec![(x, y), (x + 7, y)], style))
                    .map_err(err)?;
            }
        } else {
            legend_area
                .draw(&PathElement::new(vec![(6, y), (36, y)], style))
                .map_err(err)?;
        }
        let mut label = e.label.clone();
        if text_w(&label) > text_room {
            while label.chars().count() > 1 && text_w(&format!("{label}…")) > text_room {
                label.pop();
            }
            label.push('…');
        }
        legend_area
            .draw(&Text::new(label, (42, y), legend_font.clone()))
            .map_err(err)?;
    }
    if shown < entries.len() {
        let y = top + LEGEND_ROW / 2 + shown as i32 * LEGEND_ROW;
        let more = format!("(+{} more)", entries.len() - shown);
        legend_area
            .draw(&Text::new(more, (6, y), legend_font.clone()))
            .map_err(err)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn temp_dir(name: &str) -> PathBuf {
        crate::testutil::temp_dir("plot", name)
    }

    const PAYLOADS: [f64; 5] = [0.1, 0.25, 0.5, 1.0, 2.0];

    /// Deterministic noise in [-1, 1).
    fn noise(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// The Fig. 5/6 analogue: per payload an estimate panel (true value
    /// dashed, a NaN warm-up, one 1e12 spike) and a log-y window-std panel.
    fn fig56() -> Figure {
        let mut fig =
            Figure::new("Payload estimate and window std (Fig. 5/6 analogue)").with_columns(2);
        let mut seed = 7u64;
        for &m in &PAYLOADS {
            let t: Vec<f64> = (0..3000).map(|i| i as f64 * 1e-3).collect();
            let est: Vec<f64> = t
                .iter()
                .enumerate()
                .map(|(i, &t)| {
                    if t < 0.05 {
                        f64::NAN
                    } else if i == 400 {
                        1e12
                    } else {
                        m + 0.8 * (-t / 0.15).exp() * (25.0 * t).sin() + 0.01 * noise(&mut seed)
                    }
                })
                .collect();
            let std: Vec<f64> = t
                .iter()
                .map(|&t| {
                    if t < 0.05 {
                        f64::NAN
                    } else {
                        0.3 * (-t / 0.25).exp() + 2e-4 * (1.0 + 0.5 * noise(&mut seed))
                    }
                })
                .collect();
            fig.panels.push(
                Panel::new(
                    format!("estimate, payload {m} kg"),
                    "time [s]",
                    "mass estimate [kg]",
                )
                .with_series(Series::new("estimate", t.clone(), est))
                .with_hline(format!("true {m} kg"), m),
            );
            fig.panels.push(
                Panel::new(
                    format!("window std, payload {m} kg"),
                    "time [s]",
                    "window std [kg]",
                )
                .with_series(Series::new("std", t, std))
                .with_log_y(true),
            );
        }
        fig
    }

    /// The Fig. 11/13 analogue: tip angle of five payloads in one panel.
    fn fig11() -> Figure {
        let mut p = Panel::new("Tip angle", "time [s]", "tip angle [rad]");
        for &m in &PAYLOADS {
            let w = 12.0 / (1.0 + m).sqrt();
            let t: Vec<f64> = (0..2000).map(|i| i as f64 * 1e-3).collect();
            let y: Vec<f64> = t
                .iter()
                .map(|&t| 0.5 * (1.0 - (-3.0 * t).exp()) + 0.05 * (-t / 0.6).exp() * (w * t).sin())
                .collect();
            p.series.push(Series::new(format!("payload {m} kg"), t, y));
        }
        Figure::new("").with_panel(p)
    }

    /// The contents of the SVG's `<text>` elements, trimmed.
    fn svg_texts(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| {
                let body = &t[t.find('>')? + 1..];
                Some(body[..body.find("</text>")?].trim().to_string())
            })
            .collect()
    }

    /// The Fig. 15 analogue: five estimates, each with its true value.
    fn fig15() -> Figure {
        let mut p = Panel::new("Payload estimates", "time [s]", "estimate [kg]");
        let mut seed = 3u64;
        for &m in &PAYLOADS {
            let t: Vec<f64> = (0..1500).map(|i| i as f64 * 2e-3).collect();
            let y = t
                .iter()
                .map(|&t| {
                    if t < 0.1 {
                        f64::NAN
                    } else {
                        m * (1.0 - 0.6 * (-t / 0.3).exp()) + 0.01 * noise(&mut seed)
                    }
                })
                .collect();
            p.series
                .push(Series::new(format!("estimate, {m} kg"), t, y));
            p.hlines.push((format!("true {m} kg"), m));
        }
        Figure::new("Fig. 15 analogue").with_panel(p)
    }

    fn png_size(bytes: &[u8]) -> (u32, u32) {
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let be =
            |o: usize| u32::from_be_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
        (be(16), be(20))
    }

    #[test]
    fn renders_2x5_svg_and_png() {
        let dir = temp_dir("grid");
        let fig = fig56();
        let svg = dir.join("sub/fig56.svg");
        let png = dir.join("sub/fig56.png");
        render(&fig, &svg).unwrap();
        render(&fig, &png).unwrap();

        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.len() > 50_000, "svg only {} bytes", text.len());
        assert!(text.starts_with("<svg"));
        assert!(text.contains("Payload estimate and window std (Fig. 5/6 analogue)"));
        for &m in &PAYLOADS {
            assert!(
                text.contains(&format!("estimate, payload {m} kg")),
                "missing title for {m}"
            );
            assert!(text.contains(&format!("window std, payload {m} kg")));
            assert!(
                text.contains(&format!("true {m} kg")),
                "missing legend label for {m}"
            );
        }
        let texts = svg_texts(&text);
        assert!(
            texts.iter().any(|t| t == "estimate") && texts.iter().any(|t| t == "std"),
            "{texts:?}"
        );
        assert!(text.contains("mass estimate [kg]") && text.contains("time [s]"));
        // Log axis decade labels.
        assert!(
            texts.iter().any(|t| t == "0.001"),
            "no decade tick label on the log axes"
        );
        // Decimation keeps the SVG moderate (10 panels × 3000 points).
        assert!(text.len() < 3_000_000, "svg is {} bytes", text.len());

        let bytes = std::fs::read(&png).unwrap();
        assert!(bytes.len() > 50_000, "png only {} bytes", bytes.len());
        assert_eq!(png_size(&bytes), (1200, 5 * 320 + 50));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn single_panel_is_1200x800_and_has_all_legend_labels() {
        let dir = temp_dir("single");
        let fig = fig11();
        let png = dir.join("fig11.png");
        let svg = dir.join("fig11.SVG");
        render(&fig, &png).unwrap();
        render(&fig, &svg).unwrap();
        assert_eq!(png_size(&std::fs::read(&png).unwrap()), (1200, 800));
        let text = std::fs::read_to_string(&svg).unwrap();
        for &m in &PAYLOADS {
            assert!(text.contains(&format!("payload {m} kg")));
        }
        // Five distinct colours for the five series.
        for c in &PALETTE[..5] {
            let hex = format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
            assert!(text.contains(&hex), "colour {hex} missing");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn nan_inf_and_outlier_are_handled() {
        let x: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
        let mut y: Vec<f64> = x.iter().map(|x| 1.0 + 0.5 * x.sin()).collect();
        y[10] = f64::NAN;
        y[11] = f64::INFINITY;
        y[50] = 1e12;
        y[120] = f64::NEG_INFINITY;
        let mut xs = x.clone();
        xs[150] = f64::NAN;
        let panel = Panel::new("spiky", "t", "y")
            .with_series(Series::new("s", xs, y.clone()))
            .with_hline("ref", 1.2);
        let (lo, hi) = auto_y_range(&panel);
        let finite: Vec<f64> = y
            .iter()
            .copied()
            .filter(|v| v.is_finite() && *v < 1e3)
            .collect();
        let dmin = finite.iter().copied().fold(f64::INFINITY, f64::min);
        let dmax = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!(hi < 10.0, "outlier not excluded: hi = {hi}");
        assert!(
            lo <= dmin && hi >= dmax,
            "range ({lo}, {hi}) misses data [{dmin}, {dmax}]"
        );

        // The line is broken at the non-finite points and cut where it leaves
        // the range for the spike.
        let f = Frame {
            x0: 0.0,
            x1: 2.0,
            y0: lo,
            y1: hi,
        };
        let lines = polylines(&panel.series[0], false, f);
        assert!(lines.len() >= 5, "{} polylines", lines.len());
        for l in &lines {
            assert!(l.iter().all(|p| inside(
                *p,
                Frame {
                    y0: lo - 1e-9,
                    y1: hi + 1e-9,
                    ..f
                }
            )));
        }

        let dir = temp_dir("spiky");
        let fig = Figure::new("spiky")
            .with_panel(panel.clone())
            .with_panel(panel.with_log_y(true));
        render(&fig, &dir.join("spiky.svg")).unwrap();
        render(&fig, &dir.join("spiky.png")).unwrap();
        assert!(std::fs::metadata(dir.join("spiky.png")).unwrap().len() > 5_000);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn smooth_data_is_not_clipped() {
        let x: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
        let y: Vec<f64> = x.iter().map(|x| x.sin()).collect();
        let (lo, hi) =
            auto_y_range(&Panel::new("", "", "").with_series(Series::new("", x.clone(), y)));
        assert!(
            lo < -1.0 && hi > 1.0 && lo > -1.2 && hi < 1.2,
            "({lo}, {hi})"
        );
        let ramp: Vec<f64> = x.iter().map(|x| 3.0 * x).collect();
        let (lo, hi) = auto_y_range(&Panel::new("", "", "").with_series(Series::new("", x, ramp)));
        assert!(lo < 0.0 && hi > 29.97, "({lo}, {hi})");
    }

    #[test]
    fn log_range_and_labels() {
        let x: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let y: Vec<f64> = x.iter().map(|i| 10f64.powf(-i / 20.0)).collect();
        let mut with_bad = y.clone();
        with_bad[3] = 0.0;
        with_bad[4] = -1.0;
        let p = Panel::new("", "", "")
            .with_series(Series::new("", x, with_bad))
            .with_log_y(true);
        let (lo, hi) = auto_y_range(&p);
        assert!(
            lo > 0.0 && lo < y[99] && hi > 1.0 && hi < 2.0,
            "({lo}, {hi})"
        );
        assert_eq!(log_label(-3.0), "0.001");
        assert_eq!(log_label(0.0), "1");
        assert_eq!(log_label(2.0), "100");
        assert_eq!(log_label(-6.0), "1e-6");
        assert_eq!(log_label(-4.0), "0.0001");
        assert_eq!(log_label(0.5), "3.2");
        let fmt = TickFmt::new(&[0.0, 0.25, 0.5, 0.75], 1.0, false);
        assert_eq!(fmt.format(0.25), "0.25");
        let fmt = TickFmt::new(&[0.0, 2e-5, 4e-5], 5e-5, false);
        assert_eq!(fmt.format(2e-5), "2.0e-5");
    }

    #[test]
    fn bad_extension_and_bad_input_error_with_the_path() {
        let dir = temp_dir("bad");
        let fig = fig11();
        for name in ["fig.pdf", "fig", "fig.svg.txt"] {
            let path = dir.join(name);
            let e = render(&fig, &path).unwrap_err();
            assert!(e.contains(&path.display().to_string()), "{e}");
            assert!(!path.exists());
        }
        let e = render(&fig, &dir.join("fig.jpeg")).unwrap_err();
        assert!(e.contains("'.jpeg'") && e.contains("fig.jpeg"), "{e}");

        let mut bad = fig11();
        bad.panels[0].series[1].y.pop();
        let path = dir.join("mismatch.png");
        let e = render(&bad, &path).unwrap_err();
        assert!(
            e.contains(&path.display().to_string()) && e.contains("series 1"),
            "{e}"
        );

        let bad = Figure::new("").with_panel(
            Panel::new("p", "", "")
                .with_log_y(true)
                .with_y_range(0.0, 1.0),
        );
        let path = dir.join("range.svg");
        let e = render(&bad, &path).unwrap_err();
        assert!(
            e.contains(&path.display().to_string()) && e.contains("y_range"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn empty_series_panels_and_figures_render() {
        let dir = temp_dir("empty");
        let fig = Figure::new("empty things")
            .with_columns(3)
            .with_panel(Panel::new("no series", "x", "y"))
            .with_panel(
                Panel::new("empty series", "x", "y").with_series(Series::new(
                    "nothing",
                    vec![],
                    vec![],
                )),
            )
            .with_panel(
                Panel::new("all NaN + const", "x", "y")
                    .with_series(Series::new("nan", vec![f64::NAN; 3], vec![1.0; 3]))
                    .with_series(Series::new("const", vec![1.0, 2.0], vec![5.0, 5.0]))
                    .with_series(Series::new(
                        "dot",
                        vec![1.0, 1.5, 2.0],
                        vec![f64::NAN, 5.5, f64::NAN],
                    ))
                    .with_hline("h", 4.0),
            )
            .with_panel(
                Panel::new("fixed range", "", "")
                    .with_y_range(-1.0, 1.0)
                    .with_hline("outside", 5.0),
            );
        for name in ["e.svg", "e.png"] {
            render(&fig, &dir.join(name)).unwrap();
            assert!(std::fs::metadata(dir.join(name)).unwrap().len() > 1000);
        }
        render(&Figure::default(), &dir.join("blank.png")).unwrap();
        assert_eq!(
            png_size(&std::fs::read(dir.join("blank.png")).unwrap()),
            (1200, 800)
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn clipping_and_decimation() {
        let f = Frame {
            x0: 0.0,
            x1: 1.0,
            y0: 0.0,
            y1: 1.0,
        };
        assert_eq!(
            clip((0.5, 0.5), (0.6, 0.7), f),
            Some(((0.5, 0.5), (0.6, 0.7)))
        );
        let (a, b) = clip((0.0, 0.5), (1.0, 1.5), f).unwrap();
        assert_eq!(a, (0.0, 0.5));
        assert!((b.0 - 0.5).abs() < 1e-12 && (b.1 - 1.0).abs() < 1e-12);
        assert_eq!(clip((2.0, 2.0), (3.0, 3.0), f), None);

        let line: Vec<(f64, f64)> = (0..100_000)
            .map(|i| (i as f64 / 1e5, ((i * 7919) % 1000) as f64))
            .collect();
        let d = decimate(line.clone(), 0.0, 1.0, 500);
        assert!(d.len() <= 4 * 500 + 4 && d.len() > 500, "{}", d.len());
        assert_eq!(d.first(), line.first());
        assert_eq!(d.last(), line.last());
        let max = d.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        assert_eq!(max, 999.0);
    }

    /// Writes the example figures for a visual check:
    /// `cargo test -p flexid-host plot::tests::write_examples -- --ignored`
    /// (to `$PLOT_EXAMPLE_DIR`, default /tmp).
    #[test]
    #[ignore]
    fn write_examples() {
        let dir =
            PathBuf::from(std::env::var("PLOT_EXAMPLE_DIR").unwrap_or_else(|_| "/tmp".into()));
        render(&fig56(), &dir.join("plot-example.png")).unwrap();
        render(&fig56(), &dir.join("plot-example.svg")).unwrap();
        render(&fig11(), &dir.join("plot-example-fig11.png")).unwrap();
        render(&fig15(), &dir.join("plot-example-fig15.png")).unwrap();
        assert!(dir.join("plot-example.png").exists());
    }
}
