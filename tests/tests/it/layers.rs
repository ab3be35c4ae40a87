//! Layers that only point down, read from the sources' paths: every `crate::` path of a module
//! (its `use` lines and its code, not its comments, re-exports or tests) names a module below its
//! own in the crate's stated order, and the submodules of a module import one another without a
//! circle. The orders are ARCHITECTURE.md's.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A crate's modules, bottom first: each may import only those before it. Modules in one entry
/// (`a|b`) are one layer and import none of each other.
type Layers<'a> = &'a [&'a str];

/// The engine's top-level modules.
const ENGINE: Layers = &[
    "error",
    "progress",
    "base",
    "files",
    "style",
    "dataset",
    "align",
    "provenance",
    "signals",
    "kinematics",
    "metrics",
    "allan",
    "still",
    "outliers",
    "calib",
    "imu_out",
    "report",
    "fleet",
    "pipeline",
    "record",
    "paper",
];

/// The window's crate (`app/gui`), bottom first, and the order inside each of its layers.
const GUI: Layers = &["platform", "model", "plot", "views", "export", "panels", "app", "bench", "web"];
const GUI_INNER: &[(&str, Layers)] = &[
    ("platform", &["fonts", "download", "dialogs", "jobs", "inbox", "training", "rerun_launch"]),
    ("model", &["message", "cursor", "state", "workspace", "calibrators", "fleet"]),
    ("plot", &["decimate"]),
    // The figures: each draws from the registry's shared parts and never imports another.
    ("views", &["allan|biases|compare|density|drift|position|signals|trajectory"]),
    ("export", &["vector", "render", "tum", "figure_set", "menu", "imu", "rerun_hook"]),
    ("panels", &["calibrators|fleet|tables|teaching"]),
];

/// The binary's crate (`app/cli`): the commands are one layer and import none of each other.
const CLI: Layers = &["args", "commands", "cli"];
const CLI_COMMANDS: Layers = &["allan|bench|calibrate|eval|export|figures|merge|open|record|train"];

/// The libtorch helper's crate (`engine/torch`), bottom first.
const TORCH: Layers = &["losses|net", "weights", "torchscript|train"];

/// Items the engine's root re-exports, by the module that defines them.
const ENGINE_ROOT: &[(&str, &str)] = &[
    ("Sensor", "base"),
    ("Variant", "base"),
    ("Vec3", "base"),
    ("Sequence", "dataset"),
    ("Prepared", "signals"),
    ("Error", "error"),
    ("Result", "error"),
    ("Warning", "error"),
    ("EvalOptions", "report"),
    ("Evaluation", "report"),
    ("Report", "report"),
];

/// The source of every module under `root`, by path (`dataset/euroc`; a `mod.rs` is its folder),
/// without comments, re-exports and the unit tests at the end.
fn modules(root: &Path) -> BTreeMap<String, String> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).expect("reads the sources").flatten() {
            let path = entry.path();
            if path.is_dir() {
                walk(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    let mut files = Vec::new();
    walk(root, &mut files);
    let mut out = BTreeMap::new();
    for file in files {
        let rel = file.strip_prefix(root).expect("under the root").with_extension("");
        let mut parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
        if matches!(parts.last().map(String::as_str), Some("mod" | "lib" | "main")) {
            parts.pop();
        }
        if parts.is_empty() {
            continue;
        }
        let text = std::fs::read_to_string(&file).expect("reads a source");
        let text = text.split("#[cfg(test)]\nmod tests").next().unwrap_or_default();
        let code: Vec<&str> = text
            .lines()
            .filter(|l| {
                let l = l.trim_start();
                !l.starts_with("//") && !l.starts_with("pub use ") && !l.starts_with("pub(crate) use ")
            })
            .collect();
        out.insert(parts.join("/"), code.join("\n"));
    }
    out
}

/// The `prefix::a::b` paths of `code` as their parts, groups (`prefix::{a, b::c}`) expanded.
fn paths(code: &str, prefix: &str) -> Vec<Vec<String>> {
    let ident = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(at) = rest.find(prefix) {
        let before = rest[..at].chars().next_back();
        rest = &rest[at + prefix.len()..];
        if before.is_some_and(ident) {
            continue;
        }
        if let Some(group) = rest.strip_prefix('{') {
            let inner = &group[..group.find('}').unwrap_or(group.len())];
            for item in inner.split(',') {
                let parts: Vec<String> = item.trim().split("::").map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect();
                if !parts.is_empty() {
                    out.push(parts);
                }
            }
            continue;
        }
        let end = rest.find(|c: char| !(ident(c) || c == ':')).unwrap_or(rest.len());
        let parts: Vec<String> = rest[..end].split("::").filter(|s| !s.is_empty()).map(str::to_string).collect();
        if !parts.is_empty() {
            out.push(parts);
        }
    }
    out
}

/// What each module imports: other modules, by path.
fn imports(modules: &BTreeMap<String, String>, root_items: &[(&str, &str)]) -> BTreeMap<String, BTreeSet<String>> {
    let known: BTreeSet<&str> = modules.keys().map(String::as_str).collect();
    // The longest module path that `parts` starts with.
    let resolve =
        |parts: &[String]| -> Option<String> { (1..=parts.len()).rev().map(|n| parts[..n].join("/")).find(|p| known.contains(p.as_str())) };
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (name, code) in modules {
        let deps = out.entry(name.clone()).or_default();
        for parts in paths(code, "crate::") {
            let target = match root_items.iter().find(|(item, _)| *item == parts[0]) {
                Some((_, module)) => Some(module.to_string()),
                None => resolve(&parts),
            };
            deps.extend(target.filter(|t| t != name));
        }
        let parent: Vec<String> = name.split('/').map(str::to_string).collect();
        let parent = &parent[..parent.len() - 1];
        for parts in paths(code, "super::") {
            let full: Vec<String> = parent.iter().cloned().chain(parts).collect();
            // A child's use of its parent's own items (the types a `mod.rs` holds) is not a layer.
            deps.extend(resolve(&full).filter(|t| t != name && !name.starts_with(&format!("{t}/"))));
        }
    }
    out
}

/// A circle among the modules `edges` joins, if there is one.
fn circle(edges: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        match state.get(n) {
            Some(1) => return Some(stack[stack.iter().position(|s| s == n).unwrap_or(0)..].to_vec()),
            Some(_) => return None,
            None => {}
        }
        state.insert(n.to_string(), 1);
        stack.push(n.to_string());
        for m in edges.get(n).into_iter().flatten() {
            if let Some(c) = visit(m, edges, state, stack) {
                return Some(c);
            }
        }
        stack.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    edges.keys().find_map(|n| visit(n, edges, &mut state, &mut Vec::new()))
}

/// The place of module `name` in `layers`.
fn rank(layers: Layers, name: &str) -> Option<usize> {
    layers.iter().position(|l| l.split('|').any(|n| n == name))
}

/// Checks that `src`'s modules import only down the order `layers` states (one entry per
/// top-level module; `nested`, the order inside a top-level module, where one is stated) and
/// that no modules import one another in a circle; `least` imports must be found (a reader that
/// finds none would pass anything).
fn check(src: &Path, layers: Layers, nested: &[(&str, Layers)], root_items: &[(&str, &str)], least: usize) {
    let modules = modules(src);
    let edges = imports(&modules, root_items);
    assert!(edges.values().map(BTreeSet::len).sum::<usize>() >= least, "{}: too few imports found to be read right", src.display());
    let part = |m: &str, k: usize| m.split('/').nth(k).map(str::to_string);
    let mut wrong = Vec::new();
    for (from, deps) in &edges {
        let top = part(from, 0).unwrap_or_default();
        let Some(r) = rank(layers, &top) else {
            wrong.push(format!("{from}: not in the stated order"));
            continue;
        };
        let inner = nested.iter().find(|(t, _)| *t == top).map(|(_, l)| *l);
        for to in deps {
            let below = if part(to, 0).as_deref() != Some(&top) {
                rank(layers, &part(to, 0).unwrap_or_default()).is_some_and(|t| t < r)
            } else {
                // Inside one top-level module: by its stated order (its root above all of it).
                let Some(inner) = inner else { continue };
                let place = |m: &str| part(m, 1).map_or(Some(usize::MAX), |p| rank(inner, &p));
                match (place(from), place(to)) {
                    (Some(f), Some(t)) => t < f,
                    _ => {
                        wrong.push(format!("{from} or {to}: not in the stated order of {top}"));
                        continue;
                    }
                }
            };
            if !below {
                wrong.push(format!("{from} imports {to}, which is not below it"));
            }
        }
    }
    assert!(wrong.is_empty(), "{}:\n{}", src.display(), wrong.join("\n"));
    if let Some(c) = circle(&edges) {
        panic!("{}: a circle of imports: {}", src.display(), c.join(" → "));
    }
}

fn crate_src(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(name).join("src")
}

#[test]
fn the_engine_imports_only_down_its_layers() {
    check(&crate_src("engine"), ENGINE, &[], ENGINE_ROOT, 100);
}

#[test]
fn the_libtorch_helper_imports_only_down_its_layers() {
    check(&crate_src("engine/torch"), TORCH, &[], &[], 4);
}

#[test]
fn the_window_imports_only_down_its_layers_and_no_figure_imports_another() {
    check(&crate_src("app/gui"), GUI, GUI_INNER, &[("DriftlabApp", "app")], 90);
}

#[test]
fn the_binary_imports_only_down_its_layers_and_no_command_imports_another() {
    check(&crate_src("app/cli"), CLI, &[("commands", CLI_COMMANDS)], &[], 10);
}

#[test]
fn a_module_that_imports_up_is_caught() {
    let tmp = tempfile::tempdir().expect("tmp");
    let src = tmp.path();
    std::fs::create_dir(src.join("dataset")).expect("mkdir");
    std::fs::write(src.join("lib.rs"), "pub mod base; pub mod dataset;").expect("write");
    std::fs::write(src.join("dataset/mod.rs"), "use crate::base::X;\nmod a; mod b;").expect("write");
    std::fs::write(src.join("dataset/a.rs"), "use super::b::Y;").expect("write");
    std::fs::write(src.join("dataset/b.rs"), "fn f() { super::a::g() }").expect("write");
    std::fs::write(src.join("base.rs"), "use crate::{error::E, dataset::Sequence};").expect("write");
    let up = std::panic::catch_unwind(|| check(src, &["base", "dataset"], &[], &[], 2)).expect_err("base imports dataset");
    let up = up.downcast_ref::<String>().cloned().unwrap_or_default();
    assert!(up.contains("base imports dataset, which is not below it"), "{up}");
    std::fs::write(src.join("base.rs"), "").expect("write");
    let round = std::panic::catch_unwind(|| check(src, &["base", "dataset"], &[], &[], 2)).expect_err("a and b import each other");
    let round = round.downcast_ref::<String>().cloned().unwrap_or_default();
    assert!(round.contains("a circle of imports") && round.contains("dataset/a") && round.contains("dataset/b"), "{round}");
    // Stated as one layer, the two may not import each other at all.
    let apart = std::panic::catch_unwind(|| check(src, &["base", "dataset"], &[("dataset", &["a|b"])], &[], 2)).expect_err("one layer");
    let apart = apart.downcast_ref::<String>().cloned().unwrap_or_default();
    assert!(apart.contains("dataset/a imports dataset/b, which is not below it"), "{apart}");
}
