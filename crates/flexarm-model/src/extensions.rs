//! Tool-specific extensions in published URDFs, which ROS's and Pinocchio's parsers accept and
//! flexarm ignores: attributes and elements whose namespace prefix the file never declares (a
//! published UR e-series description puts `drake:acceleration="2.5"` on its `<limit>` elements;
//! the XML parser under urdf-rs refuses them as an unbound prefix), and the simulators' own
//! blocks (`<gazebo>`, `<mujoco>`, `<transmission>`), which urdf-rs skips. [`strip`] removes the
//! first kind from the text before it is parsed and names what it found of both, for the model
//! summary; anything else malformed is left for the parser to refuse.

use std::collections::BTreeMap;

/// Elements flexarm does not read, named in the summary when the file has them.
const IGNORED_ELEMENTS: &[&str] = &["gazebo", "mujoco", "transmission"];

/// The URDF text without attributes and elements of undeclared namespace prefixes, and what was
/// ignored (`"attribute drake:acceleration (6)"`, `"element <gazebo> (2)"`), sorted.
pub fn strip(urdf: &str) -> (String, Vec<String>) {
    let declared: Vec<&str> = urdf
        .match_indices("xmlns:")
        .filter_map(|(i, _)| {
            let rest = &urdf[i + 6..];
            rest.find(|c: char| c == '=' || c.is_whitespace()).map(|j| &rest[..j])
        })
        .collect();
    let unbound = |name: &str| match name.split_once(':') {
        Some((prefix, _)) => prefix != "xml" && prefix != "xmlns" && !declared.contains(&prefix),
        None => false,
    };
    let mut found: BTreeMap<String, usize> = BTreeMap::new();
    let mut out = String::with_capacity(urdf.len());
    let b = urdf.as_bytes();
    let mut i = 0;
    // Depth inside a removed element (its name), so that its content is dropped with it.
    let mut skipping: Option<(String, usize)> = None;
    'scan: while i < b.len() {
        if b[i] != b'<' {
            if skipping.is_none() {
                let next = urdf[i..].find('<').map_or(b.len(), |j| i + j);
                out.push_str(&urdf[i..next]);
                i = next;
            } else {
                i += 1;
            }
            continue;
        }
        // Comments, declarations and processing instructions are copied as they are.
        for (open, close) in [("<!--", "-->"), ("<![CDATA[", "]]>"), ("<?", "?>"), ("<!", ">")] {
            if urdf[i..].starts_with(open) {
                let end = urdf[i..].find(close).map_or(b.len(), |j| i + j + close.len());
                if skipping.is_none() {
                    out.push_str(&urdf[i..end]);
                }
                i = end;
                continue 'scan;
            }
        }
        let Some(len) = tag_len(&urdf[i..]) else {
            // An unterminated tag: left for the parser to refuse.
            out.push_str(&urdf[i..]);
            break;
        };
        let tag = &urdf[i..i + len];
        i += len;
        let closing = tag.starts_with("</");
        let self_closing = tag.ends_with("/>");
        let name: String = tag[if closing { 2 } else { 1 }..]
            .chars()
            .take_while(|c| !c.is_whitespace() && *c != '>' && *c != '/')
            .collect();
        if let Some((skip_name, depth)) = &mut skipping {
            if *skip_name == name {
                if closing {
                    *depth -= 1;
                } else if !self_closing {
                    *depth += 1;
                }
                if *depth == 0 {
                    skipping = None;
                }
            }
            continue;
        }
        if !closing && IGNORED_ELEMENTS.contains(&name.as_str()) {
            *found.entry(format!("element <{name}>")).or_default() += 1;
        }
        if unbound(&name) {
            if !closing {
                *found.entry(format!("element <{name}>")).or_default() += 1;
                if !self_closing {
                    skipping = Some((name, 1));
                }
            }
            continue;
        }
        if closing {
            out.push_str(tag);
            continue;
        }
        out.push_str(&strip_attributes(tag, &unbound, &mut found));
    }
    let list = found.into_iter().map(|(k, n)| format!("{k} ({n})")).collect();
    (out, list)
}

/// The length of the tag at the start of `s` (through its `>`), quotes respected.
fn tag_len(s: &str) -> Option<usize> {
    let mut quote = None;
    for (j, c) in s.char_indices() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            (None, '>') => return Some(j + 1),
            _ => {}
        }
    }
    None
}

/// A start tag without its attributes of unbound prefixes.
fn strip_attributes(tag: &str, unbound: &dyn Fn(&str) -> bool, found: &mut BTreeMap<String, usize>) -> String {
    let mut out = String::with_capacity(tag.len());
    let mut rest = tag;
    // The tag's name.
    let name_end = rest.find(|c: char| c.is_whitespace() || c == '>' || c == '/').unwrap_or(rest.len());
    out.push_str(&rest[..name_end]);
    rest = &rest[name_end..];
    loop {
        let ws = rest.len() - rest.trim_start().len();
        let (space, after) = rest.split_at(ws);
        if after.is_empty() || after.starts_with('>') || after.starts_with("/>") {
            out.push_str(rest);
            return out;
        }
        // key = "value"
        let Some(eq) = after.find('=') else {
            out.push_str(rest);
            return out;
        };
        let key = after[..eq].trim();
        let v = after[eq + 1..].trim_start();
        let Some(q) = v.chars().next().filter(|c| *c == '"' || *c == '\'') else {
            out.push_str(rest);
            return out;
        };
        let Some(close) = v[1..].find(q) else {
            out.push_str(rest);
            return out;
        };
        let attr_len = after.len() - v.len() + close + 2;
        if unbound(key) {
            *found.entry(format!("attribute {key}")).or_default() += 1;
        } else {
            out.push_str(space);
            out.push_str(&after[..attr_len]);
        }
        rest = &after[attr_len..];
    }
}
