//! The repository's shape, read from its files: no `.rs` file under `src/` over 700 lines,
//! `README.md` at most 400, and no import circle between the modules of `src/`.
//!
//! The module graph: a file's module comes from its path (`src/a/b.rs` and `src/a/b/mod.rs`
//! are `a::b`, `src/lib.rs` the crate; an inline module counts as its file's). Comments and
//! string literals are left out, and so is whatever a `#[cfg(test)]` guards (a `mod tests {…}`
//! block, or a `mod tests;` whose file is then skipped). A module has an edge to the deepest
//! existing module a path in it names: the leaves of its `use` trees (from `crate`, `super`,
//! `self`, or a child's name as in `use model::X`), and its other paths from `crate::`,
//! `super::` or `self::`. The rule for ancestors: an edge to the module itself or to one of
//! its ancestors is dropped (a child naming what its parent declares or re-exports is the
//! ordinary layout), so `super::Item` is no edge and `super::sibling::Item` is an edge to the
//! sibling. Every circle is reported once, with the path that makes each step.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

type Module = Vec<String>;

const MAX_SRC_LINES: usize = 700;
const MAX_README_LINES: usize = 400;

#[test]
fn files_stay_short_and_modules_import_no_circles() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut sources = BTreeMap::new();
    rust_files(root, &root.join("src"), &mut sources);
    let mut problems = Vec::new();
    for (name, text) in &sources {
        let lines = text.lines().count();
        if lines > MAX_SRC_LINES {
            problems.push(format!("{name} has {lines} lines (over {MAX_SRC_LINES})"));
        }
    }
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap().lines().count();
    if readme > MAX_README_LINES {
        problems.push(format!("README.md has {readme} lines (over {MAX_README_LINES})"));
    }
    problems.extend(import_cycles(&sources).into_iter().map(|cycle| format!("import circle: {cycle}")));
    assert!(problems.is_empty(), "the layout has {} problems:\n  {}", problems.len(), problems.join("\n  "));
}

/// The `.rs` files below `dir`, by their names from `root` (`src/a/b.rs`), with their text.
fn rust_files(root: &Path, dir: &Path, out: &mut BTreeMap<String, String>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(root, &path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            let name = path.strip_prefix(root).unwrap().to_string_lossy().replace('\\', "/");
            out.insert(name, std::fs::read_to_string(&path).unwrap());
        }
    }
}

/// The module of a file named from the repository's root (`src/a/b/mod.rs` → `a::b`).
fn module_of(name: &str) -> Module {
    let mut m: Module = name.trim_start_matches("src/").trim_end_matches(".rs").split('/').map(String::from).collect();
    if matches!(m.last().map(String::as_str), Some("mod")) || m == ["lib"] || m == ["main"] {
        m.pop();
    }
    m
}

fn show(m: &[String]) -> String {
    if m.is_empty() { "crate".into() } else { m.join("::") }
}

/// The circles of the module graph of `sources` (file name → text), each as
/// `a → (path) b → … → a`.
fn import_cycles(sources: &BTreeMap<String, String>) -> Vec<String> {
    let mut code = BTreeMap::new();
    let mut test_only = BTreeSet::new();
    for (name, text) in sources {
        let module = module_of(name);
        let (kept, tests) = without_tests(&tokens(text));
        test_only.extend(tests.into_iter().map(|t| [module.clone(), vec![t]].concat()));
        code.entry(module).or_insert_with(Vec::new).extend(paths(&kept));
    }
    code.retain(|m, _| !test_only.iter().any(|t| m.starts_with(t)));
    let modules: BTreeSet<Module> = code.keys().cloned().collect();
    let index = |m: &Module| modules.iter().position(|n| n == m).unwrap();
    let mut graph = Graph { names: modules.iter().map(|m| show(m)).collect(), edges: BTreeMap::new() };
    for (module, paths) in &code {
        for (path, relative) in paths {
            let Some(to) = resolve(module, path, *relative, &modules) else { continue };
            if !module.starts_with(&to) {
                graph.edges.entry((index(module), index(&to))).or_insert(path.join("::"));
            }
        }
    }
    graph.cycles()
}

