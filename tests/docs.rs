//! The repository documents its own model (docs/model.md): no text file of the
//! project may point to the sibling folder outside it (issue 15, part 2), and
//! none does: the published reference maps' figures that `maps info` and
//! tests/maps.rs validate against are in maps/reference/ (issue 25).
//!
//! Files are read from CARGO_MANIFEST_DIR and the folders walked with std::fs.

use std::fs;
use std::path::{Path, PathBuf};

/// The pointer outside the repository that must not appear.
fn needle() -> String {
    // Built at run time so that this file does not contain it.
    format!("{}/{}", "..", "shared")
}

/// Single files that are checked.
const FILES: &[&str] = &[
    "README.md",
    "BENCHMARKS.md",
    "cycles/README.md",
    ".ci/run",
    "pyproject.toml",
];

/// Folders walked recursively.
const DIRS: &[&str] = &[
    "docs", "src", "shaders", "tests", "benches", "maps", "examples", "python",
];

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    let entries = fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let mut paths: Vec<PathBuf> = entries
        .map(|e| {
            e.unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
                .path()
        })
        .collect();
    paths.sort();
    for p in paths {
        if p.is_dir() {
            walk(&p, out);
        } else if p.is_file() {
            out.push(p);
        }
    }
}

fn files_to_check(root: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for f in FILES {
        let p = root.join(f);
        assert!(p.is_file(), "{} is missing", p.display());
        out.push(p);
    }
    for d in DIRS {
        let p = root.join(d);
        if p.is_dir() {
            walk(&p, &mut out);
        }
    }
    let me = root.join("tests").join("docs.rs");
    out.retain(|p| p != &me);
    out
}

/// 1-based line numbers of the lines of `text` that contain `needle`.
fn lines_with(text: &str, needle: &str) -> Vec<usize> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| l.contains(needle))
        .map(|(i, _)| i + 1)
        .collect()
}

#[test]
fn no_text_file_points_outside_the_repository() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let needle = needle();
    let files = files_to_check(root);
    for f in [
        "docs/model.md",
        "maps/README.md",
        "maps/reference/README.md",
    ] {
        assert!(files.iter().any(|p| p.ends_with(f)), "{f} is not checked");
    }
    let mut hits = Vec::new();
    for p in &files {
        let bytes = fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        // Binary files (none expected) are skipped; text is searched line by line.
        let Ok(text) = String::from_utf8(bytes) else {
            continue;
        };
        for line in lines_with(&text, &needle) {
            let rel = p.strip_prefix(root).unwrap_or(p);
            hits.push(format!("{}:{line}", rel.display()));
        }
    }
    assert!(
        hits.is_empty(),
        "{} line(s) point to '{needle}' (use docs/model.md and files inside the repository):\n{}",
        hits.len(),
        hits.join("\n")
    );
}

#[test]
fn the_search_finds_a_pointer() {
    let needle = needle();
    let text = format!("a\nsee {needle}/notes.md §6\nb {needle}\n");
    assert_eq!(lines_with(&text, &needle), vec![2, 3]);
    assert!(lines_with("see docs/model.md §6", &needle).is_empty());
    assert_eq!(
        lines_with(&format!("maps in {needle}/reference-maps"), &needle),
        vec![1]
    );
}
