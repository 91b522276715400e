//! `cargo xtask bench-compare`: Pinocchio measured on this machine, beside flexarm and dynibo.
//!
//! 1. A venv under `target/pinvenv` with Pinocchio from PyPI (`pin`, and the Eigen and urdfdom
//!    headers its C++ API needs), made once.
//! 2. `xtask/bench_compare/pinocchio_kernels.cpp`, compiled against that Pinocchio with the
//!    compile definitions its CMake config exports (no `-march=native`: the wheel's library is a
//!    generic x86-64 build, and Eigen's alignment must match it).
//! 3. The same URDFs as the criterion benchmarks (revolute joints given the `<limit>` that urdfdom
//!    requires: values that never bind), the same kernels and states.
//! 4. The flexarm and dynibo medians of the last `cargo bench -p flexarm-dynamics --bench kernels`
//!    (target/criterion) beside Pinocchio's, ratios into docs/benchmarks.md.
//! 5. With `--rounds N`: N rounds, each the criterion kernels benchmark then the Pinocchio
//!    harness; for every kernel and library the lowest of its N round medians is kept, the same
//!    rule for all three (on this VM a burst of load can slow one benchmark of a run by up to
//!    1.8x), and the spread of each ratio over the rounds is printed beside it.

use crate::bench_report::{collect_estimates, cpu_model, replace_manual_subsection};
use crate::project_root;
use anyhow::{Context, Result, bail};
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

const MODELS: &[(&str, &str)] = &[("bodur_sezer_2link", "tip"), ("puma560", "tool"), ("puma560_flex", "tool")];
const KERNELS: &[&str] = &["fk_end_point", "jacobian", "rnea", "crba", "bias", "forward_dynamics"];

