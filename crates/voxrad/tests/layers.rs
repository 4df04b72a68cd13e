//! The library's architecture, checked from its source (docs/architecture.md):
//!
//! * every module belongs to a layer, and uses nothing from a layer above its own:
//!   `base → geom → scene → voxels → transport → output → pipeline`;
//! * no module uses another that uses it back, directly or around a circle;
//! * no source file holds more than about 800 lines of code, tests apart.
//!
//! A module's uses are the `crate::` and `super::` paths of its code (comments, doc
//! comments and test code left out), each resolved to the file that defines the item,
//! through the layers' re-exports. Only this crate's source is read: no build tool is
//! needed, so CI runs it with the other tests.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, lowest first.
const LAYERS: [&str; 7] = [
    "base",
    "geom",
    "scene",
    "voxels",
    "transport",
    "output",
    "pipeline",
];

/// Most lines of code a source file may hold, blank lines, comments and tests apart.
const MAX_CODE_LINES: usize = 800;

/// A module: its path from the crate root (`["transport", "sweep"]`), its file, and its
/// code with comments and tests removed.
struct Module {
    path: Vec<String>,
    file: PathBuf,
    code: String,
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn modules() -> Vec<Module> {
    let mut files = Vec::new();
    let mut stack = vec![src()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
        .into_iter()
        .filter_map(|file| {
            let rel = file.strip_prefix(src()).unwrap().with_extension("");
            let mut path: Vec<String> = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            if matches!(path.last().map(String::as_str), Some("mod" | "lib")) {
                path.pop();
            }
            // Test-only files: `tests.rs`, `testdata.rs`, `testing.rs` beside the code.
            if matches!(
                path.last().map(String::as_str),
                Some("tests" | "testdata" | "testing")
            ) {
                return None;
            }
            let text = std::fs::read_to_string(&file).unwrap();
            Some(Module {
                path,
                file,
                code: code_of(&text),
            })
        })
        .collect()
}

/// `text` without comments and without its `#[cfg(test)]` items.
fn code_of(text: &str) -> String {
    let mut out = String::new();
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        let trimmed = line.trim_start();
        if trimmed.starts_with("#[cfg(test)]") {
            // Skip the item that follows: to its closing brace at its own indentation, or
            // a one-line declaration (`mod tests;`).
            let Some(item) = lines.next() else { break };
            if item.trim_end().ends_with(';') {
                continue;
            }
            let indent = item.len() - item.trim_start().len();
            let close = format!("{}}}", " ".repeat(indent));
            for l in lines.by_ref() {
                if l.trim_end() == close {
                    break;
                }
            }
            continue;
        }
        let code = match line.find("//") {
            // A `//` inside a string literal is rare in this crate's paths; strings
            // holding `crate::` are not expected.
            Some(i) => &line[..i],
            None => line,
        };
        out.push_str(code);
        out.push('\n');
    }
    out
}

/// Lines of code: not blank, not only a comment.
fn code_lines(text: &str) -> usize {
    code_of(text)
        .lines()
        .filter(|l| !l.trim().is_empty())
        .count()
}

/// Every path a module's code names: `use` trees flattened, and inline paths.
fn paths(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    // `use` statements, possibly over several lines, with nested braces.
    let mut rest = code;
    while let Some(i) = find_use(rest) {
        let tail = &rest[i..];
        let end = tail.find(';').unwrap_or(tail.len());
        let tree: String = tail[..end].split_whitespace().collect::<Vec<_>>().join(" ");
        let tree = tree.trim_start_matches("use ").trim();
        flatten("", tree, &mut out);
        rest = &tail[end..];
    }
    // Inline paths: `crate::a::b` and `super::a` anywhere in the code.
    for start in ["crate::", "super::"] {
        let mut at = 0;
        while let Some(i) = code[at..].find(start) {
            let i = at + i;
            let boundary = i == 0
                || !code[..i]
                    .chars()
                    .next_back()
                    .is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':');
            let len = code[i..]
                .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                .unwrap_or(code.len() - i);
            if boundary {
                out.push(code[i..i + len].trim_end_matches(':').to_string());
            }
            at = i + len.max(1);
        }
    }
    out
}

/// The byte offset of the next `use` statement in `code`.
fn find_use(code: &str) -> Option<usize> {
    let mut at = 0;
    while let Some(i) = code[at..].find("use ") {
        let i = at + i;
        let before = code[..i].trim_end_matches([' ', '\t']);
        let line_start = before.is_empty()
            || before.ends_with('\n')
            || before.ends_with("pub")
            || before.ends_with(')')
            || before.ends_with('{')
            || before.ends_with('}')
            || before.ends_with(';');
        if line_start {
            return Some(i);
        }
        at = i + 4;
    }
    None
}

