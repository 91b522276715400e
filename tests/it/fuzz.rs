//! Structure-aware fuzzing of the public loaders and a short run (stable toolchain, no libFuzzer):
//! the shipped URDF, model RON and scenario RON texts are mutated (a number replaced by 0, a
//! negative, a huge value, NaN or inf; a line deleted, duplicated or swapped; the text truncated;
//! random bytes inserted), then fed to `Model::from_strs`, `Scenario::from_ron` + `validate`, and,
//! when they load, to a shortened closed-loop run. The property: no panic, and every case ends
//! within a time bound. `FLEXARM_FUZZ_CASES` sets the number of cases (default 10^4, what CI
//! runs); `cargo xtask fuzz --cases N` runs N in release and writes the result to docs/testing.md.

use flexarm_model::{Model, Sources};
use flexarm_sim::Scenario;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::{Duration, Instant};

struct Rng(flexarm_numeric::rng::XorShift64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0.next_u64()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const NUMBERS: &[&str] = &["0", "0.0", "-1", "-0.5", "1e308", "-1e308", "NaN", "inf", "-inf", "1e-300", "3", "1e9"];

/// Byte ranges of the numeric tokens of `text`.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit() || (b[i] == b'-' && i + 1 < b.len() && b[i + 1].is_ascii_digit());
        if starts && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_')) {
            let s = i;
            i += 1;
            while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.' || b[i] == b'e' || b[i] == b'-') {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

fn mutate(text: &str, rng: &mut Rng) -> String {
    let mut t = text.to_string();
    for _ in 0..1 + rng.below(3) {
        match rng.below(10) {
            0..=4 => {
                let nums = numbers(&t);
                if !nums.is_empty() {
                    let (s, e) = nums[rng.below(nums.len())];
                    t.replace_range(s..e, NUMBERS[rng.below(NUMBERS.len())]);
                }
            }
            5..=7 => {
                let mut lines: Vec<&str> = t.lines().collect();
                if lines.len() > 1 {
                    let (i, j) = (rng.below(lines.len()), rng.below(lines.len()));
                    match rng.below(3) {
                        0 => {
                            lines.remove(i);
                        }
                        1 => lines.insert(i, lines[j]),
                        _ => lines.swap(i, j),
                    }
                }
                t = lines.join("\n");
            }
            8 => {
                let mut cut = rng.below(t.len());
                while !t.is_char_boundary(cut) {
                    cut -= 1;
                }
                t.truncate(cut);
            }
            _ => {
                let mut at = rng.below(t.len() + 1);
                while !t.is_char_boundary(at) {
                    at -= 1;
                }
                let junk: String = (0..1 + rng.below(4))
                    .map(|_| char::from_u32(32 + (rng.next() % 0x250) as u32).unwrap_or('?'))
                    .collect();
                t.insert_str(at, &junk);
            }
        }
    }
    t
}

/// What a fuzzing campaign saw.
#[derive(Debug, Default)]
pub(crate) struct Campaign {
    pub cases: usize,
    pub loaded_models: usize,
    pub loaded_scenarios: usize,
    pub runs: usize,
    pub panics: Vec<String>,
    pub slowest: Duration,
}

pub(crate) fn campaign(cases: usize, seed: u64) -> Campaign {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models");
    let models: Vec<(String, String, String)> =
        ["bodur_sezer_2link", "planar_3r", "puma560", "puma560_3j", "puma560_flex"]
            .iter()
            .map(|n| {
                let (r, u) = flexarm_model::sample::shipped_text(n).unwrap();
                (n.to_string(), r.to_string(), u.to_string())
            })
            .collect();
    let scenarios: Vec<String> = [
        "collocated",
        "noncollocated",
        "adaptive",
        "computed_torque",
        "puma560_3j_computed_torque",
        "puma560_3j_computed_torque_dc_motor",
    ]
    .iter()
    .map(|n| std::fs::read_to_string(root.join(format!("scenarios/{n}.ron"))).unwrap())
    .collect();
    let mut rng = Rng(flexarm_numeric::rng::XorShift64::new(seed));
    let mut c = Campaign::default();
    let trace = std::env::var("FLEXARM_FUZZ_TRACE").is_ok();
    let prev_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    for case in 0..cases {
        let t0 = Instant::now();
        let which = rng.below(3);
        let result = catch_unwind(AssertUnwindSafe(|| {
            let (_, ron, urdf) = &models[rng.below(models.len())];
            let (ron, urdf) = match which {
                0 => (mutate(ron, &mut rng), urdf.clone()),
                1 => (ron.clone(), mutate(urdf, &mut rng)),
                _ => (ron.clone(), urdf.clone()),
            };
            if trace {
                println!("CASE {case} which {which}");
                std::fs::write("/tmp/fuzz_case.txt", format!("{ron}\n=====\n{urdf}")).ok();
            }
            let model = Model::from_strs(&ron, &urdf, Sources { ron: "fuzz.ron", urdf: "fuzz.urdf" });
            let mut out = (model.is_ok(), false, false);
            if which == 2 {
                let text = mutate(&scenarios[rng.below(scenarios.len())], &mut rng);
                if trace {
                    std::fs::write("/tmp/fuzz_scenario.txt", &text).ok();
                }
                if let Ok(sc) = Scenario::from_ron(&text, "fuzz_scenario.ron") {
                    // Its own model (unmutated), as Scenario::load would read it.
                    let name = sc.model.trim_start_matches("../").trim_end_matches(".ron").to_string();
                    if let Some((r, u)) = flexarm_model::sample::shipped_text(&name)
                        && let Ok(m) = Model::from_strs(r, u, Sources { ron: "m.ron", urdf: "m.urdf" })
                        && sc.validate(&m).is_ok()
                    {
                        out.1 = true;
                        let mut short = sc.clone();
                        short.trajectory.duration = short.trajectory.duration.min(0.2);
                        short.hold_after = short.hold_after.min(0.05);
                        let rk4 =
                            ((short.trajectory.duration + short.hold_after) / short.T + 1.0) * (short.T / short.h);
                        if rk4 < 2e4 {
                            let _ = flexarm_sim::run_scenario(&m, &short);
                            out.2 = true;
                        }
                    }
                }
            }
            out
        }));
        match result {
            Ok((m, s, r)) => {
                c.loaded_models += m as usize;
                c.loaded_scenarios += s as usize;
                c.runs += r as usize;
            }
            Err(e) => {
                let msg =
                    e.downcast_ref::<String>().cloned().or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()));
                c.panics.push(format!("case {case}: {}", msg.unwrap_or_default()));
            }
        }
        c.slowest = c.slowest.max(t0.elapsed());
        c.cases += 1;
    }
    std::panic::set_hook(prev_hook);
    c
}

#[test]
fn fuzzed_loaders_and_runs_never_panic() {
    let cases = std::env::var("FLEXARM_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000);
    let seed = std::env::var("FLEXARM_FUZZ_SEED").ok().and_then(|v| v.parse().ok()).unwrap_or(1);
    let c = campaign(cases, seed);
    println!(
        "FUZZ cases {} loaded_models {} loaded_scenarios {} runs {} panics {} slowest_ms {:.1}",
        c.cases,
        c.loaded_models,
        c.loaded_scenarios,
        c.runs,
        c.panics.len(),
        c.slowest.as_secs_f64() * 1e3
    );
    for p in c.panics.iter().take(10) {
        println!("PANIC {p}");
    }
    assert!(c.panics.is_empty(), "{} panics, first: {:?}", c.panics.len(), c.panics.first());
    assert!(c.slowest < Duration::from_secs(10), "a case took {:?}", c.slowest);
    assert!(c.loaded_models > 0 && c.runs > 0, "the mutations still exercise loading and running: {c:?}");
}
