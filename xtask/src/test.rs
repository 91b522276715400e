//! `cargo xtask test [--no-python] [-- ARGS]`: the whole test suite, Rust and Python, on a fresh
//! machine (what CI runs).
//!
//! 1. The public descriptions of common arms (UR, Panda, Jaco, Z1, xArm7, SO-101; the
//!    example-robot-data wheel from PyPI, its URDFs unpacked into `target/public-urdfs`; nothing of
//!    it is committed) for the loader's oracle test (`FLEXARM_PUBLIC_URDFS`).
//! 2. A virtual environment `target/pyvenv` with maturin, numpy, pytest, matplotlib, ray, python-control and gymnasium from
//!    PyPI, and the Python package (`crates/flexarm-py`) as its user gets it: `maturin build --release`
//!    writes one abi3 wheel, pip installs that file, an import smoke test runs outside the source
//!    tree, and `maturin sdist` builds the source archive
//!    (`FLEXARM_PYTHON`, for `tests/it/python.rs`, which runs its pytest suite and notebooks).
//! 3. `cargo test --workspace ARGS` with both variables set.
//!
//! Steps 1 and 2 are skipped when already done. `--no-python` skips them: the tests that need them
//! then say that they skipped.

use anyhow::{Context, Result, bail};
use std::path::Path;
use std::process::Command;

/// The Python packages the suite needs in the venv (the tests and the tour's figures).
/// python-control (`control`) checks the frequency analysis (issue 32) and is the optional
/// dependency of `flexarm.to_control`; gymnasium is `flexarm.gym`'s (its `check_env` runs in the
/// suite).
const PY_PACKAGES: [&str; 7] = ["maturin", "numpy", "pytest", "matplotlib", "ray", "control", "gymnasium"];

fn status(cmd: &mut Command) -> Result<()> {
    let s = cmd.status().with_context(|| format!("cannot run {cmd:?}"))?;
    if !s.success() {
        bail!("{cmd:?} failed ({s})");
    }
    Ok(())
}

fn python3() -> Result<&'static str> {
    match Command::new("python3").arg("--version").output() {
        Ok(o) if o.status.success() => Ok("python3"),
        _ => bail!(
            "python3 not found: the Python package's tests and the public-URDF oracle need it \
             (install python3 with venv and pip, or run `cargo xtask test --no-python`)"
        ),
    }
}

const UNPACK: &str = r#"
import sys, zipfile, glob, os
out = sys.argv[1]
whl = glob.glob(os.path.join(out, "example_robot_data-*.whl"))[0]
pre = "cmeel.prefix/share/example-robot-data/robots/"
with zipfile.ZipFile(whl) as z:
    for n in z.namelist():
        if n.startswith(pre) and n.endswith(".urdf"):
            dst = os.path.join(out, "robots", n[len(pre):])
            os.makedirs(os.path.dirname(dst), exist_ok=True)
            with open(dst, "wb") as f:
                f.write(z.read(n))
os.remove(whl)
"#;

fn public_urdfs(root: &Path, py: &str) -> Result<std::path::PathBuf> {
    let dir = root.join("target/public-urdfs");
    if !dir.join("robots").is_dir() {
        eprintln!("[xtask test] example-robot-data 6.0.0 (PyPI) into {}", dir.display());
        std::fs::create_dir_all(&dir)?;
        status(
            Command::new(py)
                .args(["-m", "pip", "download", "--quiet", "--no-deps", "--dest"])
                .arg(&dir)
                .arg("example-robot-data==6.0.0"),
        )?;
        status(Command::new(py).args(["-c", UNPACK]).arg(&dir))?;
    }
    Ok(dir.join("robots"))
}

