//! Edits of a scenario's RON text before it is parsed (the command line's `--set field.path=VALUE`,
//! a sweep's `Factor::Field`), so that the edited scenario is validated exactly like a file
//! (unknown fields, types, ranges).
//!
//! The path names fields through nested structs and enum variants: `T`,
//! `controller.forgetting`, `trajectory.path.radius`, `sensors.q.noise_std`. A field that the
//! file does not write is inserted (and refused by the parser if the struct has no such field).

/// Skips whitespace and comments from `i`.
fn skip_ws(b: &[u8], mut i: usize) -> usize {
    loop {
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        if b[i..].starts_with(b"//") {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i..].starts_with(b"/*") {
            let mut depth = 0usize;
            while i < b.len() {
                if b[i..].starts_with(b"/*") {
                    depth += 1;
                    i += 2;
                } else if b[i..].starts_with(b"*/") {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else {
            return i;
        }
    }
}

/// The end of a string literal starting at `i` (`"..."`, with escapes).
fn skip_string(b: &[u8], mut i: usize) -> usize {
    i += 1;
    while i < b.len() {
        match b[i] {
            b'\\' => i += 2,
            b'"' => return i + 1,
            _ => i += 1,
        }
    }
    i
}

/// The end of the value starting at `i`: the first `,` or closing bracket at depth 0.
fn value_end(b: &[u8], mut i: usize) -> usize {
    let mut depth = 0usize;
    while i < b.len() {
        match b[i] {
            b'"' => {
                i = skip_string(b, i);
                continue;
            }
            b'/' if b[i..].starts_with(b"//") || b[i..].starts_with(b"/*") => {
                i = skip_ws(b, i);
                continue;
            }
            b'(' | b'[' | b'{' => depth += 1,
            b')' | b']' | b'}' => {
                if depth == 0 {
                    return i;
                }
                depth -= 1;
            }
            b',' if depth == 0 => return i,
            _ => {}
        }
        i += 1;
    }
    i
}

fn ident_end(b: &[u8], mut i: usize) -> usize {
    while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
        i += 1;
    }
    i
}

/// The `(` that opens the struct body of the value at `i` (skipping a struct or variant name
/// and `Some(` wrappers), if the value is a struct with named fields.
fn struct_open(b: &[u8], i: usize) -> Option<usize> {
    let i = skip_ws(b, i);
    let j = skip_ws(b, ident_end(b, i));
    if j >= b.len() || b[j] != b'(' {
        return None;
    }
    // Inside: a named field (`name:`), an empty body, or another wrapped value.
    let k = skip_ws(b, j + 1);
    if k < b.len() && b[k] == b')' {
        return Some(j);
    }
    let e = ident_end(b, k);
    if e > k && skip_ws(b, e) < b.len() && b[skip_ws(b, e)] == b':' {
        return Some(j);
    }
    struct_open(b, k)
}

/// The value span of field `name` in the struct body opened at `open`.
fn find_field(b: &[u8], open: usize, name: &str) -> Option<(usize, usize)> {
    let mut i = open + 1;
    loop {
        i = skip_ws(b, i);
        if i >= b.len() || b[i] == b')' {
            return None;
        }
        let e = ident_end(b, i);
        let c = skip_ws(b, e);
        if e == i || c >= b.len() || b[c] != b':' {
            return None;
        }
        let v0 = skip_ws(b, c + 1);
        let v1 = value_end(b, v0);
        if &b[i..e] == name.as_bytes() {
            // Trim trailing whitespace and comments off the span.
            let mut t = v1;
            while t > v0 && b[t - 1].is_ascii_whitespace() {
                t -= 1;
            }
            return Some((v0, t));
        }
        i = v1;
        if i < b.len() && b[i] == b',' {
            i += 1;
        }
    }
}

/// `text` with the field at `path` (dot-separated) set to the RON text `value`.
pub fn apply(text: &str, path: &str, value: &str) -> Result<String, String> {
    let b = text.as_bytes();
    let parts: Vec<&str> = path.split('.').collect();
    if parts.iter().any(|p| p.is_empty() || !p.bytes().all(|c| c.is_ascii_alphanumeric() || c == b'_')) {
        return Err(format!("`{path}` is not a field path (names separated by dots, e.g. controller.forgetting)"));
    }
    let mut open = struct_open(b, 0).ok_or("the scenario text is not a RON struct")?;
    for (depth, part) in parts.iter().enumerate() {
        let last = depth + 1 == parts.len();
        match find_field(b, open, part) {
            Some((v0, v1)) if last => {
                return Ok(format!("{}{}{}", &text[..v0], value, &text[v1..]));
            }
            Some((v0, _)) => {
                open = struct_open(b, v0).ok_or_else(|| {
                    format!(
                        "`{}` is not a struct with named fields, so `{path}` cannot be set inside it",
                        parts[..=depth].join(".")
                    )
                })?;
            }
            None => {
                // Not written in the file: insert it (nested structs for the rest of the path).
                let mut inserted = value.to_string();
                for p in parts[depth + 1..].iter().rev() {
                    inserted = format!("({p}: {inserted})");
                }
                return Ok(format!("{}{}: {}, {}", &text[..open + 1], part, inserted, &text[open + 1..]));
            }
        }
    }
    unreachable!("a non-empty path returns in its last part")
}

/// Splits `field=value` (the first `=`).
pub fn parse(arg: &str) -> Result<(&str, &str), String> {
    arg.split_once('=').map(|(f, v)| (f.trim(), v.trim())).filter(|(f, v)| !f.is_empty() && !v.is_empty()).ok_or_else(
        || format!("--set `{arg}`: expected FIELD=VALUE, e.g. --set T=0.002 or --set controller.forgetting=0.95"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const SC: &str = "// c\nScenario(\n    name: \"a,b\", // x\n    controller: Adaptive(slow: Continuous(-20.0), forgetting: 0.8, excitation: Some(50.0)),\n    T: 0.005,\n    sensors: SensorConfig(q: Channel(noise_std: 0.0)),\n)";

    #[test]
    fn edits_top_level_nested_and_missing_fields() {
        let s = apply(SC, "T", "0.002").unwrap();
        assert!(s.contains("T: 0.002,") && !s.contains("0.005"));
        let s = apply(SC, "controller.forgetting", "0.95").unwrap();
        assert!(s.contains("forgetting: 0.95,") && s.contains("name: \"a,b\""));
        let s = apply(SC, "sensors.q.noise_std", "1e-4").unwrap();
        assert!(s.contains("noise_std: 1e-4)"));
        let s = apply(SC, "controller.slow", "Continuous(-30.0)").unwrap();
        assert!(s.contains("slow: Continuous(-30.0),"));
        let s = apply(SC, "hold_after", "1.0").unwrap();
        assert!(s.contains("Scenario(hold_after: 1.0, "));
        let s = apply(SC, "plant.payload", "None").unwrap();
        assert!(s.contains("plant: (payload: None), "));
        assert!(apply(SC, "T.x", "1").is_err());
        assert!(apply(SC, "a..b", "1").is_err());
        assert!(parse("T").is_err() && parse("=1").is_err());
        assert_eq!(parse("controller.forgetting = 0.9").unwrap(), ("controller.forgetting", "0.9"));
    }
}
