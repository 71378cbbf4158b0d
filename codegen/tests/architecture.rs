//! The library's shape, checked on its source: imports between the
//! top-level modules of `codegen/src` follow the stages one way (no cycle),
//! and only the pipeline (`codegen/src/pipeline/`) drives lowering,
//! certification and AST construction, so the command line and `gains!`
//! cannot assemble two different pipelines (docs/design.md, "Stages").

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The text of a file without line comments (doc links mention other
/// modules without importing them).
fn code(path: &Path) -> String {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The top-level modules of the library and, per module, the others it
/// names through `crate::`.
fn imports() -> BTreeMap<String, BTreeSet<String>> {
    let root = src();
    let mut tops = BTreeSet::new();
    for e in std::fs::read_dir(&root).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_stem().unwrap().to_string_lossy().into_owned();
        if name != "lib" && name != "main" {
            tops.insert(name);
        }
    }
    let mut graph = BTreeMap::new();
    for top in &tops {
        let mut files = Vec::new();
        let dir = root.join(top);
        if dir.is_dir() {
            rust_files(&dir, &mut files);
        } else {
            files.push(root.join(format!("{top}.rs")));
        }
        let mut used = BTreeSet::new();
        for f in files {
            let text = code(&f);
            for (i, _) in text.match_indices("crate::") {
                let rest = &text[i + "crate::".len()..];
                let names: Vec<&str> = if let Some(group) = rest.strip_prefix('{') {
                    let group = &group[..group.find('}').unwrap_or(group.len())];
                    group
                        .split(',')
                        .map(|s| s.trim().split("::").next().unwrap_or("").trim())
                        .collect()
                } else {
                    vec![rest
                        .split(|c: char| !(c.is_alphanumeric() || c == '_'))
                        .next()
                        .unwrap_or("")]
                };
                for n in names {
                    if n != top && tops.contains(n) {
                        used.insert(n.to_string());
                    }
                }
            }
        }
        graph.insert(top.clone(), used);
    }
    graph
}

#[test]
fn imports_between_top_level_modules_have_no_cycle() {
    let graph = imports();
    // Depth-first search for a back edge, reporting the cycle it closes.
    fn visit(
        n: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = path.iter().position(|p| p == n) {
            let mut cycle = path[at..].to_vec();
            cycle.push(n.to_string());
            return Some(cycle);
        }
        if done.contains(n) {
            return None;
        }
        path.push(n.to_string());
        for m in &graph[n] {
            if let Some(c) = visit(m, graph, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(n.to_string());
        None
    }
    let mut done = BTreeSet::new();
    for n in graph.keys() {
        if let Some(cycle) = visit(n, &graph, &mut Vec::new(), &mut done) {
            panic!(
                "import cycle between top-level modules: {}",
                cycle.join(" -> ")
            );
        }
    }
    // The stages as docs/design.md orders them: each imports only stages
    // before it (the algebra engine is under all of them).
    for (stage, forbidden) in [
        (
            "spec",
            &[
                "system", "epp", "place", "derive", "ir", "certify", "emit", "pipeline",
            ][..],
        ),
        (
            "ir",
            &["spec", "system", "derive", "certify", "emit", "pipeline"][..],
        ),
        ("certify", &["emit", "pipeline", "cli"][..]),
        ("emit", &["pipeline", "cli", "simulate", "tune"][..]),
        ("pipeline", &["cli", "simulate", "tune"][..]),
    ] {
        let bad: Vec<&str> = forbidden
            .iter()
            .copied()
            .filter(|f| graph[stage].contains(*f))
            .collect();
        assert!(bad.is_empty(), "`{stage}` imports later stages: {bad:?}");
    }
}

#[test]
fn only_the_pipeline_lowers_certifies_and_builds_function_asts() {
    let root = src();
    let mut files = Vec::new();
    rust_files(&root, &mut files);
    rust_files(&root.join("../../macros/src"), &mut files);
    let calls = [
        "ast::gain(",
        "ast::envelope(",
        "ast::step(",
        "ir::step(",
        "certify::certify(",
        "lowering::program(",
        "lowering::step_model(",
    ];
    let mut found = Vec::new();
    for f in files {
        let rel = f
            .strip_prefix(&root)
            .unwrap_or(&f)
            .to_string_lossy()
            .into_owned();
        if rel.starts_with("pipeline/") || f.file_name().is_some_and(|n| n == "tests.rs") {
            continue;
        }
        let text = code(&f);
        // A file's unit tests may build pieces directly.
        let text = text.split("#[cfg(test)]").next().unwrap_or("");
        for c in calls {
            if text.contains(c) {
                found.push(format!("{rel}: {c}"));
            }
        }
    }
    assert!(
        found.is_empty(),
        "outside codegen/src/pipeline/: {}",
        found.join("; ")
    );
}
