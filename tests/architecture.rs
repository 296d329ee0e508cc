//! The dependency direction of ARCHITECTURE.md, checked on the source text.
//!
//! Every `use` and every inline `crate::…` / `super::…` path in `src/` (library code only:
//! `tests.rs` files and the trailing `#[cfg(test)]` module of a file are left out) is resolved
//! to the file that defines it. The test fails, naming file and line,
//!
//! - when a module imports a layer above its own (the table [`LAYERS`]), and
//! - when the files import each other in a circle.
//!
//! Re-exports are followed: a name taken through `mod.rs` counts as an import of the file
//! that defines it, so a circle hidden behind a `pub use` is still a circle.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// The layers, lowest first (`error`, `run`, `math`, `geometry` and `io` are leaves). A module may import its own layer and any layer listed in its
/// `may_use`; nothing else. `world` is a leaf beside the stack: it knows nothing of beliefs,
/// models, inference or planning, and only the agent (and the prelude) may talk to it.
const LAYERS: &[(&str, &[&str])] = &[
    ("error", &[]),
    ("run", &["error"]),
    ("math", &["error"]),
    ("geometry", &["error", "math"]),
    ("io", &["error", "math", "geometry"]),
    ("world", &["error", "math", "geometry", "io"]),
    ("belief", &["error", "math", "geometry"]),
    (
        "generative",
        &["error", "run", "math", "geometry", "io", "belief"],
    ),
    (
        "inference",
        &[
            "error",
            "run",
            "math",
            "geometry",
            "io",
            "belief",
            "generative",
        ],
    ),
    (
        "planning",
        &[
            "error",
            "run",
            "math",
            "geometry",
            "io",
            "belief",
            "generative",
            "inference",
        ],
    ),
    (
        "pymdp",
        &[
            "error",
            "run",
            "math",
            "io",
            "belief",
            "generative",
            "inference",
            "planning",
        ],
    ),
    (
        "agent",
        &[
            "error",
            "run",
            "math",
            "geometry",
            "io",
            "world",
            "belief",
            "generative",
            "inference",
            "planning",
        ],
    ),
    (
        "prelude",
        &[
            "error",
            "run",
            "math",
            "geometry",
            "io",
            "world",
            "belief",
            "generative",
            "inference",
            "planning",
            "agent",
        ],
    ),
];

/// One library source file: its module path and its code with comments, strings and the
/// test module blanked out (line numbers kept).
struct Source {
    path: PathBuf,
    module: Vec<String>,
    is_mod_file: bool,
    code: String,
}

