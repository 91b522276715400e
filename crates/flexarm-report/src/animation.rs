//! An animation of the arm following its path: the chain of body origins drawn at the recorded
//! states with the fictitious-joint deflections magnified by a factor `K` (`x = [q; K delta]`),
//! the desired and actual end-point traces, the end point and a time stamp. As an animated SVG
//! (SMIL, opens in any browser) and as single frames (SVG, for rasterising and for tests).
//!
//! The picture is a projection of the base frame onto two of its axes (`x`-`y` for a planar task
//! space, otherwise the two along which the drawing extends most), with equal scales.

use flexarm_dynamics::{self as dy, Data};
use flexarm_model::{CoordKind, Model, TaskSpace};
use flexarm_sim::Trace;
use nalgebra::{DVector, Vector3};
use std::fmt::Write as _;

/// One frame: the drawn chain and the end points, in base-frame coordinates.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Time of the recorded sample (s).
    pub t: f64,
    /// Sample index in the trace.
    pub k: usize,
    /// Body-frame origins in chain order, then the end point, at `[q; K delta]`.
    pub chain: Vec<Vector3<f64>>,
    /// Whether each body's joint is fictitious (one per body, chain order).
    pub fictitious: Vec<bool>,
    /// The actual end point (forward kinematics at the recorded state, no magnification).
    pub end: Vector3<f64>,
    /// The desired end point (the recorded `p^d` in its position coordinates).
    pub desired: Vector3<f64>,
}

/// The frames of a run and the picture's projection.
#[derive(Clone, Debug)]
pub struct Animation {
    /// The frames, `fps` per simulated second.
    pub frames: Vec<Frame>,
    /// Frames per second of simulated time (the animation plays in real time).
    pub fps: f64,
    /// The magnification of the deflections.
    pub exaggerate: f64,
    /// The base-frame axes drawn horizontally and vertically (0 = x, 1 = y, 2 = z).
    pub axes: [usize; 2],
    /// The actual end-point path over the whole run.
    pub actual_path: Vec<Vector3<f64>>,
    /// The desired end-point path over the whole run.
    pub desired_path: Vec<Vector3<f64>>,
    /// Title line.
    pub title: String,
    /// Picture size in px.
    pub size: (f64, f64),
    // Pixel map: px = ox + (a - lo_a) s, py = oy - (b - lo_b) s.
    lo: (f64, f64),
    scale: f64,
    origin: (f64, f64),
}

const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];

/// Positions of the body origins and the end point at `x`.
fn chain_at(model: &Model, data: &mut Data<f64>, x: &DVector<f64>) -> Vec<Vector3<f64>> {
    dy::forward_kinematics(model, data, x);
    let mut c: Vec<Vector3<f64>> = data.p_world.clone();
    c.push(data.end_pos);
    c
}

