//! `cargo xtask fuzz [--cases N] [--seed S]`: the structure-aware fuzzing campaign of
//! `tests/it/fuzz.rs` with N cases (default 10^6; CI's `cargo test` runs 10^4), its summary
//! written to docs/testing.md.

use crate::project_root;
use anyhow::{Context, Result, bail};
use std::process::Command;

pub fn run(cases: usize, seed: u64) -> Result<()> {
    let out = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .current_dir(project_root())
        .args([
            "test",
            "-p",
            "flexarm-tests",
            "--test",
            "it",
            "fuzz::fuzzed_loaders_and_runs_never_panic",
            "--",
            "--nocapture",
        ])
        .env("FLEXARM_FUZZ_CASES", cases.to_string())
        .env("FLEXARM_FUZZ_SEED", seed.to_string())
        .output()
        .context("running the fuzz test")?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    let summary = stdout.lines().find(|l| l.starts_with("FUZZ ")).context("no FUZZ summary in the test output")?;
    let panics: Vec<&str> = stdout.lines().filter(|l| l.starts_with("PANIC ")).collect();
    eprintln!("{summary}");
    let path = project_root().join("docs/testing.md");
    let marker = "## Fuzzing (`cargo xtask fuzz`)";
    let section = format!(
        "{marker}\n\nLast campaign: seed {seed}, {}.\nMutations of the shipped URDF, model RON and scenario RON (numbers replaced by 0, negatives, 1e308, NaN, inf; lines deleted, duplicated, swapped; truncation; random characters), fed to `Model::from_strs`, `Scenario::from_ron` + `validate`, and a shortened run of every scenario that loads. Property: no panic, every case within 10 s (the slowest is reported). CI runs 10^4 cases in `cargo test`.\n{}\n",
        {
            // "FUZZ k1 v1 k2 v2 ..." -> "k1: v1, k2: v2, ..."
            let t: Vec<&str> = summary.split_whitespace().skip(1).collect();
            t.chunks(2)
                .map(|kv| format!("{}: {}", kv[0].replace('_', " "), kv.get(1).copied().unwrap_or("")))
                .collect::<Vec<_>>()
                .join(", ")
        },
        if panics.is_empty() { String::new() } else { format!("\nPanics:\n{}\n", panics.join("\n")) }
    );
    crate::bench_report::replace_section(&path, marker, "\n## ", &section)?;
    if !out.status.success() {
        bail!("the fuzz campaign failed: {} panics", panics.len());
    }
    Ok(())
}
