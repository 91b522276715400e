//! A small SVG line-plot writer for the paper's figure layouts, and PNG rendering via resvg.
//!
//! Panels are stacked vertically; each has its own axes, ticks, legend, marker lines, and
//! (for drawings of the arm) segments and dots in data coordinates.

use std::fmt::Write;

/// Line style of a series.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Style {
    /// A continuous line.
    Solid,
    /// Round dots.
    Dotted,
    /// Dashes.
    Dashed,
}

/// One plotted series.
pub struct Series {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates (non-finite values break the line).
    pub y: Vec<f64>,
    /// Line style.
    pub style: Style,
    /// SVG colour.
    pub color: &'static str,
}

/// One panel (axes) of a figure.
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// Label of the x axis.
    pub xlabel: String,
    /// Label of the y axis.
    pub ylabel: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Vertical marker lines (e.g. the end of the trajectory).
    pub vlines: Vec<f64>,
    /// Keep x and y to the same scale (for drawings of the arm).
    pub equal_aspect: bool,
    /// Extra line segments drawn in data coordinates: (x0, y0, x1, y1, width, color).
    pub segments: Vec<(f64, f64, f64, f64, f64, &'static str)>,
    /// Circles in data coordinates: (x, y, radius in px, color).
    pub dots: Vec<(f64, f64, f64, &'static str)>,
}

impl Panel {
    /// An empty panel.
    pub fn new(title: &str, xlabel: &str, ylabel: &str) -> Panel {
        Panel {
            title: title.into(),
            xlabel: xlabel.into(),
            ylabel: ylabel.into(),
            series: Vec::new(),
            vlines: Vec::new(),
            equal_aspect: false,
            segments: Vec::new(),
            dots: Vec::new(),
        }
    }
    /// Adds a series.
    pub fn line(mut self, label: &str, x: &[f64], y: &[f64], style: Style, color: &'static str) -> Panel {
        self.series.push(Series { label: label.into(), x: x.to_vec(), y: y.to_vec(), style, color });
        self
    }
}

fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    let span = (hi - lo).max(1e-12);
    let raw = span / target as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step =
        [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|m| m * mag).find(|s| span / s <= target as f64).unwrap_or(10.0 * mag);
    let start = (lo / step).ceil() * step;
    let mut t = Vec::new();
    let mut v = start;
    while v <= hi + 1e-9 * step {
        t.push(if v.abs() < 1e-12 * step { 0.0 } else { v });
        v += step;
    }
    t
}

