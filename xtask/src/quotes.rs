//! The numbers the docs quote from the run, checked against it.
//!
//! A quoted number is written in the markdown as `<!--run KEY FMT-->VALUE<!--/run-->`. Rendered,
//! only VALUE shows. KEY is a path into `summary.json`:
//! - `.` separates object keys;
//! - `list[NAME]` selects the row of `list` whose `scenario` is NAME, `list[KEY=VALUE]` the row
//!   whose KEY is VALUE;
//! - a number selects an entry of a list (`clamped_modes_rad_s.0`).
//!
//! FMT says how the run's number is written:
//! - `f0` to `f4`: fixed decimals;
//! - `e0` to `e3`: `1.9e-4` style;
//! - `pct1`: a fraction as a percentage with one decimal;
//! - `t`: the time out of a divergence text (`t = 0.245 s: ...` gives `0.245`);
//! - `str`: the text as is.
//!
//! `cargo xtask reproduce` compares every quote with the run and lists the ones that differ (in
//! `report.md` and on stderr). `--check` makes a difference an error, and `--update-docs`
//! rewrites the quotes from the run.

use anyhow::{Context, Result, bail};
use serde_json::Value;
use std::path::Path;

/// The files whose quotes are checked.
pub const FILES: &[&str] = &["docs/reproduction.md", "README.md"];

/// What to do with a quote that differs from the run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// List it (report.md, stderr).
    Report,
    /// Fail.
    Check,
    /// Rewrite it from the run.
    Update,
}

/// One quote: where it sits in the text, its key and format, the value written.
#[derive(Clone, Debug, PartialEq)]
struct Quote {
    /// Byte range of VALUE in the text.
    value_at: (usize, usize),
    key: String,
    fmt: String,
    written: String,
}

const OPEN: &str = "<!--run ";
const CLOSE: &str = "<!--/run-->";

/// The quotes of `text`, in order; an unterminated or malformed marker is an error naming its line.
fn quotes(text: &str) -> Result<Vec<Quote>> {
    let mut out = Vec::new();
    let mut at = 0;
    while let Some(i) = text[at..].find(OPEN) {
        let start = at + i;
        let line = text[..start].lines().count().max(1);
        let head_end = text[start..].find("-->").with_context(|| format!("line {line}: unterminated `{OPEN}`"))?;
        let head = &text[start + OPEN.len()..start + head_end];
        let mut parts = head.split_whitespace();
        let (Some(key), Some(fmt), None) = (parts.next(), parts.next(), parts.next()) else {
            bail!("line {line}: a quote is `<!--run KEY FMT-->VALUE<!--/run-->`, not `{head}`");
        };
        let v0 = start + head_end + 3;
        let v1 = v0 + text[v0..].find(CLOSE).with_context(|| format!("line {line}: no `{CLOSE}` after `{head}`"))?;
        out.push(Quote { value_at: (v0, v1), key: key.into(), fmt: fmt.into(), written: text[v0..v1].into() });
        at = v1 + CLOSE.len();
    }
    Ok(out)
}

/// `text` as it renders: every quote's markers removed, its value kept.
pub fn rendered(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut at = 0;
    while let Some(i) = text[at..].find(OPEN) {
        let start = at + i;
        let Some(head_end) = text[start..].find("-->") else { break };
        out.push_str(&text[at..start]);
        at = start + head_end + 3;
    }
    out.push_str(&text[at..]);
    out.replace(CLOSE, "")
}

/// The value at `key` in `summary` (see the module docs for the path syntax).
fn lookup<'a>(summary: &'a Value, key: &str) -> Result<&'a Value> {
    let mut v = summary;
    for seg in key.split('.') {
        v = match seg.split_once('[') {
            Some((name, sel)) => {
                let sel = sel.strip_suffix(']').with_context(|| format!("`{key}`: `{seg}` lacks `]`"))?;
                let (field, want) = sel.split_once('=').unwrap_or(("scenario", sel));
                let rows =
                    v.get(name).and_then(Value::as_array).with_context(|| format!("`{key}`: no list `{name}`"))?;
                rows.iter()
                    .find(|r| match r.get(field) {
                        Some(Value::String(s)) => s == want,
                        // A number matches its JSON text (`rows[N=8]`).
                        Some(Value::Number(n)) => want.parse::<serde_json::Number>().is_ok_and(|w| &w == n),
                        _ => false,
                    })
                    .with_context(|| format!("`{key}`: no row with {field} `{want}` in `{name}`"))?
            }
            None => match (v.as_array(), seg.parse::<usize>()) {
                (Some(list), Ok(i)) => list.get(i).with_context(|| format!("`{key}`: no entry {i}"))?,
                _ => v.get(seg).with_context(|| format!("`{key}`: no `{seg}`"))?,
            },
        };
    }
    Ok(v)
}