fn src_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|e| e.expect("directory entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            // The binary's modules are application code, not part of the library.
            if p.file_name().is_some_and(|n| n == "bin") {
                continue;
            }
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// Blanks comments and string / char literals (keeping newlines), so that paths in docs
/// and messages are not read as imports.
fn strip(text: &str) -> String {
    let b: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let blank = |c: char| if c == '\n' { '\n' } else { ' ' };
    while i < b.len() {
        let c = b[i];
        if c == '/' && b.get(i + 1) == Some(&'/') {
            while i < b.len() && b[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if c == '/' && b.get(i + 1) == Some(&'*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(blank(b[i]));
                    i += 1;
                }
            }
        } else if c == 'r'
            && (b.get(i + 1) == Some(&'"') || b.get(i + 1) == Some(&'#'))
            && (i == 0 || !(b[i - 1].is_alphanumeric() || b[i - 1] == '_'))
        {
            // raw string r"…" / r#"…"#
            let mut j = i + 1;
            let mut hashes = 0;
            while b.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&'"') {
                out.push(c);
                i += 1;
                continue;
            }
            j += 1;
            loop {
                if j >= b.len() {
                    break;
                }
                if b[j] == '"' && (0..hashes).all(|k| b.get(j + 1 + k) == Some(&'#')) {
                    j += 1 + hashes;
                    break;
                }
                j += 1;
            }
            for &ch in &b[i..j.min(b.len())] {
                out.push(blank(ch));
            }
            i = j;
        } else if c == '"' {
            out.push(' ');
            i += 1;
            while i < b.len() && b[i] != '"' {
                if b[i] == '\\' {
                    out.push(' ');
                    i += 1;
                }
                if i < b.len() {
                    out.push(blank(b[i]));
                    i += 1;
                }
            }
            out.push(' ');
            i += 1;
        } else if c == '\'' && b.get(i + 2) == Some(&'\'') {
            out.push_str("   ");
            i += 3;
        } else if c == '\'' && b.get(i + 1) == Some(&'\\') {
            out.push(' ');
            i += 1;
            while i < b.len() && b[i] != '\'' {
                out.push(' ');
                i += 1;
            }
            out.push(' ');
            i += 1;
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

/// Removes the in-file unit tests: everything from a `#[cfg(test)]` that opens a `mod`.
fn without_test_module(code: &str) -> String {
    let lines: Vec<&str> = code.lines().collect();
    let mut keep = lines.len();
    for (i, l) in lines.iter().enumerate() {
        if l.trim() == "#[cfg(test)]" {
            let next = lines[i + 1..].iter().find(|l| !l.trim().is_empty());
            if next.is_some_and(|n| n.trim_start().starts_with("mod ")) {
                keep = i;
                break;
            }
        }
    }
    let mut out: String = lines
        .iter()
        .enumerate()
        .map(|(i, l)| if i < keep { *l } else { "" })
        .collect::<Vec<_>>()
        .join("\n");
    out.push('\n');
    out
}

fn load_sources() -> Vec<Source> {
    let root = src_dir();
    let mut files = Vec::new();
    rust_files(&root, &mut files);
    let mut out = Vec::new();
    for path in files {
        let rel = path.strip_prefix(&root).unwrap();
        let name = rel.file_name().unwrap().to_str().unwrap();
        if name == "tests.rs" {
            continue;
        }
        let mut module: Vec<String> = rel
            .parent()
            .unwrap()
            .components()
            .map(|c| c.as_os_str().to_str().unwrap().to_string())
            .collect();
        let stem = name.trim_end_matches(".rs");
        let is_mod_file = stem == "mod" || stem == "lib";
        if !is_mod_file {
            module.push(stem.to_string());
        }
        let text = fs::read_to_string(&path).unwrap();
        let code = without_test_module(&strip(&text));
        out.push(Source {
            path: rel.to_path_buf(),
            module,
            is_mod_file,
            code,
        });
    }
    out
}

/// An identifier path segment.
fn ident_at(c: &[char], mut i: usize) -> (String, usize) {
    let s = i;
    while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
        i += 1;
    }
    (c[s..i].iter().collect(), i)
}

fn skip_ws(c: &[char], mut i: usize) -> usize {
    while i < c.len() && c[i].is_whitespace() {
        i += 1;
    }
    i
}

/// Expands a use tree starting at `i` into full paths (each a list of segments).
fn use_tree(c: &[char], i: usize, prefix: &[String], out: &mut Vec<Vec<String>>) -> usize {
    let mut i = skip_ws(c, i);
    let mut path = prefix.to_vec();
    loop {
        i = skip_ws(c, i);
        if c.get(i) == Some(&'{') {
            i += 1;
            loop {
                i = skip_ws(c, i);
                if c.get(i) == Some(&'}') {
                    return i + 1;
                }
                i = use_tree(c, i, &path, out);
                i = skip_ws(c, i);
                if c.get(i) == Some(&',') {
                    i += 1;
                }
            }
        }
        if c.get(i) == Some(&'*') {
            out.push(path);
            return i + 1;
        }
        if c.get(i) == Some(&':') && c.get(i + 1) == Some(&':') {
            i += 2;
            continue;
        }
        let (id, j) = ident_at(c, i);
        if id.is_empty() {
            out.push(path);
            return i;
        }
        i = j;
        if id == "as" {
            let (_, j) = ident_at(c, skip_ws(c, i));
            out.push(path);
            return j;
        }
        path.push(id);
        let k = skip_ws(c, i);
        if !(c.get(k) == Some(&':') && c.get(k + 1) == Some(&':')) && c.get(k) != Some(&'{') {
            // end of this path unless followed by `as`
            let (next, _) = ident_at(c, k);
            if next != "as" {
                out.push(path);
                return k;
            }
        }
    }
}

/// One path a file names: its line, its segments, and whether it is a re-export
/// (`pub use`), which makes a name visible without depending on it.
struct Reference {
    line: usize,
    segments: Vec<String>,
    reexport: bool,
}

/// True when the `use` at `i` is preceded by `pub` or `pub(…)`.
fn is_pub_use(c: &[char], i: usize) -> bool {
    let mut j = i;
    while j > 0 && c[j - 1].is_whitespace() {
        j -= 1;
    }
    if j > 0 && c[j - 1] == ')' {
        while j > 0 && c[j - 1] != '(' {
            j -= 1;
        }
        j = j.saturating_sub(1);
    }
    j >= 3 && c[j - 3..j] == ['p', 'u', 'b']
}

/// Every path the file names (in `use` items and inline), with its line.
fn referenced_paths(src: &Source) -> Vec<Reference> {
    let c: Vec<char> = src.code.chars().collect();
    let mut line_of = Vec::with_capacity(c.len());
    let mut line = 1;
    for &ch in &c {
        line_of.push(line);
        if ch == '\n' {
            line += 1;
        }
    }
    let word_start =
        |i: usize| i == 0 || !(c[i - 1].is_alphanumeric() || c[i - 1] == '_' || c[i - 1] == ':');
    let mut out = Vec::new();
    let mut i = 0;
    while i < c.len() {
        if word_start(i)
            && c[i..].starts_with(&['u', 's', 'e'])
            && c.get(i + 3).is_some_and(|x| x.is_whitespace())
        {
            let mut paths = Vec::new();
            let end = use_tree(&c, i + 3, &[], &mut paths);
            let reexport = is_pub_use(&c, i);
            for segments in paths {
                out.push(Reference {
                    line: line_of[i],
                    segments,
                    reexport,
                });
            }
            i = end.max(i + 3);
            continue;
        }
        if word_start(i)
            && (c[i..].starts_with(&['c', 'r', 'a', 't', 'e', ':', ':'])
                || c[i..].starts_with(&['s', 'u', 'p', 'e', 'r', ':', ':']))
        {
            let mut segs = Vec::new();
            let mut j = i;
            loop {
                let (id, k) = ident_at(&c, j);
                if id.is_empty() {
                    break;
                }
                segs.push(id);
                j = k;
                if c.get(j) == Some(&':') && c.get(j + 1) == Some(&':') {
                    j += 2;
                } else {
                    break;
                }
            }
            out.push(Reference {
                line: line_of[i],
                segments: segs,
                reexport: false,
            });
            i = j.max(i + 1);
            continue;
        }
        i += 1;
    }
    out
}

/// The module tree: module path → file index, plus each mod file's `pub use child::Name`.
struct Tree {
    files: BTreeMap<Vec<String>, usize>,
}

impl Tree {
    /// Makes `segs` absolute (from the crate root), or `None` for an external crate.
    fn absolute(&self, src: &Source, segs: &[String]) -> Option<Vec<String>> {
        let mut base: Vec<String> = src.module.clone();
        let first = segs.first()?;
        let rest: &[String];
        match first.as_str() {
            "crate" => {
                base.clear();
                rest = &segs[1..];
            }
            "self" => rest = &segs[1..],
            "super" => {
                let mut k = 0;
                while segs.get(k).is_some_and(|s| s == "super") {
                    base.pop();
                    k += 1;
                }
                rest = &segs[k..];
            }
            _ => {
                // a path relative to the current module (a child module), or an external crate
                let mut child = base.clone();
                child.push(first.clone());
                if self.files.contains_key(&child) {
                    rest = segs;
                } else {
                    return None;
                }
            }
        }
        base.extend(rest.iter().cloned());
        Some(base)
    }

    /// The longest module prefix of `abs` that is a file.
    fn file_of(&self, abs: &[String]) -> Option<(usize, usize)> {
        (0..=abs.len())
            .rev()
            .find_map(|n| self.files.get(&abs[..n]).map(|&f| (f, n)))
    }
}

/// The layer of a module path (its first segment), `None` for the crate root.
fn layer_of(module: &[String]) -> Option<&str> {
    module.first().map(String::as_str)
}

fn rank(layer: &str) -> Option<&'static [&'static str]> {
    LAYERS.iter().find(|(l, _)| *l == layer).map(|(_, u)| *u)
}

struct Graph {
    sources: Vec<Source>,
    /// (from file, line, to file, is a re-export) for every resolved import.
    edges: Vec<(usize, usize, usize, bool)>,
}

fn build(sources: Vec<Source>) -> Graph {
    let files = sources
        .iter()
        .enumerate()
        .map(|(i, s)| (s.module.clone(), i))
        .collect();
    let tree = Tree { files };
    // Re-exports in mod files: (module, name) → absolute path it points to.
    let mut reexports: BTreeMap<(Vec<String>, String), Vec<String>> = BTreeMap::new();
    for s in &sources {
        for r in referenced_paths(s) {
            if let Some(abs) = tree.absolute(s, &r.segments) {
                if let Some(last) = abs.last() {
                    reexports.insert((s.module.clone(), last.clone()), abs);
                }
            }
        }
    }
    let mut edges = Vec::new();
    for (fi, s) in sources.iter().enumerate() {
        for r in referenced_paths(s) {
            let Some(mut abs) = tree.absolute(s, &r.segments) else {
                continue;
            };
            // Follow re-exports through mod files (a few hops at most).
            for _ in 0..4 {
                let Some((target, n)) = tree.file_of(&abs) else {
                    break;
                };
                if n + 1 == abs.len() && sources[target].is_mod_file && target != fi {
                    let key = (abs[..n].to_vec(), abs[n].clone());
                    match reexports.get(&key) {
                        Some(next) if *next != abs => abs = next.clone(),
                        _ => break,
                    }
                } else {
                    break;
                }
            }
            if let Some((target, _)) = tree.file_of(&abs) {
                if target != fi {
                    edges.push((fi, r.line, target, r.reexport));
                }
            }
        }
    }
    Graph { sources, edges }
}

/// Every import against the layer order, one line each.
fn violations(g: &Graph) -> Vec<String> {
    let mut errors = BTreeSet::new();
    for &(from, line, to, _) in &g.edges {
        let (fs, ts) = (&g.sources[from], &g.sources[to]);
        let (Some(fl), Some(tl)) = (layer_of(&fs.module), layer_of(&ts.module)) else {
            continue;
        };
        if fl == tl || fl == "lib" {
            continue;
        }
        let allowed = rank(fl).unwrap_or_else(|| {
            panic!(
                "src/{} is in module `{fl}`, which tests/architecture.rs's LAYERS does not list",
                fs.path.display()
            )
        });
        if !allowed.contains(&tl) {
            errors.insert(format!(
                "src/{}:{line}: `{fl}` imports `{tl}` (src/{}), which is not below it",
                fs.path.display(),
                ts.path.display()
            ));
        }
    }
    errors.into_iter().collect()
}

#[test]
fn modules_import_only_downward() {
    let errors = violations(&build(load_sources()));
    assert!(
        errors.is_empty(),
        "imports against ARCHITECTURE.md's direction:\n{}",
        errors.join("\n")
    );
}

/// Every import circle among the files, described with the lines that close it.
fn circles(g: &Graph) -> Vec<String> {
    let n = g.sources.len();
    let mut adj: Vec<BTreeMap<usize, usize>> = vec![BTreeMap::new(); n];
    for &(from, line, to, reexport) in &g.edges {
        // A re-export (`pub use child::Name` in a mod file) makes a name visible, it does
        // not depend on it: children using their parent's items is not a circle.
        if !reexport {
            adj[from].entry(to).or_insert(line);
        }
    }
    // Tarjan's strongly connected components, iteratively.
    let mut index = vec![usize::MAX; n];
    let mut low = vec![0; n];
    let mut on_stack = vec![false; n];
    let mut stack = Vec::new();
    let mut next = 0;
    let mut circles = Vec::new();
    for root in 0..n {
        if index[root] != usize::MAX {
            continue;
        }
        let mut work: Vec<(usize, Vec<usize>)> = vec![(root, adj[root].keys().copied().collect())];
        index[root] = next;
        low[root] = next;
        next += 1;
        stack.push(root);
        on_stack[root] = true;
        while let Some((v, succ)) = work.last_mut() {
            let v = *v;
            if let Some(w) = succ.pop() {
                if index[w] == usize::MAX {
                    index[w] = next;
                    low[w] = next;
                    next += 1;
                    stack.push(w);
                    on_stack[w] = true;
                    work.push((w, adj[w].keys().copied().collect()));
                } else if on_stack[w] {
                    low[v] = low[v].min(index[w]);
                }
            } else {
                work.pop();
                if let Some((u, _)) = work.last() {
                    low[*u] = low[*u].min(low[v]);
                }
                if low[v] == index[v] {
                    let mut comp = Vec::new();
                    loop {
                        let w = stack.pop().unwrap();
                        on_stack[w] = false;
                        comp.push(w);
                        if w == v {
                            break;
                        }
                    }
                    if comp.len() > 1 {
                        circles.push(comp);
                    }
                }
            }
        }
    }
    let described: Vec<String> = circles
        .iter()
        .map(|comp| {
            let members: BTreeSet<usize> = comp.iter().copied().collect();
            let mut lines = vec![format!(
                "circle of {} files: {}",
                comp.len(),
                members
                    .iter()
                    .map(|&f| format!("src/{}", g.sources[f].path.display()))
                    .collect::<Vec<_>>()
                    .join(", ")
            )];
            for &f in &members {
                for (&t, &line) in &adj[f] {
                    if members.contains(&t) {
                        lines.push(format!(
                            "  src/{}:{line} imports src/{}",
                            g.sources[f].path.display(),
                            g.sources[t].path.display()
                        ));
                    }
                }
            }
            lines.join("\n")
        })
        .collect();
    described
}

#[test]
fn no_import_circles() {
    let described = circles(&build(load_sources()));
    assert!(
        described.is_empty(),
        "import circles:\n{}",
        described.join("\n")
    );
}

/// A source file made from text, as [`load_sources`] would read it.
fn planted(path: &str, text: &str) -> Source {
    let rel = PathBuf::from(path);
    let stem = rel.file_stem().unwrap().to_str().unwrap().to_string();
    let mut module: Vec<String> = rel
        .parent()
        .unwrap()
        .components()
        .map(|c| c.as_os_str().to_str().unwrap().to_string())
        .collect();
    let is_mod_file = stem == "mod";
    if !is_mod_file {
        module.push(stem);
    }
    Source {
        path: rel,
        module,
        is_mod_file,
        code: without_test_module(&strip(text)),
    }
}

#[test]
fn the_checker_sees_a_planted_upward_import_and_circle() {
    let tree = vec![
        planted("generative/mod.rs", "pub mod location;\npub mod model;"),
        planted(
            "generative/location/mod.rs",
            "mod a;\nmod b;\npub use a::Alpha;\npub use b::Beta;\npub struct Shared;",
        ),
        // a ↔ b through the parent's re-export: a circle
        planted(
            "generative/location/a.rs",
            "use super::Beta;\npub struct Alpha;",
        ),
        planted(
            "generative/location/b.rs",
            "use super::a::Alpha;\nuse super::Shared;\npub struct Beta;",
        ),
        // an upward import, inline and in a group; and one only in a doc comment
        planted(
            "generative/model.rs",
            "/// [`x`](crate::agent::Agent)\nuse crate::{belief::Categorical, planning::Efe};\nfn f() { crate::world::scenes::room(); }",
        ),
        planted("planning/mod.rs", "pub struct Efe;"),
        planted("belief/mod.rs", "pub struct Categorical;"),
        planted("world/scenes.rs", "pub fn room() {}"),
        planted("agent/mod.rs", "pub struct Agent;"),
    ];
    let g = build(tree);
    assert_eq!(
        violations(&g),
        [
            "src/generative/model.rs:2: `generative` imports `planning` (src/planning/mod.rs), which is not below it",
            "src/generative/model.rs:3: `generative` imports `world` (src/world/scenes.rs), which is not below it",
        ]
    );
    let c = circles(&g);
    assert_eq!(c.len(), 1, "{c:?}");
    assert!(
        c[0].starts_with(
            "circle of 2 files: src/generative/location/a.rs, src/generative/location/b.rs"
        ),
        "{}",
        c[0]
    );
    // The parser itself: a use tree with groups, renames and globs expands to every path.
    let code: Vec<char> = " crate::{planning::Efe, world::{tum::Seq as S, fsio::*}};"
        .chars()
        .collect();
    let mut paths = Vec::new();
    use_tree(&code, 0, &[], &mut paths);
    let joined: Vec<String> = paths.iter().map(|p| p.join("::")).collect();
    assert_eq!(
        joined,
        [
            "crate::planning::Efe",
            "crate::world::tum::Seq",
            "crate::world::fsio"
        ]
    );
    // Comments and strings are not imports.
    let s = strip("let a = \"crate::agent::X\"; // crate::agent::Y\nuse crate::math::ln;");
    assert!(!s.contains("agent") && s.contains("crate::math::ln"));
    // The test module at the end of a file is left out.
    let t = without_test_module("use a;\n#[cfg(test)]\nmod tests {\n use crate::agent;\n}\n");
    assert!(!t.contains("agent") && t.lines().count() == 5);
}

/// Longest function body allowed, in lines (signature to closing brace).
const MAX_FN_LINES: usize = 100;
/// Longest library or binary source file allowed, in lines (its trailing test module
/// left out).
const MAX_FILE_LINES: usize = 600;

/// The name of the function a line declares (`fn`, with any of `pub`, `pub(…)`,
/// `const`, `async`, `unsafe` before it), if it declares one.
fn declared_fn(line: &str) -> Option<&str> {
    let mut rest = line.trim_start();
    if let Some(r) = rest.strip_prefix("pub") {
        let r = match r.strip_prefix('(') {
            Some(inner) => &inner[inner.find(')')? + 1..],
            None => r,
        };
        if r.starts_with(char::is_whitespace) {
            rest = r.trim_start();
        }
    }
    for qualifier in ["const", "async", "unsafe"] {
        if let Some(r) = rest.strip_prefix(qualifier) {
            if r.starts_with(char::is_whitespace) {
                rest = r.trim_start();
            }
        }
    }
    let r = rest.strip_prefix("fn")?;
    if !r.starts_with(char::is_whitespace) {
        return None;
    }
    let r = r.trim_start();
    let end = r
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(r.len());
    (end > 0).then(|| &r[..end])
}

/// Leading whitespace of a line, in characters.
fn indent(line: &str) -> usize {
    line.chars().take_while(|c| c.is_whitespace()).count()
}

/// The size rules on one file's text: a function longer than [`MAX_FN_LINES`] or a
/// file longer than [`MAX_FILE_LINES`], one finding each as `path:line`. Lines after a
/// `#[cfg(test)]` directly followed by `mod name {` are left out. A function runs from
/// its `fn` line to the first `}` at the same indentation after its opening brace.
fn size_findings(path: &str, text: &str) -> Vec<String> {
    let lines: Vec<&str> = text.split('\n').collect();
    let is_test_mod = |l: &str| {
        l.strip_prefix("mod ")
            .and_then(|r| r.split_once(' '))
            .is_some_and(|(name, tail)| {
                !name.is_empty()
                    && name.chars().all(|c| c.is_alphanumeric() || c == '_')
                    && tail.starts_with('{')
            })
    };
    let end = (0..lines.len())
        .find(|&i| {
            lines[i].starts_with("#[cfg(test)]") && lines.get(i + 1).is_some_and(|l| is_test_mod(l))
        })
        .unwrap_or(lines.len());
    let mut out = Vec::new();
    if end > MAX_FILE_LINES {
        out.push(format!(
            "{path}: {end} lines (at most {MAX_FILE_LINES} outside the test module)"
        ));
    }
    for i in 0..end {
        let Some(name) = declared_fn(lines[i]) else {
            continue;
        };
        if lines[i].trim_end().ends_with(';') {
            continue;
        }
        let ind = indent(lines[i]);
        let mut j = i;
        while j < end && !lines[j].contains('{') {
            if lines[j].trim_end().ends_with(';') {
                break;
            }
            j += 1;
        }
        let mut k = j + 1;
        while k < end && !(indent(lines[k]) == ind && lines[k].trim_start().starts_with('}')) {
            k += 1;
        }
        let n = k - i + 1;
        if n > MAX_FN_LINES {
            out.push(format!(
                "{path}:{}: fn {name} is {n} lines (at most {MAX_FN_LINES})",
                i + 1
            ));
        }
    }
    out
}

/// Every `.rs` file under `dir`, the binary's included, except `tests.rs` files and
/// `tests/` directories.
fn all_rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|e| e.expect("directory entry").path())
        .collect();
    entries.sort();
    for p in entries {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if p.is_dir() {
            if name != "tests" {
                all_rust_files(&p, out);
            }
        } else if p.extension().is_some_and(|e| e == "rs") && name != "tests.rs" {
            out.push(p);
        }
    }
}