impl Animation {
    /// The frames of `tr` (a run of `model`) at `fps` frames per simulated second.
    ///
    /// `exaggerate`: the magnification `K` of the deflections; `None` picks the 1-2-5 number that
    /// makes the largest end-point displacement due to the deflections about 10 % of the arm's
    /// reach (1 for a rigid arm, never below 1). `axes`: the drawn plane, `None` to choose.
    pub fn new(model: &Model, tr: &Trace, fps: f64, exaggerate: Option<f64>, axes: Option<[usize; 2]>) -> Animation {
        let (n, m, nv) = (tr.n, tr.m, tr.n + tr.m);
        let mut data = Data::<f64>::new(model);
        let state = |k: usize| DVector::from_column_slice(&tr.x[k * nv..(k + 1) * nv]);
        let np = flexarm_sim::metrics::task_position_dims(model.task_space()).min(tr.dim);
        let ks: Vec<usize> = if tr.is_empty() {
            Vec::new()
        } else {
            let t_end = tr.t[tr.len() - 1];
            let count = ((t_end * fps).floor() as usize).max(1);
            (0..=count).map(|i| (((i as f64 / fps) / tr.T).round() as usize).min(tr.len() - 1)).collect()
        };
        // The magnification: compare the end point with and without the deflections.
        let K = exaggerate.unwrap_or_else(|| {
            if m == 0 {
                return 1.0;
            }
            let (mut offset, mut reach) = (0.0f64, 0.0f64);
            for &k in &ks {
                let x = state(k);
                let mut rigid = x.clone();
                for j in 0..m {
                    rigid[n + j] = 0.0;
                }
                let a = chain_at(model, &mut data, &x);
                let b = chain_at(model, &mut data, &rigid);
                offset = offset.max((a[a.len() - 1] - b[b.len() - 1]).norm());
                reach = reach.max((a[a.len() - 1] - a[0]).norm());
            }
            if offset > 1e-12 { round_125(0.1 * reach / offset).max(1.0) } else { 1.0 }
        });
        let fictitious: Vec<bool> = model.bodies().iter().map(|b| b.coord_kind == CoordKind::Fictitious).collect();
        let desired_of = |k: usize, end: &Vector3<f64>| {
            let mut d = *end;
            for i in 0..np {
                d[i] = tr.pd[k * tr.dim + i];
            }
            d
        };
        let mut actual_path = Vec::with_capacity(tr.len());
        let mut desired_path = Vec::with_capacity(tr.len());
        for k in 0..tr.len() {
            let c = chain_at(model, &mut data, &state(k));
            let e = c[c.len() - 1];
            actual_path.push(e);
            desired_path.push(desired_of(k, &e));
        }
        let frames: Vec<Frame> = ks
            .iter()
            .map(|&k| {
                let x = state(k);
                let mut xs = x.clone();
                for j in 0..m {
                    xs[n + j] *= K;
                }
                let chain = chain_at(model, &mut data, &xs);
                let end = actual_path[k];
                Frame { t: tr.t[k], k, chain, fictitious: fictitious.clone(), end, desired: desired_path[k] }
            })
            .collect();
        // The plane: x-y for planar tasks, else the two axes of largest extent.
        let all: Vec<&Vector3<f64>> =
            frames.iter().flat_map(|f| f.chain.iter()).chain(actual_path.iter()).chain(desired_path.iter()).collect();
        let extent = |a: usize| {
            let (lo, hi) = all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| (l.min(p[a]), h.max(p[a])));
            if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) }
        };
        let axes = axes.unwrap_or_else(|| match model.task_space() {
            TaskSpace::PlanarXY | TaskSpace::PlanarXYTheta => [0, 1],
            _ => {
                let mut by: Vec<usize> = vec![0, 1, 2];
                by.sort_by(|&a, &b| {
                    let (la, ha) = extent(a);
                    let (lb, hb) = extent(b);
                    (hb - lb).total_cmp(&(ha - la))
                });
                let (a, b) = (by[0].min(by[1]), by[0].max(by[1]));
                [a, b]
            }
        });
        let (w, h) = (720.0, 560.0);
        let (ml, mr, mt, mb) = (40.0, 40.0, 50.0, 50.0);
        let (mut la, mut ha) = extent(axes[0]);
        let (mut lb, mut hb) = extent(axes[1]);
        let pad = 0.05 * (ha - la).max(hb - lb).max(1e-3);
        la -= pad;
        ha += pad;
        lb -= pad;
        hb += pad;
        let scale = ((w - ml - mr) / (ha - la)).min((h - mt - mb) / (hb - lb));
        // Centre the drawing.
        let ox = ml + 0.5 * ((w - ml - mr) - (ha - la) * scale);
        let oy = h - mb - 0.5 * ((h - mt - mb) - (hb - lb) * scale);
        let title = format!(
            "{} on {}: deflections x{} ({}-{} plane)",
            tr.controller,
            tr.plant,
            fmt_k(K),
            AXIS_NAMES[axes[0]],
            AXIS_NAMES[axes[1]]
        );
        Animation {
            frames,
            fps,
            exaggerate: K,
            axes,
            actual_path,
            desired_path,
            title,
            size: (w, h),
            lo: (la, lb),
            scale,
            origin: (ox, oy),
        }
    }

    /// Pixel coordinates of a base-frame point.
    pub fn to_pixel(&self, p: &Vector3<f64>) -> (f64, f64) {
        let (a, b) = (p[self.axes[0]], p[self.axes[1]]);
        (self.origin.0 + (a - self.lo.0) * self.scale, self.origin.1 - (b - self.lo.1) * self.scale)
    }

    /// The drawn-plane coordinates (m) of a pixel: the inverse of [`Animation::to_pixel`].
    pub fn from_pixel(&self, px: f64, py: f64) -> (f64, f64) {
        ((px - self.origin.0) / self.scale + self.lo.0, (self.origin.1 - py) / self.scale + self.lo.1)
    }

    fn path_d(&self, path: &[Vector3<f64>]) -> String {
        let mut d = String::new();
        let mut pen = false;
        for p in path {
            let (x, y) = self.to_pixel(p);
            if !(x.is_finite() && y.is_finite()) {
                pen = false;
                continue;
            }
            let _ = write!(d, "{}{x:.2},{y:.2} ", if pen { "L" } else { "M" });
            pen = true;
        }
        d
    }

    fn points(&self, f: &Frame) -> String {
        let mut s = String::new();
        for p in &f.chain {
            let (x, y) = self.to_pixel(p);
            let _ = write!(s, "{x:.2},{y:.2} ");
        }
        s.trim_end().to_string()
    }

    fn header(&self, s: &mut String, extra: &str) {
        let (w, h) = self.size;
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, Arial, sans-serif" data-axes="{}{}" data-exaggerate="{}"{extra}>"#,
            AXIS_NAMES[self.axes[0]], AXIS_NAMES[self.axes[1]], self.exaggerate
        );
        let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
        let _ = writeln!(
            s,
            r#"<text x="{}" y="22" font-size="15" text-anchor="middle">{}</text>"#,
            w / 2.0,
            esc(&self.title)
        );
        // A scale bar of a 1-2-5 length near a fifth of the width.
        let bar = round_125(0.2 * (w - 80.0) / self.scale);
        let px = bar * self.scale;
        let _ = writeln!(
            s,
            r#"<line x1="40" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="black" stroke-width="2"/><text x="40" y="{:.1}" font-size="11">{} m</text>"#,
            40.0 + px,
            h - 26.0,
            fmt_k(bar),
            y = h - 20.0
        );
        let _ = writeln!(
            s,
            "<path d=\"{}\" fill=\"none\" stroke=\"#b22222\" stroke-width=\"1.5\" stroke-dasharray=\"6 4\"/>",
            self.path_d(&self.desired_path)
        );
        let _ = writeln!(
            s,
            "<path d=\"{}\" fill=\"none\" stroke=\"#1f4e9c\" stroke-width=\"1\"/>",
            self.path_d(&self.actual_path)
        );
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" text-anchor=\"end\">dashed red: desired end point; blue: actual; grey: the arm (open circles: fictitious joints)</text>",
            w - 10.0,
            h - 8.0
        );
    }

    /// One frame as a static SVG document. The end point is the circle `id="end"`, the desired
    /// point `id="desired"`, the arm the polyline `id="arm"`; the root's `data-t` is the time.
    pub fn frame_svg(&self, i: usize) -> String {
        let f = &self.frames[i];
        let mut s = String::new();
        self.header(&mut s, &format!(r#" data-t="{}" data-k="{}""#, f.t, f.k));
        let _ = writeln!(
            s,
            "<polyline id=\"arm\" points=\"{}\" fill=\"none\" stroke=\"#555\" stroke-width=\"4\" stroke-linejoin=\"round\" stroke-linecap=\"round\"/>",
            self.points(f)
        );
        for (j, p) in f.chain.iter().take(f.fictitious.len()).enumerate() {
            let (x, y) = self.to_pixel(p);
            let fill = if f.fictitious[j] { "white" } else { "#555" };
            let _ = writeln!(s, "<circle cx=\"{x:.2}\" cy=\"{y:.2}\" r=\"4\" fill=\"{fill}\" stroke=\"#333\"/>");
        }
        let (dx, dy) = self.to_pixel(&f.desired);
        let _ = writeln!(
            s,
            "<circle id=\"desired\" cx=\"{dx:.3}\" cy=\"{dy:.3}\" r=\"5\" fill=\"none\" stroke=\"#b22222\" stroke-width=\"2\"/>"
        );
        let (ex, ey) = self.to_pixel(&f.end);
        let _ = writeln!(s, "<circle id=\"end\" cx=\"{ex:.3}\" cy=\"{ey:.3}\" r=\"3.5\" fill=\"#1f4e9c\"/>");
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="44" font-size="14" text-anchor="end">t = {:.2} s</text>"#,
            self.size.0 - 12.0,
            f.t
        );
        s.push_str("</svg>\n");
        s
    }

    /// The whole run as one animated SVG (SMIL), looping, in real time.
    pub fn animated_svg(&self) -> String {
        let mut s = String::new();
        self.header(&mut s, "");
        let nf = self.frames.len().max(1);
        let dur = nf as f64 / self.fps;
        let anim = |attr: &str, values: &str| {
            format!(
                r#"<animate attributeName="{attr}" dur="{dur:.4}s" repeatCount="indefinite" calcMode="discrete" values="{values}"/>"#
            )
        };
        let Some(first) = self.frames.first() else {
            s.push_str("</svg>\n");
            return s;
        };
        let pts: Vec<String> = self.frames.iter().map(|f| self.points(f)).collect();
        let _ = writeln!(
            s,
            "<polyline points=\"{}\" fill=\"none\" stroke=\"#555\" stroke-width=\"4\" stroke-linejoin=\"round\" stroke-linecap=\"round\">{}</polyline>",
            pts[0],
            anim("points", &pts.join(";"))
        );
        let circle = |s: &mut String, get: &dyn Fn(&Frame) -> Vector3<f64>, attrs: &str| {
            let xy: Vec<(f64, f64)> = self.frames.iter().map(|f| self.to_pixel(&get(f))).collect();
            let cx: Vec<String> = xy.iter().map(|p| format!("{:.2}", p.0)).collect();
            let cy: Vec<String> = xy.iter().map(|p| format!("{:.2}", p.1)).collect();
            let _ = writeln!(
                s,
                "<circle cx=\"{}\" cy=\"{}\" {attrs}>{}{}</circle>",
                cx[0],
                cy[0],
                anim("cx", &cx.join(";")),
                anim("cy", &cy.join(";"))
            );
        };
        for j in 0..first.fictitious.len() {
            let fill = if first.fictitious[j] { "white" } else { "#555" };
            circle(&mut s, &|f: &Frame| f.chain[j], &format!("r=\"4\" fill=\"{fill}\" stroke=\"#333\""));
        }
        circle(&mut s, &|f: &Frame| f.desired, "r=\"5\" fill=\"none\" stroke=\"#b22222\" stroke-width=\"2\"");
        circle(&mut s, &|f: &Frame| f.end, "r=\"3.5\" fill=\"#1f4e9c\"");
        // The time stamp: one text per frame, visible during its interval.
        for (i, f) in self.frames.iter().enumerate() {
            let (a, b) = (i as f64 / nf as f64, (i + 1) as f64 / nf as f64);
            let (values, times) = if i == 0 {
                ("visible;hidden".to_string(), format!("0;{b:.6}"))
            } else if i + 1 == nf {
                ("hidden;visible".to_string(), format!("0;{a:.6}"))
            } else {
                ("hidden;visible;hidden".to_string(), format!("0;{a:.6};{b:.6}"))
            };
            let _ = writeln!(
                s,
                r#"<text x="{:.1}" y="44" font-size="14" text-anchor="end" visibility="hidden">t = {:.2} s<animate attributeName="visibility" dur="{dur:.4}s" repeatCount="indefinite" calcMode="discrete" values="{values}" keyTimes="{times}"/></text>"#,
                self.size.0 - 12.0,
                f.t
            );
        }
        s.push_str("</svg>\n");
        s
    }
}

/// A 1-2-5 number at most `v` (1 for a non-positive or non-finite `v`).
fn round_125(v: f64) -> f64 {
    if !(v > 0.0) || !v.is_finite() {
        return 1.0;
    }
    let mag = 10f64.powf(v.log10().floor());
    [5.0, 2.0, 1.0].iter().map(|m| m * mag).find(|&c| c <= v).unwrap_or(mag)
}

fn fmt_k(v: f64) -> String {
    let s = format!("{v:.6}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn esc(t: &str) -> String {
    t.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}
