//! Checks on a scenario beyond its TOML shape: the numbers it may hold (finite, in range) and
//! the doubtful values it may hold with a warning. Every error names the file, the key, the
//! line and the value, and says what is allowed.

use serde::{Deserialize, Deserializer};

/// `rtol` must lie in `(0, MAX_RTOL)`: above it the error control no longer controls
/// anything (at `rtol = 1` the solitary robot ends 700 m from its true position).
pub const MAX_RTOL: f64 = 0.1;

/// The first non-finite number (`nan`, `inf`) in a TOML document, as a dotted key path.
pub fn first_non_finite(doc: &toml::Value) -> Option<(String, f64)> {
    fn walk(v: &toml::Value, path: &str) -> Option<(String, f64)> {
        match v {
            toml::Value::Float(f) if !f.is_finite() => Some((path.to_string(), *f)),
            toml::Value::Table(t) => t.iter().find_map(|(k, v)| {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                walk(v, &p)
            }),
            toml::Value::Array(a) => a
                .iter()
                .enumerate()
                .find_map(|(i, v)| walk(v, &format!("{path}[{i}]"))),
            _ => None,
        }
    }
    walk(doc, "")
}

/// Line and column (1-based) where the last component of `key` is assigned in `src`, found by
/// its text (`leaf =`); the start of the file if it is not written there (a default).
pub fn key_position(src: &str, key: &str) -> (usize, usize) {
    find_key(src, key).unwrap_or((1, 1))
}

/// As [`key_position`], `None` where the key is not written in the file.
pub fn find_key(src: &str, key: &str) -> Option<(usize, usize)> {
    let leaf = key
        .rsplit('.')
        .map(|k| k.split('[').next().unwrap_or(k))
        .find(|k| !k.is_empty() && k.parse::<usize>().is_err())
        .unwrap_or(key);
    for (i, line) in src.lines().enumerate() {
        let mut from = 0;
        while let Some(j) = line[from..].find(leaf) {
            let at = from + j;
            let before_ok = at == 0 || {
                let c = line.as_bytes()[at - 1];
                !(c.is_ascii_alphanumeric() || c == b'_')
            };
            let rest = line[at + leaf.len()..].trim_start();
            if before_ok && rest.starts_with('=') && !line.trim_start().starts_with('#') {
                return Some((i + 1, at + 1));
            }
            from = at + leaf.len();
        }
    }
    None
}

/// The dotted key (`robots[0].position`, `robots[1].joint.amplitude`) whose value holds byte
/// `off` of a TOML text, read from the text: the table headers above it (an array of tables
/// counts its entries) and the `key =` assignments of its line, inline tables included; at a
/// table header, that table. `None` where neither is there (a value that spans lines).
pub fn key_at(src: &str, off: usize) -> Option<String> {
    let off = off.min(src.len());
    let line_start = src[..off].rfind('\n').map(|i| i + 1).unwrap_or(0);
    // the table the line is in: the last header above it (an array of tables counts entries)
    let mut arrays: std::collections::BTreeMap<String, usize> = Default::default();
    let mut prefix: Vec<String> = Vec::new();
    for line in src[..line_start].lines() {
        if let Some(path) = header_path(line.trim(), &mut arrays) {
            prefix = path;
        }
    }
    // the assignments on the line up to `off`: `a = { b = 1, c = [` names `a.c`
    let mut stack: Vec<Option<String>> = Vec::new();
    let mut current: Option<String> = None;
    let mut word = String::new();
    let mut in_string = false;
    for ch in src[line_start..off].chars() {
        if in_string {
            in_string = ch != '"';
            continue;
        }
        match ch {
            c if c.is_ascii_alphanumeric() || c == '_' || c == '-' => word.push(c),
            c if c.is_whitespace() => {}
            '=' if !word.is_empty() => current = Some(std::mem::take(&mut word)),
            '#' => break,
            c => {
                word.clear();
                match c {
                    '"' => in_string = true,
                    '{' => stack.push(current.take()),
                    '}' => current = stack.pop().flatten(),
                    ',' if !stack.is_empty() => current = None,
                    _ => {}
                }
            }
        }
    }
    let mut keys: Vec<String> = stack.into_iter().flatten().collect();
    keys.extend(current);
    if keys.is_empty() {
        // a table header: the error is in that table (a tagged table such as `[platform]`
        // is read whole, so the text shows no finer key)
        let here = src[line_start..].lines().next().unwrap_or("").trim();
        return header_path(here, &mut arrays).map(|p| p.join("."));
    }
    prefix.extend(keys);
    Some(prefix.join("."))
}

