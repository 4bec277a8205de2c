//! The workflow crate's import order, as a test: ARCHITECTURE.md documents `job` → `decision`
//! → `selection` → `single` → `calibrate` → `shared` (each module may use the ones after it, never one before it; the
//! crate root's `Error` and `Result` are for all), and within a folder of modules (`job/`) no two sibling files may import each other in a
//! circle. The test reads the `crate::…` and `super::…` paths of `src/**/*.rs` (comments
//! skipped), so a new import against the order fails here rather than in review.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The documented order, from the top (may import everything below) to the bottom.
const LAYERS: [&str; 6] = [
    "job",
    "decision",
    "selection",
    "single",
    "calibrate",
    "shared",
];

/// Items of the crate root that every module may use.
const ROOT_ITEMS: [&str; 2] = ["Error", "Result"];

/// Every `.rs` file under `dir`, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).expect("read src/") {
            let path = entry.expect("a directory entry").path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

/// The file's code without its comments (line comments and doc comments: doc links name
/// modules without importing them).
fn code_of(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The identifiers that follow each occurrence of `prefix` (e.g. `crate::` → `job`).
fn names_after(code: &str, prefix: &str) -> BTreeSet<String> {
    code.match_indices(prefix)
        .filter(|(i, _)| {
            // A whole path segment: not `foo_crate::` or `my_super::`.
            !code[..*i]
                .chars()
                .next_back()
                .is_some_and(|c| c.is_alphanumeric() || c == '_')
        })
        .map(|(i, _)| {
            code[i + prefix.len()..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect::<String>()
        })
        .filter(|n| !n.is_empty())
        .collect()
}

/// The top-level module a file of `src/` belongs to (`None` for `lib.rs`, which declares them
/// all, and for this file).
fn top_module(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).ok()?;
    let first = rel.components().next()?.as_os_str().to_str()?;
    let name = first.strip_suffix(".rs").unwrap_or(first);
    (name != "lib" && name != "layering").then(|| name.to_string())
}

/// Violations of the order: `file imports crate::module`, where the module is not below the
/// file's own, or is not in the documented order at all.
fn order_violations(src: &Path) -> Vec<String> {
    let rank = |m: &str| LAYERS.iter().position(|l| *l == m);
    let mut out = Vec::new();
    for file in rust_files(src) {
        let Some(own) = top_module(src, &file) else {
            continue;
        };
        let code = code_of(&std::fs::read_to_string(&file).expect("read a source file"));
        let shown = file
            .strip_prefix(src)
            .unwrap_or(&file)
            .display()
            .to_string();
        let Some(own_rank) = rank(&own) else {
            out.push(format!(
                "src/{shown}: module `{own}` is not in the documented order"
            ));
            continue;
        };
        for used in names_after(&code, "crate::") {
            if ROOT_ITEMS.contains(&used.as_str()) {
                continue;
            }
            match rank(&used) {
                Some(r) if r > own_rank || used == own => {}
                Some(_) => out.push(format!(
                    "src/{shown} ({own}) imports crate::{used}, which the order puts above it"
                )),
                None => out.push(format!(
                    "src/{shown} imports crate::{used}, which is not in the documented order"
                )),
            }
        }
    }
    out
}

/// Circles among sibling files of one folder (`a.rs` uses `super::b`, `b.rs` uses `super::a`,
/// directly or through others); `mod.rs` is the folder's parent module, not a sibling.
fn sibling_cycles(src: &Path) -> Vec<String> {
    let mut by_dir: BTreeMap<PathBuf, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for file in rust_files(src) {
        let (Some(dir), Some(stem)) = (file.parent(), file.file_stem().and_then(|s| s.to_str()))
        else {
            continue;
        };
        if dir == src || stem == "mod" {
            continue;
        }
        let code = code_of(&std::fs::read_to_string(&file).expect("read a source file"));
        by_dir
            .entry(dir.to_path_buf())
            .or_default()
            .insert(stem.to_string(), names_after(&code, "super::"));
    }
    let mut out = Vec::new();
    for (dir, graph) in by_dir {
        // Depth-first search from every file; a path back to the start is a circle.
        for start in graph.keys() {
            let mut stack: Vec<Vec<&String>> = vec![vec![start]];
            let mut seen = BTreeSet::new();
            while let Some(path) = stack.pop() {
                let last = path[path.len() - 1];
                for next in graph.get(last).into_iter().flatten() {
                    if !graph.contains_key(next) {
                        continue; // the parent module's items, not a sibling
                    }
                    if next == start {
                        let names: Vec<&str> = path.iter().map(|s| s.as_str()).collect();
                        out.push(format!(
                            "{}: {} → {start}",
                            dir.display(),
                            names.join(" → ")
                        ));
                    } else if seen.insert(next) {
                        let mut longer = path.clone();
                        longer.push(next);
                        stack.push(longer);
                    }
                }
            }
        }
    }
    out
}

#[test]
fn modules_import_only_below_them_in_the_documented_order() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let bad = order_violations(&src);
    assert!(
        bad.is_empty(),
        "imports against `job → decision → selection → single → shared`:\n{}",
        bad.join("\n")
    );
}

#[test]
fn no_sibling_modules_import_each_other_in_a_circle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let cycles = sibling_cycles(&src);
    assert!(cycles.is_empty(), "import circles:\n{}", cycles.join("\n"));
}

#[test]
fn the_checks_see_an_import_against_the_order_and_a_circle() {
    // A scratch tree with one upward import and one circle: both checks must report them.
    let root = std::env::temp_dir().join(format!("layering-{}", std::process::id()));
    let src = root.join("src");
    std::fs::create_dir_all(src.join("job")).unwrap();
    std::fs::write(src.join("shared.rs"), "use crate::job::Options;\n").unwrap();
    std::fs::write(
        src.join("job").join("a.rs"),
        "use super::b::f; // crate::cmd\n",
    )
    .unwrap();
    std::fs::write(src.join("job").join("b.rs"), "use super::a::g;\n").unwrap();
    std::fs::write(src.join("job").join("mod.rs"), "use crate::shared::x;\n").unwrap();
    let order = order_violations(&src);
    let cycles = sibling_cycles(&src);
    std::fs::remove_dir_all(&root).unwrap();
    assert_eq!(order.len(), 1, "{order:?}");
    assert!(
        order[0].contains("shared.rs (shared) imports crate::job"),
        "{order:?}"
    );
    assert!(
        !cycles.is_empty() && cycles[0].contains("a → b → a"),
        "{cycles:?}"
    );
}