/// The modules, and for each edge `(from, to)` the first path that makes it.
struct Graph {
    names: Vec<String>,
    edges: BTreeMap<(usize, usize), String>,
}

impl Graph {
    /// Every circle once: from its least module through greater ones, only through modules
    /// that lead back to the start (at most 100 circles, should a tangle have very many).
    fn cycles(&self) -> Vec<String> {
        let mut found = Vec::new();
        for start in 0..self.names.len() {
            let mut back = BTreeSet::from([start]);
            loop {
                let into = |&(&(from, to), _): &(&(usize, usize), &String)| from > start && back.contains(&to);
                let more: BTreeSet<usize> = self.edges.iter().filter(into).map(|e| e.0.0).collect();
                if more.is_subset(&back) {
                    break;
                }
                back.extend(more);
            }
            self.walk(&back, &mut vec![start], &mut found);
        }
        found
    }

    /// Extends `path` depth first, recording each return to its start.
    fn walk(&self, back: &BTreeSet<usize>, path: &mut Vec<usize>, found: &mut Vec<String>) {
        let (start, at) = (path[0], *path.last().unwrap());
        for &(_, next) in self.edges.range((at, start)..(at + 1, 0)).map(|e| e.0) {
            if !back.contains(&next) || found.len() >= 100 {
                continue;
            }
            if next == start {
                let mut ring = self.names[start].clone();
                for (k, &to) in path.iter().skip(1).chain([&start]).enumerate() {
                    ring += &format!(" → ({}) {}", self.edges[&(path[k], to)], self.names[to]);
                }
                found.push(ring);
            } else if !path.contains(&next) {
                path.push(next);
                self.walk(back, path, found);
                path.pop();
            }
        }
    }
}

/// The deepest module of `modules` that `path` names from `module`; a `relative` path (a
/// `use` tree's) may start with a child's name.
fn resolve(module: &[String], path: &[String], relative: bool, modules: &BTreeSet<Module>) -> Option<Module> {
    let mut at = match path.first()?.as_str() {
        "crate" => Vec::new(),
        "self" | "super" => module.to_vec(),
        _ if relative && modules.contains(&[module, &path[..1]].concat()) => module.to_vec(),
        _ => return None,
    };
    for segment in path {
        match segment.as_str() {
            "crate" | "self" => {}
            "super" => _ = at.pop()?,
            _ => {
                at.push(segment.clone());
                if !modules.contains(&at) {
                    at.pop();
                    break;
                }
            }
        }
    }
    Some(at)
}

/// The paths of `tokens`, as segments: each `use` tree's leaves (`true`: relative), and the
/// others that start `crate::`, `super::` or `self::`.
fn paths(tokens: &[&str]) -> Vec<(Vec<String>, bool)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < tokens.len() {
        let name = |k: usize| tokens.get(k).is_some_and(|t| t.starts_with(|c: char| c.is_alphanumeric() || c == '_'));
        if tokens[i] == "use" {
            let end = tokens[i..].iter().position(|t| *t == ";").map_or(tokens.len(), |e| i + e);
            expand(&[], &tokens[i + 1..end], &mut out);
            i = end;
        } else if matches!(tokens[i], "crate" | "super" | "self") && (i == 0 || tokens[i - 1] != "::") {
            let mut end = i;
            while tokens.get(end + 1) == Some(&"::") && name(end + 2) {
                end += 2;
            }
            if end > i {
                out.push((tokens[i..=end].iter().step_by(2).map(|t| t.to_string()).collect(), false));
            }
            i = end;
        }
        i += 1;
    }
    out
}