/// Flatten a use tree (`a::{b, c::{d, e}}`) into paths.
fn flatten(prefix: &str, tree: &str, out: &mut Vec<String>) {
    let tree = tree.trim();
    match tree.find('{') {
        None => {
            let leaf = tree.split(" as ").next().unwrap_or(tree).trim();
            let path = format!("{prefix}{leaf}");
            out.push(path.trim_end_matches("::self").to_string());
        }
        Some(i) => {
            let head = &tree[..i];
            let body = &tree[i + 1..tree.rfind('}').unwrap_or(tree.len())];
            let mut depth = 0;
            let mut part = String::new();
            for c in body.chars() {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        flatten(&format!("{prefix}{head}"), &part, out);
                        part.clear();
                        continue;
                    }
                    _ => {}
                }
                part.push(c);
            }
            if !part.trim().is_empty() {
                flatten(&format!("{prefix}{head}"), &part, out);
            }
        }
    }
}

/// The modules, by path, and each module's re-exports: name → the path it re-exports.
struct Crate {
    files: BTreeMap<Vec<String>, PathBuf>,
    reexports: BTreeMap<Vec<String>, BTreeMap<String, Vec<String>>>,
}

impl Crate {
    fn new(modules: &[Module]) -> Crate {
        let files = modules
            .iter()
            .map(|m| (m.path.clone(), m.file.clone()))
            .collect();
        let mut reexports: BTreeMap<Vec<String>, BTreeMap<String, Vec<String>>> = BTreeMap::new();
        for m in modules {
            for line in m.code.split(';') {
                let line = line.trim();
                let Some(tree) = line.strip_prefix("pub use ") else {
                    continue;
                };
                let mut flat = Vec::new();
                flatten("", tree, &mut flat);
                for path in flat {
                    let target = absolute(&m.path, &path);
                    let name = target.last().cloned().unwrap_or_default();
                    reexports
                        .entry(m.path.clone())
                        .or_default()
                        .insert(name, target);
                }
            }
        }
        Crate { files, reexports }
    }

    /// The module whose file defines what `path` (absolute) names.
    fn resolve(&self, path: &[String]) -> Option<Vec<String>> {
        let mut seen = 0;
        let mut path = path.to_vec();
        loop {
            // The longest prefix that is a module.
            let mut k = path.len();
            while k > 0 && !self.files.contains_key(&path[..k]) {
                k -= 1;
            }
            let module = path[..k].to_vec();
            // A name the module re-exports is defined where the re-export points.
            if let Some(next) = path.get(k) {
                if let Some(target) = self.reexports.get(&module).and_then(|r| r.get(next)) {
                    seen += 1;
                    if seen > 16 {
                        return Some(module);
                    }
                    let mut redirected = target.clone();
                    redirected.extend_from_slice(&path[k + 1..]);
                    path = redirected;
                    continue;
                }
            }
            return Some(module);
        }
    }
}

/// `path` as written in module `at` (`crate::`, `super::`, `self::` or a child's name),
/// from the crate root, without the `crate` segment.
fn absolute(at: &[String], path: &str) -> Vec<String> {
    let mut parts: Vec<&str> = path.split("::").filter(|p| !p.is_empty()).collect();
    let mut base: Vec<String> = match parts.first() {
        Some(&"crate") => {
            parts.remove(0);
            Vec::new()
        }
        Some(&"super") | Some(&"self") => at.to_vec(),
        // A child module named without `self::` (in a mod.rs: `use entry::Entry`).
        _ => at.to_vec(),
    };
    while let Some(&first) = parts.first() {
        match first {
            "super" => {
                base.pop();
            }
            "self" => {}
            _ => break,
        }
        parts.remove(0);
    }
    base.extend(parts.iter().map(|p| p.to_string()));
    base
}

fn layer(path: &[String]) -> Option<usize> {
    let top = path.first()?;
    LAYERS.iter().position(|l| l == top)
}

