//! `cargo xtask bench-scaling`: the scaling subsection of docs/benchmarks.md from the criterion
//! results of `cargo bench -p flexarm-dynamics --bench scaling` (run it first): medians per kernel
//! and n, ratios against dynibo, growth exponents fitted over n = 24..192, the crossover of ABA
//! and CRBA + Cholesky, and issue 14's goal (ABA <= 0.7x dynibo's forward dynamics at every n).

use crate::bench_report::{collect_estimates, cpu_model, replace_manual_subsection};
use crate::project_root;
use anyhow::{Context, Result, bail};
use std::fmt::Write as _;

const NS: [usize; 7] = [3, 6, 12, 24, 48, 96, 192];
const KERNELS: [&str; 9] = [
    "flexarm_fk",
    "dynibo_fk",
    "flexarm_rnea",
    "dynibo_rnea",
    "flexarm_crba",
    "dynibo_crba",
    "flexarm_crba_cholesky",
    "flexarm_aba",
    "dynibo_forward_dynamics",
];
const RATIOS: [(&str, &str); 5] = [
    ("flexarm_aba", "dynibo_forward_dynamics"),
    ("flexarm_rnea", "dynibo_rnea"),
    ("flexarm_crba", "dynibo_crba"),
    ("flexarm_fk", "dynibo_fk"),
    ("flexarm_aba", "flexarm_crba_cholesky"),
];

fn time(ns: f64) -> String {
    if ns >= 1000.0 { format!("{:.2} us", ns / 1000.0) } else { format!("{ns:.0} ns") }
}

/// A table's header row and rule: `first`, one column per n, and an optional last column.
fn header(s: &mut String, first: &str, last: Option<&str>) {
    let _ = write!(s, "| {first} |");
    for n in NS {
        let _ = write!(s, " n = {n} |");
    }
    if let Some(l) = last {
        let _ = write!(s, " {l} |");
    }
    s.push_str("\n|---|");
    for _ in 0..NS.len() + usize::from(last.is_some()) {
        s.push_str("---|");
    }
    s.push('\n');
}

/// Least-squares slope of log t against log n over the points with n >= 24.
fn exponent(points: &[(usize, f64)]) -> f64 {
    let p: Vec<(f64, f64)> = points.iter().filter(|(n, _)| *n >= 24).map(|(n, t)| ((*n as f64).ln(), t.ln())).collect();
    let k = p.len() as f64;
    let (mx, my) = (p.iter().map(|q| q.0).sum::<f64>() / k, p.iter().map(|q| q.1).sum::<f64>() / k);
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    sxy / sxx
}

pub fn bench_scaling() -> Result<()> {
    let dir = project_root().join("target/criterion/scaling");
    let mut est = Vec::new();
    collect_estimates(&dir, "", &mut est)
        .context("no scaling results: run `cargo bench -p flexarm-dynamics --bench scaling` first")?;
    let get = |k: &str, n: usize| est.iter().find(|(name, _)| name == &format!("{k}/{n}")).map(|(_, v)| *v);
    let mut t = std::collections::BTreeMap::new();
    for k in KERNELS {
        for n in NS {
            let v = get(k, n).with_context(|| format!("no criterion result for scaling/{k}/{n}"))?;
            if !(v.is_finite() && v > 0.0) {
                bail!("scaling/{k}/{n}: median {v}");
            }
            t.insert((k, n), v);
        }
    }
    let mut s = String::from("### Scaling with the number of coordinates (issue 14), `benches/scaling.rs`\n\n");
    let _ = writeln!(
        s,
        "Generated rigid chains of n revolute joints (`generate::long_chain_text`: axes cycling z, y, x, uniform rods), flexarm beside dynibo on the same URDF in the same run (criterion medians, 1 s per point, so noisier than the kernel table; written by `cargo xtask bench-scaling` from the last `cargo bench -p flexarm-dynamics --bench scaling`). ABA is `dy::aba`; CRBA + Cholesky is `dy::forward_dynamics`; dynibo's forward dynamics is its own. Machine: {}.\n",
        cpu_model()
    );
    header(&mut s, "kernel", Some("fitted exponent (n = 24..192)"));
    let mut exps = std::collections::BTreeMap::new();
    for k in KERNELS {
        let _ = write!(s, "| {k} |");
        let pts: Vec<(usize, f64)> = NS.iter().map(|n| (*n, t[&(k, *n)])).collect();
        for (_, v) in &pts {
            let _ = write!(s, " {} |", time(*v));
        }
        let e = exponent(&pts);
        exps.insert(k, e);
        let _ = writeln!(s, " {e:.2} |");
    }
    s.push('\n');
    header(&mut s, "ratio", None);
    for (a, b) in RATIOS {
        let _ = write!(s, "| {a} / {b} |");
        for n in NS {
            let _ = write!(s, " {:.2} |", t[&(a, n)] / t[&(b, n)]);
        }
        s.push('\n');
    }
    let aba: Vec<f64> = NS.iter().map(|n| t[&("flexarm_aba", *n)] / t[&("dynibo_forward_dynamics", *n)]).collect();
    let worst = aba.iter().copied().fold(0.0, f64::max);
    let worst_n = NS[aba.iter().position(|r| *r == worst).unwrap_or(0)];
    let cross = NS.iter().find(|n| t[&("flexarm_aba", **n)] < t[&("flexarm_crba_cholesky", **n)]);
    let _ = writeln!(
        s,
        "\nFitted exponents over 24..192: FK {:.2}, RNEA {:.2}, ABA {:.2}, CRBA {:.2}, CRBA + Cholesky {:.2}. {} ABA against dynibo's forward dynamics: {:.2}-{:.2}x, the largest at n = {worst_n}: the 0.7x goal of issue 14 is {}.",
        exps["flexarm_fk"],
        exps["flexarm_rnea"],
        exps["flexarm_aba"],
        exps["flexarm_crba"],
        exps["flexarm_crba_cholesky"],
        match cross {
            Some(n) => format!(
                "ABA is first faster than CRBA + Cholesky at n = {n} in this run (`ForwardAlgorithm::CROSSOVER` = {} coordinates).",
                flexarm_dynamics::ForwardAlgorithm::CROSSOVER
            ),
            None => "ABA is slower than CRBA + Cholesky at every n of this run.".into(),
        },
        aba.iter().copied().fold(f64::INFINITY, f64::min),
        worst,
        if worst <= 0.7 { "met at every n of this run".to_string() } else { format!("not met at n = {worst_n}") }
    );
    s.push('\n');
    replace_manual_subsection("### Scaling with the number of coordinates", &s)
}