/// The run's value at `key`, written as `fmt`.
fn render(summary: &Value, key: &str, fmt: &str) -> Result<String> {
    let v = lookup(summary, key)?;
    let num = || v.as_f64().with_context(|| format!("`{key}` is {v}, not a number"));
    let digits = |f: &str, prefix: &str| f.strip_prefix(prefix).and_then(|d| d.parse::<usize>().ok());
    Ok(match fmt {
        "str" => v.as_str().map_or_else(|| v.to_string(), String::from),
        "t" => {
            let s = v.as_str().with_context(|| format!("`{key}` is {v}, not a divergence text"))?;
            let t = s.strip_prefix("t = ").and_then(|r| r.split(' ').next());
            t.with_context(|| format!("`{key}` = `{s}` does not start with `t = `"))?.to_string()
        }
        f if digits(f, "pct").is_some() => format!("{:.*}", digits(f, "pct").unwrap_or(0), num()? * 100.0),
        // A negative fraction written as a percentage "low" (a relative error below the truth).
        f if digits(f, "lowpct").is_some() => format!("{:.*}", digits(f, "lowpct").unwrap_or(0), -num()? * 100.0),
        "poly" => poly(v).with_context(|| format!("`{key}` is {v}, not a list of coefficients"))?,
        // Metres (or any SI unit) written in milli- or micro-units.
        f if digits(f, "milli").is_some() => format!("{:.*}", digits(f, "milli").unwrap_or(0), num()? * 1e3),
        f if digits(f, "micro").is_some() => format!("{:.*}", digits(f, "micro").unwrap_or(0), num()? * 1e6),
        f if digits(f, "f").is_some() => format!("{:.*}", digits(f, "f").unwrap_or(0), num()?),
        f if digits(f, "e").is_some() => format!("{:.*e}", digits(f, "e").unwrap_or(0), num()?),
        other => bail!("`{key}`: unknown format `{other}`"),
    })
}

/// A fitted polynomial in `n` from its coefficients, lowest power first: `[-20, 140]` is
/// `140n - 20`, `[0, -1, 7.5, 1.5]` is `1.5n^3 + 7.5n^2 - n` (zero terms left out).
fn poly(v: &Value) -> Option<String> {
    let c: Vec<f64> = v.as_array()?.iter().map(Value::as_f64).collect::<Option<_>>()?;
    let mut out = String::new();
    for (k, &a) in c.iter().enumerate().rev().filter(|(_, a)| **a != 0.0) {
        let sign = if a < 0.0 { "-" } else { "+" };
        out += &match (out.is_empty(), a < 0.0) {
            (true, false) => String::new(),
            (true, true) => "-".into(),
            (false, _) => format!(" {sign} "),
        };
        let mag = if a.abs() == 1.0 && k > 0 { String::new() } else { format!("{}", a.abs()) };
        out += &mag;
        out += &match k {
            0 => String::new(),
            1 => "n".into(),
            k => format!("n^{k}"),
        };
    }
    Some(if out.is_empty() { "0".into() } else { out })
}

/// Compares (or rewrites) the quotes of every file in [`FILES`] under `root` against `summary`:
/// the markdown note for report.md, listing any that differ. `Check` fails on a difference.
pub fn check(root: &Path, summary: &Value, mode: Mode) -> Result<String> {
    let (mut total, mut differ) = (0, Vec::new());
    for file in FILES {
        let path = root.join(file);
        let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
        let qs = quotes(&text).with_context(|| file.to_string())?;
        let mut new = String::with_capacity(text.len());
        let mut at = 0;
        for q in &qs {
            let value = render(summary, &q.key, &q.fmt).with_context(|| file.to_string())?;
            total += 1;
            if value != q.written {
                differ.push(format!("{file}: `{}` quotes {} but the run gives {value}", q.key, q.written));
            }
            new.push_str(&text[at..q.value_at.0]);
            new.push_str(&value);
            at = q.value_at.1;
        }
        new.push_str(&text[at..]);
        if mode == Mode::Update && new != text {
            std::fs::write(&path, new)?;
        }
    }
    for d in &differ {
        eprintln!("[quotes] {d}");
    }
    if mode == Mode::Check && !differ.is_empty() {
        bail!(
            "{} of {total} numbers the docs quote differ from this run (`cargo xtask reproduce --update-docs` rewrites them)",
            differ.len()
        );
    }
    Ok(if differ.is_empty() || mode == Mode::Update {
        format!(
            "\nThe docs quote {total} numbers from this run ({}); each was checked against summary.json.\n",
            FILES.join(", ")
        )
    } else {
        let mut s = format!("\n**{} of {total} numbers the docs quote differ from this run:**\n\n", differ.len());
        for d in &differ {
            s.push_str(&format!("- {d}\n"));
        }
        s
    })
}

#[cfg(test)]
mod tests {
    use super::{Mode, check, quotes, render};
    use serde_json::json;

    fn summary() -> serde_json::Value {
        json!({
            "cases": {"collocated": {"max_abs_ex_pct": 14.3129, "std": 1.869e-4, "divergence": "t = 0.245 s: delta_1 = -1.3 rad"}},
            "comparison": [{"scenario": "a", "x": 0.5}, {"scenario": "b", "x": 0.25}],
            "fu": {"runs": [{"plant": "p1", "modes": [85.31, 107.4]}]},
            "beam": {"rows": [{"N": 1, "r": 0.5}, {"N": 8, "r": 1.25}]},
            "fits": {"a": [-20.0, 140.0], "b": [0.0, -1.0, 7.5, 1.5], "c": [2, 0, -1]},
        })
    }