fn fmt_tick(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// Renders panels stacked vertically into one SVG document.
pub fn svg(title: &str, panels: &[Panel], width: f64, panel_height: f64) -> String {
    let (ml, mr, mt, mb) = (80.0, 20.0, 40.0, 55.0);
    let head = 30.0;
    let height = head + panel_height * panels.len() as f64;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="DejaVu Sans, Arial, sans-serif">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ =
        writeln!(s, r#"<text x="{}" y="20" font-size="15" text-anchor="middle">{}</text>"#, width / 2.0, esc(title));
    for (pi, p) in panels.iter().enumerate() {
        let y0 = head + pi as f64 * panel_height;
        let (px0, px1, py0, py1) = (ml, width - mr, y0 + mt, y0 + panel_height - mb);
        let mut xs: Vec<f64> = p.series.iter().flat_map(|s| s.x.iter().copied()).collect();
        let mut ys: Vec<f64> = p.series.iter().flat_map(|s| s.y.iter().copied()).collect();
        for &(a, b, c, d, _, _) in &p.segments {
            xs.extend([a, c]);
            ys.extend([b, d]);
        }
        let fin = |v: &Vec<f64>| {
            v.iter()
                .copied()
                .filter(|x| x.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)))
        };
        let (mut xl, mut xh) = fin(&xs);
        let (mut yl, mut yh) = fin(&ys);
        if !xl.is_finite() {
            (xl, xh, yl, yh) = (0.0, 1.0, 0.0, 1.0);
        }
        if yh - yl < 1e-12 {
            yl -= 1.0;
            yh += 1.0;
        }
        let pad = 0.05 * (yh - yl);
        yl -= pad;
        yh += pad;
        if p.equal_aspect {
            let pad_x = 0.05 * (xh - xl);
            xl -= pad_x;
            xh += pad_x;
            let sx = (xh - xl) / (px1 - px0);
            let sy = (yh - yl) / (py1 - py0);
            if sx > sy {
                let c = 0.5 * (yl + yh);
                let half = 0.5 * sx * (py1 - py0);
                (yl, yh) = (c - half, c + half);
            } else {
                let c = 0.5 * (xl + xh);
                let half = 0.5 * sy * (px1 - px0);
                (xl, xh) = (c - half, c + half);
            }
        }
        let X = |x: f64| px0 + (x - xl) / (xh - xl) * (px1 - px0);
        let Y = |y: f64| py1 - (y - yl) / (yh - yl) * (py1 - py0);
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" font-size="13" text-anchor="middle">{}</text>"#,
            (px0 + px1) / 2.0,
            y0 + 25.0,
            esc(&p.title)
        );
        for t in nice_ticks(xl, xh, 8) {
            let x = X(t);
            let _ = writeln!(
                s,
                r##"<line x1="{x:.2}" y1="{py0:.2}" x2="{x:.2}" y2="{py1:.2}" stroke="#e4e4e4"/><text x="{x:.2}" y="{:.2}" font-size="11" text-anchor="middle">{}</text>"##,
                py1 + 15.0,
                fmt_tick(t)
            );
        }
        for t in nice_ticks(yl, yh, 6) {
            let y = Y(t);
            let _ = writeln!(
                s,
                r##"<line x1="{px0:.2}" y1="{y:.2}" x2="{px1:.2}" y2="{y:.2}" stroke="#e4e4e4"/><text x="{:.2}" y="{:.2}" font-size="11" text-anchor="end">{}</text>"##,
                px0 - 5.0,
                y + 4.0,
                fmt_tick(t)
            );
        }
        if yl < 0.0 && yh > 0.0 {
            let y = Y(0.0);
            let _ = writeln!(s, r##"<line x1="{px0:.2}" y1="{y:.2}" x2="{px1:.2}" y2="{y:.2}" stroke="#999"/>"##);
        }
        let _ = writeln!(
            s,
            r#"<rect x="{px0}" y="{py0}" width="{}" height="{}" fill="none" stroke="black"/>"#,
            px1 - px0,
            py1 - py0
        );
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" font-size="12" text-anchor="middle">{}</text>"#,
            (px0 + px1) / 2.0,
            py1 + 35.0,
            esc(&p.xlabel)
        );
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" font-size="12" text-anchor="middle" transform="rotate(-90 {} {})">{}</text>"#,
            px0 - 55.0,
            (py0 + py1) / 2.0,
            px0 - 55.0,
            (py0 + py1) / 2.0,
            esc(&p.ylabel)
        );
        for &v in &p.vlines {
            if v >= xl && v <= xh {
                let x = X(v);
                let _ = writeln!(
                    s,
                    r##"<line x1="{x:.2}" y1="{py0:.2}" x2="{x:.2}" y2="{py1:.2}" stroke="#888" stroke-dasharray="6 4"/>"##
                );
            }
        }
        for &(a, b, c, d, w, col) in &p.segments {
            let _ = writeln!(
                s,
                r#"<line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}" stroke="{col}" stroke-width="{w}" stroke-linecap="round"/>"#,
                X(a),
                Y(b),
                X(c),
                Y(d)
            );
        }
        for &(a, b, r, col) in &p.dots {
            let _ = writeln!(s, r#"<circle cx="{:.2}" cy="{:.2}" r="{r}" fill="{col}"/>"#, X(a), Y(b));
        }
        for (si, se) in p.series.iter().enumerate() {
            let mut d = String::new();
            let mut pen = false;
            for (&x, &y) in se.x.iter().zip(&se.y) {
                if !(x.is_finite() && y.is_finite()) {
                    pen = false;
                    continue;
                }
                let _ = write!(d, "{}{:.2},{:.2} ", if pen { "L" } else { "M" }, X(x), Y(y));
                pen = true;
            }
            let dash = match se.style {
                Style::Solid => "",
                Style::Dotted => r#" stroke-dasharray="1.5 3" stroke-linecap="round""#,
                Style::Dashed => r#" stroke-dasharray="7 4""#,
            };
            let w = if se.style == Style::Dotted { 2.0 } else { 1.5 };
            let _ = writeln!(s, r#"<path d="{d}" fill="none" stroke="{}" stroke-width="{w}"{dash}/>"#, se.color);
            if !se.label.is_empty() {
                let ly = py0 + 16.0 + 16.0 * si as f64;
                let lx = px1 - 170.0;
                let _ = writeln!(
                    s,
                    r#"<line x1="{lx}" y1="{}" x2="{}" y2="{}" stroke="{}" stroke-width="{w}"{dash}/><text x="{}" y="{}" font-size="11">{}</text>"#,
                    ly - 4.0,
                    lx + 30.0,
                    ly - 4.0,
                    se.color,
                    lx + 36.0,
                    ly,
                    esc(&se.label)
                );
            }
        }
    }
    s.push_str("</svg>\n");
    s
}

