//! The crate graph and the module graph stay a DAG of concepts (`docs/ARCHITECTURE.md`):
//! no tool crate depends on another tool crate, the libraries depend only downwards
//! (rng ← formats ← trace ← models; cli beside them), and no crate has a cycle between its
//! modules. Read from `cargo metadata` and from the sources themselves, so a new dependency or
//! a new `use` that breaks the layering fails here, naming the edge.

use relume_e2e::repo;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Workspace packages → their workspace-internal dependencies: the normal ones (what ships)
/// or, with `dev`, also those of tests, examples and benches.
fn workspace_graph_of(dev: bool) -> (BTreeMap<String, BTreeSet<String>>, BTreeMap<String, PathBuf>) {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let out = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--no-deps", "--offline"])
        .current_dir(repo())
        .output()
        .expect("run cargo metadata");
    assert!(out.status.success(), "cargo metadata: {}", String::from_utf8_lossy(&out.stderr));
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).expect("cargo metadata JSON");
    let packages = meta["packages"].as_array().expect("packages");
    let names: BTreeSet<String> = packages.iter().map(|p| p["name"].as_str().unwrap().to_owned()).collect();
    let mut graph = BTreeMap::new();
    let mut dirs = BTreeMap::new();
    for p in packages {
        let name = p["name"].as_str().unwrap().to_owned();
        let manifest = PathBuf::from(p["manifest_path"].as_str().unwrap());
        dirs.insert(name.clone(), manifest.parent().unwrap().to_path_buf());
        let deps = p["dependencies"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|d| dev || d["kind"].is_null())
            .map(|d| d["name"].as_str().unwrap().to_owned())
            .filter(|d| names.contains(d))
            .collect();
        graph.insert(name, deps);
    }
    (graph, dirs)
}

fn workspace_graph() -> (BTreeMap<String, BTreeSet<String>>, BTreeMap<String, PathBuf>) {
    workspace_graph_of(false)
}

fn is_tool(dirs: &BTreeMap<String, PathBuf>, package: &str) -> bool {
    dirs[package].parent().is_some_and(|p| p.ends_with("tools"))
}

#[test]
fn no_tool_crate_depends_on_another_tool_crate() {
    // Not even for a test or an example: what two tools share is a library.
    let (graph, dirs) = workspace_graph_of(true);
    let tools: Vec<&String> = graph.keys().filter(|p| is_tool(&dirs, p)).collect();
    assert!(tools.len() >= 8, "expected the eight tools under tools/, found {tools:?}");
    let mut bad = Vec::new();
    for (package, deps) in &graph {
        for dep in deps {
            if is_tool(&dirs, dep) {
                bad.push(format!("{package} → {dep}"));
            }
        }
    }
    assert!(bad.is_empty(), "a crate depends on a tool crate: {bad:?}");
}

#[test]
fn libraries_depend_only_downwards() {
    let (graph, _) = workspace_graph();
    // Each library and what it may use of the workspace (docs/ARCHITECTURE.md).
    let allowed: &[(&str, &[&str])] = &[
        ("relume-rng", &[]),
        ("relume-formats", &[]),
        ("relume-trace", &["relume-rng", "relume-formats"]),
        ("relume-models", &["relume-rng", "relume-formats", "relume-trace"]),
        ("relume-cli", &["relume-formats"]),
        ("relume-compare", &["relume-formats"]),
    ];
    for (library, may) in allowed {
        let deps = graph.get(*library).unwrap_or_else(|| panic!("workspace has no package {library}"));
        for dep in deps {
            assert!(may.contains(&dep.as_str()), "{library} depends on {dep}, which sits above it");
        }
    }
    let relight = &graph["relight"];
    for dep in relight {
        assert!(
            ["relume-models", "relume-formats", "relume-trace", "relume-cli", "relume-rng"].contains(&dep.as_str()),
            "relight depends on {dep}: it should need only models, formats, trace and cli"
        );
    }
}

/// The modules of one crate (`src/a.rs` or `src/a/mod.rs` → `a`) and the sibling modules each
/// one names through `crate::`, outside its `#[cfg(test)]` part.
fn module_edges(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                files.push(p);
            }
        }
    }
    let top = |p: &Path| -> Option<String> {
        let rel = p.strip_prefix(src).unwrap();
        let first = rel.components().next()?.as_os_str().to_str()?.to_owned();
        let name = first.trim_end_matches(".rs").to_owned();
        (name != "lib" && name != "main").then_some(name)
    };
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in &files {
        let Some(from) = top(f) else { continue };
        let text = std::fs::read_to_string(f).unwrap();
        // Comments (doc links included) name modules without depending on them.
        let code: String = text
            .split("#[cfg(test)]")
            .next()
            .unwrap()
            .lines()
            .filter(|l| !l.trim_start().starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n");
        let mut rest = code.as_str();
        while let Some(i) = rest.find("crate::") {
            rest = &rest[i + "crate::".len()..];
            let name: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
            // `crate::{a, b}` names several modules at once.
            let names: Vec<String> = if name.is_empty() && rest.starts_with('{') {
                let group = &rest[1..rest.find('}').unwrap_or(rest.len())];
                group.split(',').filter_map(|s| s.trim().split("::").next().map(|s| s.trim().to_owned())).collect()
            } else {
                vec![name]
            };
            for to in names {
                if !to.is_empty() && to != from {
                    edges.entry(from.clone()).or_default().insert(to);
                }
            }
        }
        edges.entry(from).or_default();
    }
    edges
}

fn find_cycle(edges: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_owned(), 1);
        path.push(n.to_owned());
        for m in edges.get(n).into_iter().flatten() {
            match state.get(m.as_str()).copied().unwrap_or(0) {
                1 => {
                    let start = path.iter().position(|p| p == m).unwrap();
                    let mut cycle = path[start..].to_vec();
                    cycle.push(m.clone());
                    return Some(cycle);
                }
                0 if edges.contains_key(m) => {
                    if let Some(c) = visit(m, edges, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(n.to_owned(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in edges.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(n, edges, &mut state, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn no_crate_has_a_module_cycle() {
    let (_, dirs) = workspace_graph();
    let mut cycles = Vec::new();
    for (package, dir) in &dirs {
        let src = dir.join("src");
        if !src.is_dir() {
            continue;
        }
        if let Some(c) = find_cycle(&module_edges(&src)) {
            cycles.push(format!("{package}: {}", c.join(" → ")));
        }
    }
    assert!(cycles.is_empty(), "module cycles: {cycles:?}");
}

#[test]
fn the_cycle_finder_finds_a_cycle() {
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    edges.entry("model".into()).or_default().insert("transfer".into());
    edges.entry("transfer".into()).or_default().insert("relight".into());
    edges.entry("relight".into()).or_default().insert("model".into());
    edges.entry("view".into()).or_default();
    let cycle = find_cycle(&edges).expect("a cycle");
    assert_eq!(cycle.first(), cycle.last());
    assert_eq!(cycle.len(), 4);
    edges.get_mut("relight").unwrap().clear();
    assert_eq!(find_cycle(&edges), None);
}
