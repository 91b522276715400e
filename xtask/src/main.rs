//! flexarm's task runner.
//!
//! - `cargo xtask test [--no-python] [-- ARGS]`: the whole suite, Rust and Python (what CI runs).
//! - `cargo xtask reproduce [--out DIR] [--check | --update-docs]`: runs the paper's scenarios and
//!   writes figures (SVG, PNG), CSVs, `report.md` and `summary.json` (default `target/reproduce/`);
//!   the numbers the docs quote from the run are checked against it (`quotes.rs`): listed when
//!   they differ, an error with `--check`, rewritten with `--update-docs`.
//! - `cargo xtask quotes [--summary FILE] [--update]`: the same check against a run's summary.json.
//! - `cargo xtask bench-report`: turns the criterion results under `target/criterion` (from
//!   `cargo bench`) into `docs/benchmarks.md`.
//! - `cargo xtask bench-scaling`: the scaling table of docs/benchmarks.md from `--bench scaling`.
//! - `cargo xtask bench-compare [--rounds N]`: Pinocchio from PyPI timed on this machine beside
//!   flexarm and dynibo (with `--rounds`, N rounds of all three, each kernel's best round kept).
//! - `cargo xtask bench-ffi`: the C ABI's cost per step (flexarm-ffi's criterion bench).
//! - `cargo xtask bench-python [--controller-only]`: flexarm from Python beside Pinocchio's Python
//!   bindings, sweeps, Ray, and what a Python controller in the loop adds per sample (alone:
//!   `--controller-only`).
//! - `cargo xtask fuzz [--cases N]`: the loaders and a short run under mutated inputs.
//! - `cargo xtask latency [--steps N]`: per-step latency tails of every controller and the plant.

#![allow(clippy::print_stdout, clippy::print_stderr, missing_docs, unreachable_pub, non_snake_case)]

mod beam;
mod bench_compare;
mod bench_python;
mod bench_report;
mod bench_scaling;
mod figures;
mod frequency;
mod fu;
mod fu_perturbation;
mod fuzz;
mod latency;
mod quotes;
mod reproduce;
mod robustness;
mod tables;
mod test;

use anyhow::{Context, Result, bail};
use std::path::PathBuf;

pub fn project_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask lives in the workspace").to_path_buf()
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("reproduce") => {
            let mut out = project_root().join("target/reproduce");
            let mut quotes = quotes::Mode::Report;
            let mut it = args[1..].iter();
            while let Some(a) = it.next() {
                match a.as_str() {
                    "--out" => out = PathBuf::from(it.next().context("--out needs a directory")?),
                    "--check" => quotes = quotes::Mode::Check,
                    "--update-docs" => quotes = quotes::Mode::Update,
                    other => bail!(
                        "unknown option {other}; usage: cargo xtask reproduce [--out DIR] [--check | --update-docs]"
                    ),
                }
            }
            reproduce::run(&out, quotes)
        }
        Some("quotes") => {
            // The docs' quotes against a run's summary.json, without rerunning it.
            let mut summary = project_root().join("target/reproduce/summary.json");
            let mut mode = quotes::Mode::Check;
            let mut it = args[1..].iter();
            while let Some(a) = it.next() {
                match a.as_str() {
                    "--summary" => summary = PathBuf::from(it.next().context("--summary needs a file")?),
                    "--update" => mode = quotes::Mode::Update,
                    other => bail!("unknown option {other}; usage: cargo xtask quotes [--summary FILE] [--update]"),
                }
            }
            let text = std::fs::read_to_string(&summary)
                .with_context(|| format!("reading {} (run `cargo xtask reproduce` first)", summary.display()))?;
            let note = quotes::check(&project_root(), &serde_json::from_str(&text)?, mode)?;
            eprint!("{note}");
            Ok(())
        }
        Some("test") => {
            let (mut python, mut rest) = (true, Vec::new());
            let mut it = args[1..].iter();
            while let Some(a) = it.next() {
                match a.as_str() {
                    "--no-python" => python = false,
                    "--" => rest.extend(it.by_ref().cloned()),
                    other => {
                        bail!("unknown option {other}; usage: cargo xtask test [--no-python] [-- CARGO-TEST-ARGS]")
                    }
                }
            }
            test::run(python, &rest)
        }
        Some("bench-report") => bench_report::bench_report(),
        Some("bench-scaling") => bench_scaling::bench_scaling(),
        Some("bench-compare") => {
            let mut rounds = 0usize;
            let mut it = args[1..].iter();
            while let Some(a) = it.next() {
                match a.as_str() {
                    "--rounds" => {
                        let v = it.next().context("--rounds needs a number")?;
                        rounds = v.parse().with_context(|| format!("--rounds: {v:?} is not a whole number"))?;
                        if rounds == 0 {
                            bail!("--rounds must be at least 1");
                        }
                    }
                    other => bail!("unknown option {other}; usage: cargo xtask bench-compare [--rounds N]"),
                }
            }
            bench_compare::bench_compare(rounds)
        }
        Some("bench-ffi") => bench_report::bench_ffi(),
        Some("bench-python") => match args.get(1).map(String::as_str) {
            Some("--controller-only") => bench_python::bench_python_controller(),
            None => bench_python::bench_python(),
            Some(other) => anyhow::bail!("unknown option {other}; usage: cargo xtask bench-python [--controller-only]"),
        },
        Some("fuzz") => {
            let (mut cases, mut seed) = (1_000_000usize, 1u64);
            let mut it = args[1..].iter();
            while let Some(a) = it.next() {
                match a.as_str() {
                    "--cases" => cases = it.next().context("--cases needs a number")?.parse().context("--cases N")?,
                    "--seed" => seed = it.next().context("--seed needs a number")?.parse().context("--seed S")?,
                    other => bail!("unknown option {other}; usage: cargo xtask fuzz [--cases N] [--seed S]"),
                }
            }
            fuzz::run(cases, seed)
        }
        Some("latency") => {
            let mut steps = 1_000_000;
            let mut it = args[1..].iter();
            while let Some(a) = it.next() {
                match a.as_str() {
                    "--steps" => steps = it.next().context("--steps needs a number")?.parse().context("--steps N")?,
                    other => bail!("unknown option {other}; usage: cargo xtask latency [--steps N]"),
                }
            }
            latency::run(steps)
        }
        _ => {
            println!("usage: cargo xtask reproduce [--out DIR]   regenerate the paper's figures and tables");
            println!(
                "       cargo xtask test [--no-python]      the whole test suite, Rust and Python (builds the package into target/pyvenv)"
            );
            println!(
                "       cargo xtask bench-report            write docs/benchmarks.md from target/criterion (run cargo bench first)"
            );
            println!(
                "       cargo xtask bench-ffi               the C ABI's cost per step (criterion) into docs/benchmarks.md"
            );
            println!(
                "       cargo xtask fuzz [--cases N]        structure-aware fuzzing of the loaders and runs (docs/testing.md)"
            );
            println!(
                "       cargo xtask latency [--steps N]     per-step latency tails (median, p99, p99.9, max) into docs/benchmarks.md"
            );
            Ok(())
        }
    }
}
