//! `cargo xtask bench-python`: flexarm from Python, measured beside Pinocchio's Python bindings.
//!
//! Needs `cargo xtask bench-compare` run once (its venv `target/pinvenv` with Pinocchio, and the
//! URDFs under `target/bench_compare`). Builds flexarm's Python package in release into that venv
//! (maturin), adds Ray there, runs `crates/flexarm-py/bench/bench_python.py` and writes the
//! results into docs/benchmarks.md. `--controller-only`: only what a Python controller in the
//! loop adds per sample, in the test venv `target/pyvenv` (no Pinocchio).

use crate::bench_report::{cpu_model, replace_manual_subsection};
use crate::project_root;
use anyhow::{Context, Result, bail};
use serde_json::Value;
use std::fmt::Write as _;
use std::process::Command;

fn run(cmd: &mut Command) -> Result<String> {
    let out = cmd.output().with_context(|| format!("running {cmd:?}"))?;
    if !out.status.success() {
        bail!("{cmd:?} failed:\n{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// The Python-controller subsection of docs/benchmarks.md from the script's `python_controller`.
fn controller_section(j: &Value) -> String {
    let c = &j["python_controller"];
    let f = |k: &str| c[k].as_f64().unwrap_or(f64::NAN);
    let overhead = f("overhead_us_per_sample");
    format!(
        "### A Python controller in flexarm's loop (`cargo xtask bench-python`)\n\nMachine: {}. Python {}, flexarm's package built in release. What `Scenario.run(controller=obj)` adds per sample beyond the Python function itself, on the paper's arm ({} samples of `collocated.ron`'s plant and path, a joint PD written in numpy; median of 7 runs): the run {:.2} µs per sample, of which the plant's share {:.2} µs (the built-in run's wall time minus its controller steps, timed in Rust) and the function's own {:.2} µs (`obj.step(k, y)` called from Python); the rest, the measurement's conversion to numpy, the call and the torque's conversion back, is **{:.2} µs per sample** (goal <= 5 µs: {}).\n",
        cpu_model(),
        j["python"].as_str().unwrap_or("?"),
        c["samples"],
        f("run_us_per_sample"),
        f("plant_us_per_sample"),
        f("function_us"),
        overhead,
        if overhead <= 5.0 { "met" } else { "not met" },
    )
}

/// `cargo xtask bench-python --controller-only`: the Python-controller overhead alone, in the
/// test venv `target/pyvenv` (no Pinocchio needed).
pub fn bench_python_controller() -> Result<()> {
    let root = project_root();
    let venv = root.join("target/pyvenv");
    if !venv.join("bin/maturin").exists() {
        bail!("run `cargo xtask test` first: it makes target/pyvenv");
    }
    let py = venv.join("bin/python");
    eprintln!("[bench-python] flexarm (release) into {}", venv.display());
    run(Command::new(venv.join("bin/maturin"))
        .args(["develop", "--release", "-q"])
        .current_dir(root.join("crates/flexarm-py"))
        .env("VIRTUAL_ENV", &venv)
        .env("PATH", format!("{}:{}", venv.join("bin").display(), std::env::var("PATH").unwrap_or_default())))?;
    let out =
        run(Command::new(&py).arg(root.join("crates/flexarm-py/bench/bench_python.py")).arg("--controller-only"))?;
    let j: Value = serde_json::from_str(out.lines().last().unwrap_or("")).context("the script's JSON")?;
    let s = controller_section(&j);
    replace_manual_subsection("### A Python controller in flexarm's loop (`cargo xtask bench-python`)", &s)?;
    println!("{s}");
    Ok(())
}

pub fn bench_python() -> Result<()> {
    let root = project_root();
    let venv = root.join("target/pinvenv");
    if !venv.join("bin/python").exists() || !root.join("target/bench_compare/puma560.urdf").exists() {
        bail!("run `cargo xtask bench-compare` first: it makes target/pinvenv (Pinocchio) and the URDFs");
    }
    let py = venv.join("bin/python");
    eprintln!("[bench-python] maturin, ray and flexarm (release) into {}", venv.display());
    run(Command::new(&py).args(["-m", "pip", "install", "-q", "maturin", "ray"]))?;
    run(Command::new(venv.join("bin/maturin"))
        .args(["develop", "--release", "-q"])
        .current_dir(root.join("crates/flexarm-py"))
        .env("VIRTUAL_ENV", &venv)
        .env("PATH", format!("{}:{}", venv.join("bin").display(), std::env::var("PATH").unwrap_or_default())))?;
    eprintln!("[bench-python] running crates/flexarm-py/bench/bench_python.py");
    let out = run(Command::new(&py).arg(root.join("crates/flexarm-py/bench/bench_python.py")))?;
    let j: Value = serde_json::from_str(out.lines().last().unwrap_or("")).context("the script's JSON")?;
    let mut s = format!(
        "### flexarm from Python (`cargo xtask bench-python`)\n\nMachine: {}. Python {}, flexarm's package built in release (maturin), Pinocchio {} from PyPI; both called from Python on numpy arrays, per call (median of 7 x 20000 calls); flexarm reads float64 arrays in place (rust-numpy) and returns new arrays, as Pinocchio does; *out=* is flexarm writing into a caller's array instead (`d.mass_matrix(x, out=M)`), which Pinocchio's calls do not offer, so only the first ratio compares like with like.\n\n| model | kernel | flexarm (µs) | Pinocchio (µs) | ratio | flexarm, out= (µs) | ratio, out= |\n|---|---|---|---|---|---|---|\n",
        cpu_model(),
        j["python"].as_str().unwrap_or("?"),
        run(Command::new(&py).args(["-c", "import pinocchio; print(pinocchio.__version__)"]))?.trim()
    );
    for r in j["kernels"].as_array().context("kernels")? {
        let _ = writeln!(
            s,
            "| {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            r["model"].as_str().unwrap_or(""),
            r["kernel"].as_str().unwrap_or(""),
            r["flexarm_us"].as_f64().unwrap_or(f64::NAN),
            r["pinocchio_us"].as_f64().unwrap_or(f64::NAN),
            r["ratio"].as_f64().unwrap_or(f64::NAN),
            r["flexarm_out_us"].as_f64().unwrap_or(f64::NAN),
            r["ratio_out"].as_f64().unwrap_or(f64::NAN)
        );
    }
    let a = &j["adaptive_run"];
    let sw = &j["sweep"];
    let _ = writeln!(
        s,
        "\nThe paper's 6-s adaptive run (`models/scenarios/adaptive.ron`): {:.1} ms from Python (`Scenario.run()`, with the trace's conversion to numpy) against {:.1} ms timed in Rust, ratio {:.3} (goal <= 1.10).\n\nSweep of the adaptive scenario ({} samples, median of 3 sweeps): {:.1} runs/s on 1 thread, {:.1} on 2 ({:.2}x; goal >= 1.8x), {} through Ray on a local 2-CPU cluster (2 shards).\n",
        a["python_s"].as_f64().unwrap_or(f64::NAN) * 1e3,
        a["rust_s"].as_f64().unwrap_or(f64::NAN) * 1e3,
        a["ratio"].as_f64().unwrap_or(f64::NAN),
        sw["samples"],
        sw["runs_per_s_1_threads"].as_f64().unwrap_or(f64::NAN),
        sw["runs_per_s_2_threads"].as_f64().unwrap_or(f64::NAN),
        sw["speedup_2_vs_1"].as_f64().unwrap_or(f64::NAN),
        sw["runs_per_s_ray_local_2_cpus"]
            .as_f64()
            .map_or("not measured (no Ray)".to_string(), |r| format!("{r:.1} runs/s"))
    );
    replace_manual_subsection("### flexarm from Python (`cargo xtask bench-python`)", &s)?;
    println!("{s}");
    let c = controller_section(&j);
    replace_manual_subsection("### A Python controller in flexarm's loop (`cargo xtask bench-python`)", &c)?;
    println!("{c}");
    Ok(())
}