/// The key path of a table header line (`[platform]`, `[[robots]]`, `[robots.params]`), with
/// the entry of an array of tables that it opens or continues; `arrays` counts the entries
/// seen so far. `None` for a line that is no header.
fn header_path(
    line: &str,
    arrays: &mut std::collections::BTreeMap<String, usize>,
) -> Option<Vec<String>> {
    let (inner, opens) = match line.strip_prefix("[[") {
        Some(rest) => (rest.split("]]").next()?, true),
        None => (line.strip_prefix('[')?.split(']').next()?, false),
    };
    let mut parts = inner.split('.').map(str::trim);
    let first = parts.next().filter(|f| !f.is_empty())?;
    let head = if opens {
        let n = arrays.entry(first.to_string()).or_insert(0);
        *n += 1;
        format!("{first}[{}]", *n - 1)
    } else {
        match arrays.get(first) {
            Some(n) => format!("{first}[{}]", n - 1),
            None => first.to_string(),
        }
    };
    Some(
        std::iter::once(head)
            .chain(parts.map(str::to_string))
            .collect(),
    )
}

/// `[x, y]` with exactly two numbers: extra items are an error, not dropped.
pub fn pair<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    let v: Option<Vec<f64>> = Option::deserialize(d)?;
    match v {
        None => Ok(None),
        Some(v) if v.len() == 2 => Ok(Some([v[0], v[1]])),
        Some(v) => Err(serde::de::Error::custom(format!(
            "expected exactly 2 numbers [x, y], got {} items",
            v.len()
        ))),
    }
}

/// `platform.workspace`: `[width, depth]`, or one number for a square (`8.0` is `[8.0, 8.0]`; a sweep over the
/// key sets a square).
pub fn square_or_pair<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Side {
        Square(f64),
        Pair(Vec<f64>),
    }
    match Option::<Side>::deserialize(d)? {
        None => Ok(None),
        Some(Side::Square(s)) => Ok(Some([s, s])),
        Some(Side::Pair(v)) if v.len() == 2 => Ok(Some([v[0], v[1]])),
        Some(Side::Pair(v)) => Err(serde::de::Error::custom(format!(
            "platform.workspace: expected one number (a square) or exactly 2 numbers [width, depth], got {} items",
            v.len()
        ))),
    }
}

/// Exactly two numbers `[lo, hi]` (a required key).
pub fn pair_required<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let v: Vec<f64> = Vec::deserialize(d)?;
    if v.len() == 2 {
        Ok([v[0], v[1]])
    } else {
        Err(serde::de::Error::custom(format!(
            "expected exactly 2 numbers [lo, hi], got {} items",
            v.len()
        )))
    }
}

/// A list of `[x, y]` points, each with exactly two numbers.
pub fn pairs<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<[f64; 2]>, D::Error> {
    let v: Vec<Vec<f64>> = Vec::deserialize(d)?;
    v.into_iter()
        .enumerate()
        .map(|(i, p)| {
            if p.len() == 2 {
                Ok([p[0], p[1]])
            } else {
                Err(serde::de::Error::custom(format!(
                    "point {i}: expected exactly 2 numbers [x, y], got {} items",
                    p.len()
                )))
            }
        })
        .collect()
}

/// A table only (`{ mass = .., length = .., inertia = .. }`), never a positional array.
pub fn table<'de, D: Deserializer<'de>, T: serde::de::DeserializeOwned>(
    d: D,
) -> Result<Option<T>, D::Error> {
    let v: Option<toml::Value> = Option::deserialize(d)?;
    match v {
        None => Ok(None),
        Some(toml::Value::Table(t)) => T::deserialize(toml::Value::Table(t))
            .map(Some)
            .map_err(serde::de::Error::custom),
        Some(other) => Err(serde::de::Error::custom(format!(
            "expected a table with named keys, e.g. {{ mass = 1.0, length = 2.0, inertia = 0.33 }}, got {}",
            other.type_str()
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::key_at;

    /// `key_at` at the start of the value `needle`'s occurrence in `src`.
    fn at(src: &str, needle: &str) -> Option<String> {
        key_at(src, src.find(needle).expect("needle in the text"))
    }

    #[test]
    fn names_keys_of_tables_arrays_of_tables_and_inline_tables() {
        let src = "name = \"a\"\n[platform]\nkind = \"free\"\nmass = 1.0\n\
                   [[robots]]\nposition = [0.0, 1.0]\n\
                   [[robots]]\nposition = [1, 2, 99]\n\
                   joint = { kind = \"spring\", stiffness = -1.0, alpha0 = X }\n\
                   [robots.params]\nk = 7.0\n";
        assert_eq!(at(src, "\"a\"").as_deref(), Some("name"));
        assert_eq!(at(src, "1.0\n[[").as_deref(), Some("platform.mass"));
        assert_eq!(at(src, "[0.0").as_deref(), Some("robots[0].position"));
        assert_eq!(at(src, "99").as_deref(), Some("robots[1].position"));
        assert_eq!(at(src, "X").as_deref(), Some("robots[1].joint.alpha0"));
        assert_eq!(
            at(src, "-1.0").as_deref(),
            Some("robots[1].joint.stiffness")
        );
        assert_eq!(at(src, "7.0").as_deref(), Some("robots[1].params.k"));
        // a header names its table
        assert_eq!(at(src, "[platform]").as_deref(), Some("platform"));
        assert_eq!(at(src, "[[robots]]\npos").as_deref(), Some("robots[0]"));
        assert_eq!(
            at(src, "[robots.params]").as_deref(),
            Some("robots[1].params")
        );
    }
}