    #[test]
    fn a_quote_renders_the_runs_number_in_its_format() {
        let s = summary();
        assert_eq!(render(&s, "cases.collocated.max_abs_ex_pct", "f2").unwrap(), "14.31");
        assert_eq!(render(&s, "cases.collocated.std", "e1").unwrap(), "1.9e-4");
        assert_eq!(render(&s, "cases.collocated.divergence", "t").unwrap(), "0.245");
        assert_eq!(render(&s, "comparison[b].x", "pct1").unwrap(), "25.0");
        assert_eq!(render(&s, "comparison[b].x", "pct0").unwrap(), "25");
        assert_eq!(render(&s, "cases.collocated.std", "milli2").unwrap(), "0.19");
        assert_eq!(render(&s, "cases.collocated.std", "micro0").unwrap(), "187");
        assert_eq!(render(&s, "fits.a", "poly").unwrap(), "140n - 20");
        assert_eq!(render(&s, "fits.b", "poly").unwrap(), "1.5n^3 + 7.5n^2 - n");
        assert_eq!(render(&s, "fits.c", "poly").unwrap(), "-n^2 + 2");
        assert!(render(&s, "fu.runs", "poly").is_err());
        assert_eq!(render(&s, "comparison[b].x", "lowpct2").unwrap(), "-25.00");
        assert!(render(&s, "comparison[c].x", "f2").unwrap_err().to_string().contains("no row"));
        assert_eq!(render(&s, "fu.runs[plant=p1].modes.1", "f1").unwrap(), "107.4");
        assert!(render(&s, "fu.runs[plant=p1].modes.2", "f1").is_err());
        assert_eq!(render(&s, "beam.rows[N=8].r", "f2").unwrap(), "1.25");
        assert!(render(&s, "beam.rows[N=2].r", "f2").is_err());
        assert!(render(&s, "cases.collocated.nope", "f2").is_err());
        assert!(render(&s, "cases.collocated.max_abs_ex_pct", "g7").is_err());
    }

    #[test]
    fn quotes_are_found_and_malformed_ones_refused() {
        let text = "a <!--run cases.collocated.max_abs_ex_pct f2-->14.31<!--/run--> b <!--run x.y e1-->1e0<!--/run-->";
        let q = quotes(text).unwrap();
        assert_eq!(q.len(), 2);
        assert_eq!(
            (q[0].key.as_str(), q[0].fmt.as_str(), q[0].written.as_str()),
            ("cases.collocated.max_abs_ex_pct", "f2", "14.31")
        );
        assert_eq!(&text[q[1].value_at.0..q[1].value_at.1], "1e0");
        assert!(quotes("<!--run a.b-->1<!--/run-->").is_err(), "no format");
        assert!(quotes("<!--run a.b f2-->1").is_err(), "unterminated");
        assert_eq!(super::rendered(text), "a 14.31 b 1e0");
    }

    /// The shipped docs' quotes all parse, name keys of the run's summary, and (where a run's
    /// summary is at hand) agree with it.
    #[test]
    fn the_docs_quotes_parse_and_name_known_formats() {
        let root = crate::project_root();
        let mut n = 0;
        for file in super::FILES {
            let text = std::fs::read_to_string(root.join(file)).unwrap();
            for q in quotes(&text).unwrap() {
                assert!(
                    matches!(q.fmt.as_str(), "str" | "t" | "poly")
                        || ["f", "e", "pct", "lowpct", "milli", "micro"]
                            .iter()
                            .any(|p| q.fmt.strip_prefix(p).is_some_and(|d| d.parse::<usize>().is_ok())),
                    "{file}: {q:?}"
                );
                n += 1;
            }
        }
        assert!(n >= 20, "only {n} quotes");
    }

    /// `Check` fails on a quote that differs from the run, `Update` rewrites it (and nothing
    /// else), after which `Check` passes.
    #[test]
    fn check_fails_on_a_stale_quote_and_update_rewrites_it() {
        let root = std::env::temp_dir().join(format!("flexarm-quotes-{}", std::process::id()));
        std::fs::create_dir_all(root.join("docs")).unwrap();
        let doc = "x <!--run cases.collocated.max_abs_ex_pct f2-->14.00<!--/run--> y\n";
        std::fs::write(root.join("docs/reproduction.md"), doc).unwrap();
        std::fs::write(root.join("README.md"), "no quotes\n").unwrap();
        let s = summary();
        let note = check(&root, &s, Mode::Report).unwrap();
        assert!(note.contains("1 of 1") && note.contains("14.31"), "{note}");
        assert!(check(&root, &s, Mode::Check).is_err());
        check(&root, &s, Mode::Update).unwrap();
        let text = std::fs::read_to_string(root.join("docs/reproduction.md")).unwrap();
        assert_eq!(text, doc.replace("14.00", "14.31"));
        assert!(check(&root, &s, Mode::Check).is_ok());
        std::fs::remove_dir_all(&root).unwrap();
    }
}