fn esc(t: &str) -> String {
    t.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Why an SVG document could not be rendered to PNG.
#[derive(Debug, thiserror::Error)]
#[error("rendering a figure to PNG: {0}")]
pub struct PngError(String);

/// The renderer's options with the system fonts loaded once per process.
fn options() -> &'static resvg::usvg::Options<'static> {
    static OPTIONS: std::sync::OnceLock<resvg::usvg::Options<'static>> = std::sync::OnceLock::new();
    OPTIONS.get_or_init(|| {
        let mut opt = resvg::usvg::Options::default();
        opt.fontdb_mut().load_system_fonts();
        opt
    })
}

/// Renders an SVG document at `scale` to a pixmap: `(width, height, RGBA bytes)` (premultiplied
/// alpha; the figures are drawn on an opaque white background).
pub fn rgba(svg_text: &str, scale: f32) -> Result<(u32, u32, Vec<u8>), PngError> {
    use resvg::{tiny_skia, usvg};
    let tree = usvg::Tree::from_str(svg_text, options()).map_err(|e| PngError(e.to_string()))?;
    let size = tree.size().to_int_size();
    let (w, h) = ((size.width() as f32 * scale) as u32, (size.height() as f32 * scale) as u32);
    let mut pixmap = tiny_skia::Pixmap::new(w, h).ok_or_else(|| PngError("empty figure".into()))?;
    resvg::render(&tree, tiny_skia::Transform::from_scale(scale, scale), &mut pixmap.as_mut());
    Ok((w, h, pixmap.take()))
}

/// Renders an SVG document to PNG bytes at 1.5x (labels use the system's fonts where present).
pub fn png(svg_text: &str) -> Result<Vec<u8>, PngError> {
    use resvg::{tiny_skia, usvg};
    let tree = usvg::Tree::from_str(svg_text, options()).map_err(|e| PngError(e.to_string()))?;
    let size = tree.size().to_int_size();
    let scale = 1.5;
    let mut pixmap =
        tiny_skia::Pixmap::new((size.width() as f32 * scale) as u32, (size.height() as f32 * scale) as u32)
            .ok_or_else(|| PngError("empty figure".into()))?;
    resvg::render(&tree, tiny_skia::Transform::from_scale(scale, scale), &mut pixmap.as_mut());
    pixmap.encode_png().map_err(|e| PngError(e.to_string()))
}