fn python_package(root: &Path, py: &str) -> Result<std::path::PathBuf> {
    let venv = root.join("target/pyvenv");
    let vpy = venv.join("bin/python");
    if !vpy.exists() {
        eprintln!("[xtask test] virtual environment {}", venv.display());
        status(Command::new(py).args(["-m", "venv"]).arg(&venv))?;
    }
    let have = venv.join("bin/maturin").exists()
        && Command::new(&vpy)
            .args(["-c", "import numpy, pytest, matplotlib, ray, control, gymnasium"])
            .output()
            .is_ok_and(|o| o.status.success());
    if !have {
        eprintln!("[xtask test] {} from PyPI", PY_PACKAGES.join(", "));
        status(Command::new(&vpy).args(["-m", "pip", "install", "--quiet"]).args(PY_PACKAGES))?;
    }
    // The package as a user gets it: one abi3 wheel built in release, installed from the file
    // (not `maturin develop`), then imported; and the sdist.
    let wheels = root.join("target/wheels");
    if wheels.exists() {
        std::fs::remove_dir_all(&wheels).with_context(|| format!("removing {}", wheels.display()))?;
    }
    let path = format!("{}:{}", venv.join("bin").display(), std::env::var("PATH").unwrap_or_default());
    let maturin = |args: &[&str]| -> Result<()> {
        eprintln!("[xtask test] maturin {} (crates/flexarm-py)", args.join(" "));
        status(
            Command::new(venv.join("bin/maturin"))
                .args(args)
                .arg("--out")
                .arg(&wheels)
                .current_dir(root.join("crates/flexarm-py"))
                .env("VIRTUAL_ENV", &venv)
                .env("PATH", &path),
        )
    };
    maturin(&["build", "--release", "--quiet"])?;
    let built = files_ending(&wheels, ".whl")?;
    let [wheel] = built.as_slice() else { bail!("maturin build wrote {} wheels, not one: {built:?}", built.len()) };
    let name = wheel.file_name().unwrap_or_default().to_string_lossy();
    if !name.contains("-abi3-") {
        bail!("{name} is not an abi3 wheel (one wheel for every CPython >= 3.9)");
    }
    eprintln!("[xtask test] pip install {name}");
    status(Command::new(&vpy).args(["-m", "pip", "install", "--quiet", "--force-reinstall", "--no-deps"]).arg(wheel))?;
    status(Command::new(&vpy).current_dir(&venv).args(["-c", IMPORT_SMOKE]))?;
    maturin(&["sdist"])?;
    let sdists = files_ending(&wheels, ".tar.gz")?;
    if sdists.len() != 1 {
        bail!("maturin sdist wrote {} source archives, not one: {sdists:?}", sdists.len());
    }
    Ok(vpy)
}

/// The installed wheel, imported from outside the source tree: it is the installed file that
/// loads, its native part answers, and a model it ships the loader for builds.
const IMPORT_SMOKE: &str = r#"
import flexarm, pathlib, sys
where = pathlib.Path(flexarm.__file__).resolve()
assert "site-packages" in where.parts, f"flexarm imported from {where}, not the installed wheel"
shipped = where.parent / "models" / "scenarios" / "noncollocated.ron"
assert shipped.is_file(), f"the wheel does not carry the models: no {shipped}"
urdf = '<robot name="r"><link name="b"/><joint name="q1" type="revolute"><parent link="b"/><child link="l"/><axis xyz="0 0 1"/></joint><link name="l"><inertial><mass value="1"/><origin xyz="0.5 0 0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.08" iyz="0" izz="0.08"/></inertial></link></robot>'
ron = 'ModelDescription(name: "r", urdf: "r.urdf", end_point: (link: "l", offset: (1.0, 0.0, 0.0)), task_space: PlanarXY, gravity: (0.0, 0.0, 0.0))'
arm = flexarm.Model.from_strings(urdf, ron)
M = flexarm.Dynamics(arm).mass_matrix([0.0])
assert abs(M[0, 0] - (0.08 + 0.25)) < 1e-12, M
print(f"[xtask test] import flexarm: {where.parent}, A = {M[0, 0]:.4f}", file=sys.stderr)
"#;

/// The files directly in `dir` whose names end in `suffix`.
fn files_ending(dir: &Path, suffix: &str) -> Result<Vec<std::path::PathBuf>> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let path = entry?.path();
        if path.to_string_lossy().ends_with(suffix) {
            out.push(path);
        }
    }
    Ok(out)
}

pub fn run(python: bool, cargo_args: &[String]) -> Result<()> {
    let root = crate::project_root();
    let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    cmd.current_dir(&root).args(["test", "--workspace"]).args(cargo_args);
    if python {
        let py = python3()?;
        cmd.env("FLEXARM_PUBLIC_URDFS", public_urdfs(&root, py)?);
        cmd.env("FLEXARM_PYTHON", python_package(&root, py)?);
    } else {
        cmd.env_remove("FLEXARM_PUBLIC_URDFS").env_remove("FLEXARM_PYTHON");
    }
    eprintln!("[xtask test] cargo test --workspace {}", cargo_args.join(" "));
    status(&mut cmd)
}