#[test]
fn sizes_stay_small() {
    let root = src_dir();
    let mut files = Vec::new();
    all_rust_files(&root, &mut files);
    let findings: Vec<String> = files
        .iter()
        .flat_map(|p| {
            let rel = format!("src/{}", p.strip_prefix(&root).unwrap().display());
            size_findings(&rel, &fs::read_to_string(p).unwrap())
        })
        .collect();
    assert!(
        findings.is_empty(),
        "split these into well-named helpers or modules:\n{}",
        findings.join("\n")
    );
}

#[test]
fn the_size_checker_sees_a_planted_long_function_and_file() {
    // A function of `n` lines: signature, n − 2 body lines, closing brace.
    let function = |name: &str, n: usize, ind: &str| {
        let mut s = format!("{ind}pub(crate) fn {name}() {{\n");
        for _ in 0..n - 2 {
            s.push_str(&format!("{ind}    let _ = 1;\n"));
        }
        s.push_str(&format!("{ind}}}\n"));
        s
    };
    let text = format!(
        "{}impl A {{\n{}{}}}\n",
        function("fits", 100, ""),
        function("too_long", 101, "    "),
        function("also_fits", 100, "    ")
    );
    assert_eq!(
        size_findings("src/planted.rs", &text),
        ["src/planted.rs:102: fn too_long is 101 lines (at most 100)"]
    );
    // Declarations without a body are not functions; the trailing test module is left out.
    let tests = format!(
        "fn declared();\n#[cfg(test)]\nmod tests {{\n{}}}\n",
        function("long_test", 300, "    ")
    );
    assert!(size_findings("src/planted.rs", &tests).is_empty());
    // 601 lines (600 newlines, as the checker counts them) is one too many.
    let long_file = "// a line\n".repeat(600);
    assert_eq!(
        size_findings("src/long.rs", &long_file),
        ["src/long.rs: 601 lines (at most 600 outside the test module)"]
    );
    assert!(size_findings("src/long.rs", &"// a line\n".repeat(599)).is_empty());
    assert_eq!(
        declared_fn("    pub(super) async unsafe fn go<T>(x: T) {"),
        Some("go")
    );
    assert_eq!(declared_fn("    let f = fnord;"), None);
}
