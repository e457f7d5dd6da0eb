//! What a TOML parse error is about, for every TOML file the program reads
//! (config, sidecar, map metadata, manifest, checkpoint identity): its line,
//! the dotted path of the key (`sim.tire.cycles.tillage.sett`, not `sett`),
//! the line's text, and the message with, for an unknown key, the nearest
//! known names ("did you mean `set`?").

use crate::error::line_of_offset;

/// A located TOML error.
#[derive(Debug, Clone, PartialEq)]
pub struct TomlError {
    /// 1-based; 0 when the parser gave no position.
    pub line: usize,
    /// The key's dotted path, or the table's for a header line; "" unknown.
    pub path: String,
    /// The line, trimmed.
    pub text: String,
    /// The parser's message, with the nearest known names of an unknown key.
    pub message: String,
}

impl TomlError {
    pub fn new(text: &str, e: &toml::de::Error) -> TomlError {
        let line = e.span().map_or(0, |s| line_of_offset(text, s.start));
        let line_text = text
            .lines()
            .nth(line.saturating_sub(1))
            .unwrap_or("")
            .trim();
        let message = e.message().trim().to_string();
        let unknown = unknown_key(&message);
        let mut path = key_path(text, line);
        if let Some(k) = &unknown {
            // a key of an inline table or of the header's own table
            if !path.ends_with(&format!(".{k}")) && path != *k {
                path = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
            }
        }
        let message = match unknown.map(|k| nearest(&k, &expected(&message))) {
            Some(near) if !near.is_empty() => format!(
                "{message}; did you mean {}?",
                near.iter()
                    .map(|n| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(" or ")
            ),
            _ => message,
        };
        TomlError {
            line,
            path,
            text: line_text.to_string(),
            message,
        }
    }
}

/// The dotted path of the key on `line` (1-based) under its table header;
/// the header's table for a header line.
fn key_path(text: &str, line: usize) -> String {
    let mut table = String::new();
    for (i, l) in text.lines().enumerate().take(line) {
        let l = l.trim();
        if let Some(h) = l.strip_prefix('[') {
            let name = h.trim_start_matches('[');
            let name = name.split(']').next().unwrap_or("");
            table = name.split('.').map(unquote).collect::<Vec<_>>().join(".");
            if i + 1 == line {
                return table;
            }
        } else if i + 1 == line {
            let Some((key, _)) = l.split_once('=') else {
                return table;
            };
            let key: Vec<&str> = key.split('.').map(unquote).collect();
            let key = key.join(".");
            return if table.is_empty() {
                key
            } else {
                format!("{table}.{key}")
            };
        }
    }
    table
}

fn unquote(s: &str) -> &str {
    s.trim().trim_matches('"').trim_matches('\'')
}

/// `x` of "unknown field `x`, expected …".
fn unknown_key(message: &str) -> Option<String> {
    let rest = message.strip_prefix("unknown field `")?;
    Some(rest.split('`').next()?.to_string())
}

/// The names of "expected one of `a`, `b`" or "expected `a` or `b`".
fn expected(message: &str) -> Vec<String> {
    let Some((_, list)) = message.split_once("expected") else {
        return Vec::new();
    };
    list.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

/// The known names nearest `key` by edit distance (at most a third of its
/// length, at least 2), closest first; a name containing it or contained in it counts.
pub fn nearest(key: &str, known: &[String]) -> Vec<String> {
    let limit = (key.chars().count() / 3).max(2);
    let mut scored: Vec<(usize, &String)> = known
        .iter()
        .map(|k| {
            let d = edit_distance(key, k);
            let inside = key.len() >= 2 && (k.contains(key) || key.contains(k.as_str()));
            (if inside { d.min(limit) } else { d }, k)
        })
        .filter(|(d, _)| *d <= limit)
        .collect();
    scored.sort();
    let best = scored.first().map_or(0, |s| s.0);
    scored
        .into_iter()
        .filter(|s| s.0 == best)
        .take(3)
        .map(|s| s.1.clone())
        .collect()
}

/// Levenshtein distance over characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> TomlError {
        #[derive(serde::Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct Inner {
            model: Option<String>,
            set: Option<String>,
        }
        #[derive(serde::Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct Outer {
            dx_m: Option<f64>,
            inner: Option<std::collections::BTreeMap<String, Inner>>,
        }
        #[derive(serde::Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct Doc {
            preprocess: Option<Outer>,
        }
        TomlError::new(text, &toml::from_str::<Doc>(text).unwrap_err())
    }

    #[test]
    fn an_unknown_key_has_its_path_and_the_nearest_names() {
        let e = err("[preprocess]\ndx = 0.1\n");
        assert_eq!((e.line, e.path.as_str()), (2, "preprocess.dx"));
        assert!(e.message.ends_with("did you mean `dx_m`?"), "{}", e.message);
        let e = err("[preprocess.inner]\na = { model = \"x\", sett = \"hard\" }\n");
        assert_eq!(e.path, "preprocess.inner.a.sett");
        assert!(e.message.ends_with("did you mean `set`?"), "{}", e.message);
        let e = err("[preprocess.inner.a]\nmodel = \"x\"\nsett = \"hard\"\n");
        assert_eq!((e.line, e.path.as_str()), (3, "preprocess.inner.a.sett"));
        let e = err("[preproces]\n");
        assert_eq!(e.path, "preproces");
        assert!(
            e.message.ends_with("did you mean `preprocess`?"),
            "{}",
            e.message
        );
        // nothing near: no suggestion
        let e = err("[preprocess]\nzzzzzzzz = 1\n");
        assert!(!e.message.contains("did you mean"), "{}", e.message);
    }

    #[test]
    fn edit_distances() {
        assert_eq!(edit_distance("tilage", "tillage"), 1);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        let known: Vec<String> = ["tillage", "mowing", "transport"]
            .map(String::from)
            .to_vec();
        assert_eq!(nearest("tilage", &known), ["tillage"]);
        assert!(nearest("xyz", &known).is_empty());
    }
}