fn run(cmd: &mut Command) -> Result<String> {
    let out = cmd.output().with_context(|| format!("running {cmd:?}"))?;
    if !out.status.success() {
        bail!("{cmd:?} failed:\n{}", String::from_utf8_lossy(&out.stderr));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

fn prefix(venv: &Path) -> Result<PathBuf> {
    let lib = venv.join("lib");
    for e in fs::read_dir(&lib)? {
        let p = e?.path().join("site-packages/cmeel.prefix");
        if p.exists() {
            return Ok(p);
        }
    }
    bail!("no cmeel.prefix under {}", lib.display())
}

/// The URDF with a never-binding `<limit>` added to revolute joints that have none.
fn with_limits(urdf: &str) -> String {
    let mut out = String::new();
    let mut rest = urdf;
    while let Some(i) = rest.find("<joint ") {
        let end = rest[i..].find("</joint>").map(|e| i + e).unwrap_or(rest.len());
        let joint = &rest[i..end];
        out.push_str(&rest[..i]);
        out.push_str(joint);
        if joint.contains("type=\"revolute\"") && !joint.contains("<limit") {
            out.push_str("  <limit effort=\"1e6\" lower=\"-1e3\" upper=\"1e3\" velocity=\"1e6\"/>\n  ");
        }
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

/// One kernel on one model in one round: the medians of the three libraries (ns).
#[derive(Clone)]
struct Row {
    model: &'static str,
    kernel: String,
    ours: Option<f64>,
    dynibo: Option<f64>,
    pin: f64,
}

/// `rounds = 0`: the last criterion results beside one Pinocchio run; `rounds >= 1`: that many
/// rounds of both, each library's lowest round median kept.
pub fn bench_compare(rounds: usize) -> Result<()> {
    let root = project_root();
    let work = root.join("target/bench_compare");
    fs::create_dir_all(&work)?;
    let venv = root.join("target/pinvenv");
    if !venv.join("bin/python").exists() {
        eprintln!("[bench-compare] creating {} with Pinocchio from PyPI", venv.display());
        run(Command::new("python3").args(["-m", "venv"]).arg(&venv))?;
        run(Command::new(venv.join("bin/pip")).args([
            "install",
            "-q",
            "pin==4.1.0",
            "cmeel-eigen",
            "cmeel-urdfdom-headers",
        ]))?;
    }
    let version =
        run(Command::new(venv.join("bin/python")).args(["-c", "import pinocchio; print(pinocchio.__version__)"]))?;
    let p = prefix(&venv)?;
    let src = root.join("xtask/bench_compare/pinocchio_kernels.cpp");
    let bin = work.join("pinocchio_kernels");
    let stale = match (fs::metadata(&bin), fs::metadata(&src)) {
        (Ok(b), Ok(s)) => b.modified()? < s.modified()?,
        _ => true,
    };
    if stale {
        eprintln!("[bench-compare] compiling the Pinocchio harness (about 2 minutes)");
        let inc = |s: &str| format!("-I{}", p.join(s).display());
        run(Command::new("g++")
            .args(["-O3", "-DNDEBUG", "-std=c++17"])
            .args([
                "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
                "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
                "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
            ])
            .args([
                "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
                "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
                "-DPINOCCHIO_WITH_URDFDOM",
            ])
            .args([inc("include"), inc("include/eigen3"), inc("include/urdfdom_headers")])
            .arg(&src)
            .arg("-o")
            .arg(&bin)
            .arg(format!("-L{}", p.join("lib").display()))
            .args(["-lpinocchio_default", "-lpinocchio_parsers"])
            .arg(format!("-Wl,-rpath,{}", p.join("lib").display())))?;
    }
    for (model, _) in MODELS {
        let urdf = fs::read_to_string(root.join(format!("models/{model}.urdf")))?;
        fs::write(work.join(format!("{model}.urdf")), with_limits(&urdf))?;
    }
    // Rounds: (flexarm, dynibo, Pinocchio) medians by (model, kernel), one map a round.
    let mut round_results: Vec<Vec<Row>> = Vec::new();
    for r in 0..rounds.max(1) {
        if rounds > 0 {
            eprintln!("[bench-compare] round {} of {rounds}: cargo bench -p flexarm-dynamics --bench kernels", r + 1);
            run(Command::new(env!("CARGO")).current_dir(&root).args([
                "bench",
                "-q",
                "-p",
                "flexarm-dynamics",
                "--bench",
                "kernels",
            ]))?;
        }
        let mut est = Vec::new();
        collect_estimates(&root.join("target/criterion"), "", &mut est)
            .context("no criterion results: run `cargo bench -p flexarm-dynamics --bench kernels` first")?;
        let get = |k: &str| est.iter().find(|(n, _)| n == k).map(|(_, v)| *v);
        let mut rows = Vec::new();
        for (model, tip) in MODELS {
            eprintln!("[bench-compare] {model}");
            let out = run(Command::new(&bin).arg(work.join(format!("{model}.urdf"))).arg(tip))?;
            for line in out.lines() {
                let mut it = line.split_whitespace();
                let (Some(kernel), Some(ns)) = (it.next(), it.next()) else { continue };
                if !KERNELS.contains(&kernel) {
                    continue;
                }
                rows.push(Row {
                    model,
                    kernel: kernel.to_string(),
                    ours: get(&format!("{model}/flexarm_{kernel}")),
                    dynibo: get(&format!("{model}/dynibo_{kernel}")),
                    pin: ns.parse()?,
                });
            }
        }
        round_results.push(rows);
    }
    let mut s = String::from("### Pinocchio measured here (`cargo xtask bench-compare`)\n\n");
    let how = if rounds > 0 {
        format!(
            "{rounds} rounds in one sitting (`cargo xtask bench-compare --rounds {rounds}`), each the criterion kernels benchmark then the Pinocchio harness; each library's time is the lowest of its {rounds} round medians (the same rule for all three: on this VM a burst of load slows single benchmarks of a run by up to 1.8x), and the last column is the ratio's range over the rounds"
        )
    } else {
        "flexarm and dynibo: the last criterion run in `target/criterion`, not the same minute as Pinocchio's (medians on this VM move by up to 1.8x between runs, so ratios near 1 are not resolved)".to_string()
    };
    let _ = writeln!(
        s,
        "Pinocchio {} from PyPI (`pin`, a generic x86-64 build), timed by `xtask/bench_compare/pinocchio_kernels.cpp` (median of 41 batches of 2000 calls) on the same URDFs and states as flexarm's criterion benchmarks; {how}. Machine: {}. ns.\n",
        version.trim(),
        cpu_model()
    );
    s.push_str(
        "| model | kernel | flexarm | dynibo | Pinocchio | flexarm / Pinocchio | flexarm / min(Pinocchio, dynibo) |",
    );
    s.push_str(if rounds > 0 {
        " ratio over the rounds |\n|---|---|---|---|---|---|---|---|\n"
    } else {
        "\n|---|---|---|---|---|---|---|\n"
    });
    for (i, first) in round_results[0].iter().enumerate() {
        let same =
            |rows: &Vec<Row>| rows.get(i).filter(|r| r.model == first.model && r.kernel == first.kernel).cloned();
        let rows: Vec<Row> = round_results.iter().filter_map(same).collect();
        let min_of = |v: fn(&Row) -> Option<f64>| rows.iter().filter_map(v).reduce(f64::min);
        let (ours, dyn_) = (min_of(|r| r.ours), min_of(|r| r.dynibo));
        let pin = min_of(|r| Some(r.pin)).unwrap_or(f64::NAN);
        let f = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.0}"));
        let best = dyn_.map_or(pin, |d| d.min(pin));
        let _ = write!(
            s,
            "| {} | {} | {} | {} | {pin:.0} | {} | {} |",
            first.model,
            first.kernel,
            f(ours),
            f(dyn_),
            ours.map_or("-".into(), |o| format!("{:.2}", o / pin)),
            ours.map_or("-".into(), |o| format!("{:.2}", o / best))
        );
        if rounds > 0 {
            let ratios: Vec<f64> =
                rows.iter().filter_map(|r| r.ours.map(|o| o / r.dynibo.map_or(r.pin, |d| d.min(r.pin)))).collect();
            let (lo, hi) = ratios.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| (lo.min(x), hi.max(x)));
            let _ = write!(s, " {lo:.2}-{hi:.2} |");
        }
        s.push('\n');
    }
    s.push_str("\n`fk_end_point` is `framesForwardKinematics` (every joint and frame placement); `jacobian` the 6-row frame Jacobian in the world-aligned frame; `bias` is `nonLinearEffects`; `forward_dynamics` is Pinocchio's ABA (flexarm: CRBA + RNEA + Cholesky). Pinocchio's joint ordering is the URDF chain; flexarm's is `[q; delta]`: the same state values sit in different joints for the split models, which does not change the work.\n");
    replace_manual_subsection("### Pinocchio measured here", &s)?;
    Ok(())
}