/// The leaves of the `use` tree `tree` under `prefix`: `a::{b, c::{d as e}}` → `a::b`, `a::c::d`.
fn expand(prefix: &[String], tree: &[&str], out: &mut Vec<(Vec<String>, bool)>) {
    let open = tree.iter().position(|t| *t == "{").unwrap_or(tree.len());
    let own = tree[..open].iter().take_while(|t| **t != "as").filter(|t| !matches!(**t, "::" | "*"));
    let head: Vec<String> = prefix.iter().cloned().chain(own.map(|t| t.to_string())).collect();
    if open == tree.len() {
        return out.push((head, true));
    }
    let mut depth = 0;
    for part in tree[open + 1..tree.len() - 1].split(|t| {
        depth += (*t == "{") as i32 - (*t == "}") as i32;
        *t == "," && depth == 0
    }) {
        if !part.is_empty() {
            expand(&head, part, out);
        }
    }
}

/// The tokens of `text`: names, `::` and other single characters, without whitespace,
/// comments, and string and character literals (lifetimes kept).
fn tokens(text: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = text;
    let name = |c: char| c.is_alphanumeric() || c == '_' || c == '$';
    while let Some(c) = rest.chars().next() {
        let hashes = rest.strip_prefix('r').map(|r| r.len() - r.trim_start_matches('#').len());
        let (len, keep) = if c.is_whitespace() {
            (c.len_utf8(), false)
        } else if rest.starts_with("//") {
            (rest.find('\n').unwrap_or(rest.len()), false)
        } else if rest.starts_with("/*") {
            (rest.find("*/").map_or(rest.len(), |e| e + 2), false)
        } else if let Some(h) = hashes.filter(|&h| rest[1 + h..].starts_with('"')) {
            let close = format!("\"{}", "#".repeat(h));
            (rest[2 + h..].find(&close).map_or(rest.len(), |e| 2 + h + e + close.len()), false)
        } else if c == '"' {
            let mut escaped = false;
            let end = rest[1..].char_indices().find(|&(_, c)| {
                let end = c == '"' && !escaped;
                escaped = c == '\\' && !escaped;
                end
            });
            (end.map_or(rest.len(), |(k, _)| k + 2), false)
        } else if let Some(len) = char_literal(rest) {
            (len, false)
        } else if name(c) {
            (rest.find(|c| !name(c)).unwrap_or(rest.len()), true)
        } else {
            (if rest.starts_with("::") { 2 } else { c.len_utf8() }, true)
        };
        if keep {
            out.push(&rest[..len]);
        }
        rest = &rest[len..];
    }
    out
}

/// The length of the character literal `s` starts with, if it starts with one (not a lifetime).
fn char_literal(s: &str) -> Option<usize> {
    let mut chars = s.strip_prefix('\'')?.char_indices();
    match chars.next()? {
        (_, '\\') => s.get(3..)?.find('\'').map(|e| e + 4),
        _ => chars.next().filter(|&(_, c)| c == '\'').map(|(k, _)| k + 2),
    }
}

/// `tokens` without what `#[cfg(test)]` guards, and the names of the test-only `mod x;` files.
fn without_tests<'a>(tokens: &[&'a str]) -> (Vec<&'a str>, Vec<String>) {
    let (mut kept, mut tests) = (Vec::new(), Vec::new());
    let mut i = 0;
    while i < tokens.len() {
        if !tokens[i..].starts_with(&["#", "[", "cfg", "(", "test", ")", "]"]) {
            kept.push(tokens[i]);
            i += 1;
            continue;
        }
        let item = &tokens[i + 7..];
        let end = item.iter().position(|t| *t == ";" || *t == "{").unwrap_or(item.len());
        i += 7 + end + 1;
        if let [.., "mod", name] = &item[..end] {
            tests.push(name.to_string());
        }
        if item.get(end) == Some(&"{") {
            let mut depth = 0;
            i += item[end..]
                .iter()
                .position(|t| {
                    depth += (*t == "{") as i32 - (*t == "}") as i32;
                    depth == 0
                })
                .unwrap_or(item.len());
        }
    }
    (kept, tests)
}