/// Every module's uses of other modules, resolved to the files that define the items.
fn graph(modules: &[Module], krate: &Crate) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let mut graph = BTreeMap::new();
    for m in modules {
        let mut uses = BTreeSet::new();
        for path in paths(&m.code) {
            let first = path.split("::").next().unwrap_or("");
            let relative = !matches!(first, "crate" | "super" | "self");
            let target = absolute(&m.path, &path);
            // A bare path names this crate's module only if it is a child module.
            if relative
                && !krate
                    .files
                    .contains_key(&target[..target.len().min(m.path.len() + 1)])
            {
                continue;
            }
            if let Some(module) = krate.resolve(&target)
                && module != m.path
                && !module.is_empty()
            {
                uses.insert(module);
            }
        }
        graph.insert(m.path.clone(), uses);
    }
    graph
}

#[test]
fn no_module_uses_a_layer_above_its_own() {
    let modules = modules();
    let krate = Crate::new(&modules);
    let graph = graph(&modules, &krate);
    let mut wrong = Vec::new();
    for (module, uses) in &graph {
        if module.is_empty() {
            continue; // the crate root re-exports every layer
        }
        let own = layer(module).unwrap_or_else(|| panic!("{module:?} is in no layer"));
        for used in uses {
            if layer(used).is_some_and(|l| l > own) {
                wrong.push(format!("{} uses {}", module.join("::"), used.join("::")));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "uses of a higher layer:\n{}",
        wrong.join("\n")
    );
    // The check sees what it should: the voxeliser uses the scene and the geometry.
    let voxelize = &graph[&vec!["voxels".to_string(), "voxelize".to_string()]];
    assert!(voxelize.contains(&vec!["scene".to_string(), "model".to_string()]));
    assert!(
        graph[&vec!["transport".to_string(), "solve".to_string()]]
            .contains(&vec!["transport".to_string(), "sweep".to_string()])
    );
}

#[test]
fn no_two_modules_use_each_other() {
    let modules = modules();
    let krate = Crate::new(&modules);
    let graph = graph(&modules, &krate);
    // Depth-first search for a circle, reporting the first one found.
    fn visit(
        node: &Vec<String>,
        graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        state: &mut BTreeMap<Vec<String>, u8>,
        trail: &mut Vec<Vec<String>>,
    ) -> Option<Vec<Vec<String>>> {
        match state.get(node) {
            Some(2) => return None,
            Some(1) => {
                let start = trail.iter().position(|n| n == node).unwrap_or(0);
                let mut circle = trail[start..].to_vec();
                circle.push(node.clone());
                return Some(circle);
            }
            _ => {}
        }
        state.insert(node.clone(), 1);
        trail.push(node.clone());
        for next in graph.get(node).into_iter().flatten() {
            if next.is_empty() {
                continue;
            }
            if let Some(circle) = visit(next, graph, state, trail) {
                return Some(circle);
            }
        }
        trail.pop();
        state.insert(node.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for node in graph.keys().filter(|n| !n.is_empty()) {
        if let Some(circle) = visit(node, &graph, &mut state, &mut Vec::new()) {
            let names: Vec<String> = circle.iter().map(|n| n.join("::")).collect();
            panic!("modules using each other: {}", names.join(" -> "));
        }
    }
}

#[test]
fn no_file_holds_more_than_one_concept_s_worth_of_code() {
    let mut long = Vec::new();
    for m in modules() {
        let lines = code_lines(&std::fs::read_to_string(&m.file).unwrap());
        if lines > MAX_CODE_LINES {
            long.push(format!("{}: {lines} lines of code", m.file.display()));
        }
    }
    assert!(long.is_empty(), "files to split:\n{}", long.join("\n"));
}

#[test]
fn the_checks_read_paths_as_rust_does() {
    let mut out = Vec::new();
    flatten("", "crate::a::{b, c::{d, e as f}, self}", &mut out);
    assert_eq!(
        out,
        [
            "crate::a::b",
            "crate::a::c::d",
            "crate::a::c::e",
            "crate::a"
        ]
    );
    let at = vec![
        "transport".to_string(),
        "sweep".to_string(),
        "pair".to_string(),
    ];
    assert_eq!(
        absolute(&at, "super::entry::Entry"),
        ["transport", "sweep", "entry", "Entry"]
    );
    assert_eq!(absolute(&at, "crate::geom::lines"), ["geom", "lines"]);
    let code = code_of(
        "use crate::a::B; // crate::c::D\n#[cfg(test)]\nmod tests {\n    use crate::e;\n}\nfn f() { crate::g::h(); }\n",
    );
    let found = paths(&code);
    assert!(found.contains(&"crate::a::B".to_string()), "{found:?}");
    assert!(found.contains(&"crate::g::h".to_string()), "{found:?}");
    assert!(
        !found.iter().any(|p| p.contains("::c") || p.contains("::e")),
        "{found:?}"
    );
}
