//! The C and C++ examples (`examples/c/replay.c`; `examples/cpp/replay.cpp` through the
//! ros2_control-shaped `flexarm::ChainController` of `examples/cpp/flexarm_controller.hpp`)
//! compiled against the header and the cdylib, run on the measurements of the simulator's own
//! run, print the run's torques bit for bit: a C or C++ host steps exactly the law `flexarm run`
//! steps. Needs `cc` and `c++` (gcc's or clang's).

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The directory of this test's profile (target/<profile>), where `cargo build` puts the cdylib.
fn lib_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().parent().unwrap().to_path_buf()
}

/// Builds the cdylib in this test's profile and target directory (`cargo test` builds only the
/// rlib the tests link): `cargo build -p flexarm-ffi --lib`, which reuses everything the tests
/// already compiled, so that the C hosts link the library of these very sources.
fn build_cdylib() {
    let dir = lib_dir();
    let profile = dir.file_name().unwrap().to_string_lossy().into_owned();
    let target = dir.parent().unwrap();
    let mut cmd = Command::new(env!("CARGO"));
    cmd.args(["build", "-q", "-p", "flexarm-ffi", "--lib"]).arg("--target-dir").arg(target).current_dir(root());
    match profile.as_str() {
        "debug" => {}
        "release" => {
            cmd.arg("--release");
        }
        other => {
            cmd.args(["--profile", other]);
        }
    }
    let status = cmd.status().expect("running cargo build for the cdylib");
    assert!(status.success(), "cargo build -p flexarm-ffi --lib failed");
}

/// The measurements of the scenario's run, one line per sample, and its torques.
fn measurements(scenario: &str, out: &Path) -> Vec<Vec<f64>> {
    let mut case = flexarm_sim::Case::load(root().join(format!("models/scenarios/{scenario}.ron"))).unwrap();
    let tr = case.run().unwrap();
    assert!(tr.divergence.is_none());
    let (n, nv, dim) = (tr.n, tr.n + tr.m, tr.dim);
    let mut text = String::new();
    for k in 0..tr.len() {
        let mut row = vec![k as f64];
        row.extend_from_slice(&tr.x[k * nv..(k + 1) * nv]);
        row.extend_from_slice(&tr.p_meas[k * dim..(k + 1) * dim]);
        row.extend_from_slice(&tr.v[k * nv..k * nv + n]);
        text += &row.iter().map(|v| hex(*v)).collect::<Vec<_>>().join(" ");
        text.push('\n');
    }
    std::fs::write(out, text).unwrap();
    (0..tr.len()).map(|k| tr.tau[k * n..(k + 1) * n].to_vec()).collect()
}

/// C99's `%a` of a double.
fn hex(v: f64) -> String {
    if v == 0.0 {
        return if v.is_sign_negative() { "-0x0p+0".into() } else { "0x0p+0".into() };
    }
    let bits = v.to_bits();
    let sign = if bits >> 63 == 1 { "-" } else { "" };
    let exp = ((bits >> 52) & 0x7ff) as i64;
    let mant = bits & ((1u64 << 52) - 1);
    if exp == 0 {
        return format!("{sign}0x0.{mant:013x}p-1022");
    }
    format!("{sign}0x1.{mant:013x}p{:+}", exp - 1023)
}

fn parse_hex(s: &str) -> f64 {
    let (neg, body) = s.strip_prefix('-').map_or((false, s), |b| (true, b));
    let body = body.strip_prefix("0x").expect("hex float");
    let (mant, exp) = body.split_once('p').expect("exponent");
    let (int, frac) = mant.split_once('.').unwrap_or((mant, ""));
    let mut v = u64::from_str_radix(int, 16).unwrap() as f64;
    let mut scale = 1.0 / 16.0;
    for ch in frac.chars() {
        v += ch.to_digit(16).unwrap() as f64 * scale;
        scale /= 16.0;
    }
    let v = v * 2f64.powi(exp.parse::<i32>().unwrap());
    if neg { -v } else { v }
}

fn compile(compiler: &str, args: &[&str], src: &Path, exe: &Path) {
    let inc = root().join("crates/flexarm-ffi/include");
    let status = Command::new(compiler)
        .args(args)
        .arg(format!("-I{}", inc.display()))
        .arg(format!("-I{}", root().join("examples/cpp").display()))
        .arg(src)
        .arg(format!("-L{}", lib_dir().display()))
        .arg("-lflexarm_ffi")
        .arg(format!("-Wl,-rpath,{}", lib_dir().display()))
        .arg("-o")
        .arg(exe)
        .status()
        .unwrap_or_else(|e| panic!("{compiler}: {e} (the C/C++ examples need a compiler)"));
    assert!(status.success(), "{compiler} failed on {}", src.display());
}

fn replay(exe: &Path, scenario: &str, meas: &Path) -> Vec<Vec<f64>> {
    let out =
        Command::new(exe).arg(root().join(format!("models/scenarios/{scenario}.ron"))).arg(meas).output().unwrap();
    assert!(out.status.success(), "{}: {}", exe.display(), String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap().lines().map(|l| l.split_whitespace().map(parse_hex).collect()).collect()
}

#[test]
fn the_c_and_cpp_hosts_step_the_simulators_law_bit_for_bit() {
    build_cdylib();
    assert!(
        lib_dir().join(format!("{}flexarm_ffi{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_SUFFIX)).exists()
    );
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let c_exe = tmp.join("flexarm_replay_c");
    let cpp_exe = tmp.join("flexarm_replay_cpp");
    compile(
        "cc",
        &["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"],
        &root().join("examples/c/replay.c"),
        &c_exe,
    );
    compile("c++", &["-std=c++17", "-Wall", "-Wextra", "-Werror"], &root().join("examples/cpp/replay.cpp"), &cpp_exe);
    assert_eq!(parse_hex(&hex(-1.5e-300)), -1.5e-300);
    for scenario in ["noncollocated", "adaptive", "collocated"] {
        let meas = tmp.join(format!("{scenario}_measurements.txt"));
        let want = measurements(scenario, &meas);
        for exe in [&c_exe, &cpp_exe] {
            let got = replay(exe, scenario, &meas);
            assert_eq!(got.len(), want.len(), "{scenario}, {}", exe.display());
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                assert!(g.iter().zip(w).all(|(a, b)| a.to_bits() == b.to_bits()), "{scenario} k = {k}: {g:?} vs {w:?}");
            }
        }
    }
}
