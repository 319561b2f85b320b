//! The structure rules of the README's "Layout" section, checked on the
//! source text: the layers (a module uses only modules in lower layers), no
//! circle of imports between the files of a module, functions outside the
//! tests at most 100 lines, files in `src/` at most 500.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_FN_LINES: usize = 100;
const MAX_FILE_LINES: usize = 500;

/// Functions allowed over `MAX_FN_LINES`, by file and name, with the reason.
const LONG_FN_EXEMPT: &[(&str, &str, &str)] = &[(
    "sim/mod.rs",
    "step",
    "the stepping loop: its slices are split from the state and handed to \
     the monomorphised pass in one function; with the dispatch in a function \
     of its own the loop's code changed and the benchmark ran 3 % more \
     instructions (callgrind, bench --sizes 1000 --steps 600: 119.7 M \
     against 116.0 M)",
)];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every `.rs` file under `dir`, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The source with comments, string and character literals blanked out
/// (newlines kept), so that braces and paths are code only.
fn code_only(src: &str) -> String {
    let b = src.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    let blank = |out: &mut Vec<u8>, c: u8| out.push(if c == b'\n' { b'\n' } else { b' ' });
    while i < b.len() {
        let rest = &b[i..];
        if rest.starts_with(b"//") {
            while i < b.len() && b[i] != b'\n' {
                out.push(b' ');
                i += 1;
            }
        } else if rest.starts_with(b"/*") {
            let mut depth = 0;
            while i < b.len() {
                if b[i..].starts_with(b"/*") {
                    depth += 1;
                    out.extend_from_slice(b"  ");
                    i += 2;
                } else if b[i..].starts_with(b"*/") {
                    depth -= 1;
                    out.extend_from_slice(b"  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    blank(&mut out, b[i]);
                    i += 1;
                }
            }
        } else if let Some(hashes) = raw_string_start(rest) {
            let end: Vec<u8> = std::iter::once(b'"')
                .chain(std::iter::repeat_n(b'#', hashes))
                .collect();
            let open = 2 + hashes + usize::from(rest[0] == b'b');
            out.extend(std::iter::repeat_n(b' ', open));
            i += open;
            while i < b.len() && !b[i..].starts_with(&end) {
                blank(&mut out, b[i]);
                i += 1;
            }
            out.extend(std::iter::repeat_n(b' ', end.len().min(b.len() - i)));
            i += end.len();
        } else if b[i] == b'"' {
            out.push(b' ');
            i += 1;
            while i < b.len() && b[i] != b'"' {
                let step = if b[i] == b'\\' { 2 } else { 1 };
                for k in 0..step.min(b.len() - i) {
                    blank(&mut out, b[i + k]);
                }
                i += step;
            }
            out.push(b' ');
            i += 1;
        } else if b[i] == b'\'' && char_literal_len(rest) > 0 {
            let n = char_literal_len(rest);
            out.extend(std::iter::repeat_n(b' ', n));
            i += n;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).unwrap()
}

/// `Some(number of #)` when `s` opens a raw string (`r"`, `r#"`, `br"`).
fn raw_string_start(s: &[u8]) -> Option<usize> {
    let s = s.strip_prefix(b"b").unwrap_or(s);
    let s = s.strip_prefix(b"r")?;
    let hashes = s.iter().take_while(|&&c| c == b'#').count();
    (s.get(hashes) == Some(&b'"')).then_some(hashes)
}

/// Length of a character literal at the start of `s` (`'a'`, `'\n'`,
/// `'\u{7f}'`), 0 for a lifetime.
fn char_literal_len(s: &[u8]) -> usize {
    if s.get(1) == Some(&b'\\') {
        return s[2..].iter().position(|&c| c == b'\'').map_or(0, |p| p + 3);
    }
    let width = s.get(1).map_or(1, |&c| match c {
        c if c < 0x80 => 1,
        c if c >= 0xF0 => 4,
        c if c >= 0xE0 => 3,
        _ => 2,
    });
    if s.get(1 + width) == Some(&b'\'') {
        width + 2
    } else {
        0
    }
}

/// The code before the first `#[cfg(test)]`: the tests of a file come last.
fn without_tests(code: &str) -> &str {
    code.find("#[cfg(test)]").map_or(code, |k| &code[..k])
}

/// Whether `file` holds only tests (`#[cfg(test)] mod tests;` in its parent).
fn is_test_file(file: &Path) -> bool {
    file.file_name().is_some_and(|n| n == "tests.rs")
}

/// Identifiers following `prefix` in `code` (`crate::` gives the modules).
fn names_after<'a>(code: &'a str, prefix: &str) -> Vec<&'a str> {
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(k) = code[from..].find(prefix) {
        let start = from + k;
        let before = code[..start].chars().next_back();
        let at = start + prefix.len();
        let end = code[at..]
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .map_or(code.len(), |e| at + e);
        if !before.is_some_and(|c| c.is_alphanumeric() || c == '_') && end > at {
            out.push(&code[at..end]);
        }
        from = end.max(at);
    }
    out
}

/// The README's layers, bottom up: a module's index is its layer.
fn layers() -> BTreeMap<String, usize> {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let start = readme
        .find("<!-- layers")
        .expect("README.md has no `<!-- layers` figure");
    let end = readme[start..].find("<!-- end layers -->").unwrap() + start;
    let lines: Vec<&str> = readme[start..end]
        .lines()
        .skip(1)
        .filter(|l| !l.starts_with("```") && !l.trim().is_empty())
        .collect();
    let mut out = BTreeMap::new();
    for (k, line) in lines.iter().rev().enumerate() {
        let mods = line.split("  ").next().unwrap();
        for m in mods.split('·') {
            out.insert(m.trim().to_string(), k);
        }
    }
    out
}

/// The top module of a file in `src/` (`None` for lib.rs and main.rs).
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).unwrap();
    let mut parts = rel.components();
    let first = parts.next()?.as_os_str().to_str()?.to_string();
    if parts.next().is_some() {
        Some(first)
    } else {
        let stem = first.trim_end_matches(".rs");
        (stem != "lib" && stem != "main").then(|| stem.to_string())
    }
}

#[test]
fn every_module_uses_only_modules_in_lower_layers() {
    let src = root().join("src");
    let layer = layers();
    assert!(layer.len() >= 10, "the layer figure lists {layer:?}");
    let mut wrong = Vec::new();
    for file in rust_files(&src) {
        let Some(me) = module_of(&src, &file) else {
            continue;
        };
        let Some(&mine) = layer.get(&me) else {
            wrong.push(format!("module `{me}` is not in the README's layers"));
            continue;
        };
        let code = code_only(&std::fs::read_to_string(&file).unwrap());
        for used in names_after(&code, "crate::") {
            if used == me {
                continue;
            }
            match layer.get(used) {
                Some(&theirs) if theirs < mine => {}
                Some(_) => wrong.push(format!(
                    "{}: `{me}` uses `{used}`, which is not in a lower layer",
                    file.display()
                )),
                None => wrong.push(format!("{}: `{used}` is not a layer", file.display())),
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// Edges from each file of a module to the sibling files it names
/// (`super::file` or `crate::module::file`). A module's `mod.rs` is its
/// face: its files may use what it defines, so only siblings count.
fn file_edges(src: &Path) -> BTreeMap<PathBuf, BTreeSet<PathBuf>> {
    let mut edges: BTreeMap<PathBuf, BTreeSet<PathBuf>> = BTreeMap::new();
    for file in rust_files(src) {
        let (Some(me), Some(dir)) = (module_of(src, &file), file.parent()) else {
            continue;
        };
        if dir == src || file.ends_with("mod.rs") {
            continue;
        }
        let code = code_only(&std::fs::read_to_string(&file).unwrap());
        let code = without_tests(&code);
        let mut names = names_after(code, "super::");
        names.extend(names_after(code, &format!("crate::{me}::")));
        for n in names {
            let sibling = dir.join(format!("{n}.rs"));
            if sibling.exists() && sibling != file {
                edges.entry(file.clone()).or_default().insert(sibling);
            }
        }
    }
    edges
}

/// A circle through `from` in `edges`, if any.
fn circle_from(edges: &BTreeMap<PathBuf, BTreeSet<PathBuf>>, from: &Path) -> Option<Vec<PathBuf>> {
    let mut stack = vec![vec![from.to_path_buf()]];
    let mut seen = BTreeSet::new();
    while let Some(path) = stack.pop() {
        for next in edges.get(path.last().unwrap()).into_iter().flatten() {
            if next == from {
                return Some(path);
            }
            if seen.insert(next.clone()) {
                let mut p = path.clone();
                p.push(next.clone());
                stack.push(p);
            }
        }
    }
    None
}

#[test]
fn no_files_import_each_other_in_a_circle() {
    let src = root().join("src");
    let edges = file_edges(&src);
    assert!(
        edges.values().map(|s| s.len()).sum::<usize>() > 20,
        "the file graph is implausibly small: {edges:?}"
    );
    let circles: Vec<String> = (edges.keys())
        .filter_map(|f| circle_from(&edges, f))
        .map(|c| {
            let names: Vec<String> = c.iter().map(|p| p.display().to_string()).collect();
            names.join(" -> ")
        })
        .collect();
    assert!(circles.is_empty(), "{}", circles.join("\n"));
}

/// Where a function's body opens in `sig` (from `fn` on): the first `{`
/// outside parentheses and brackets, unless a `;` there ends a declaration
/// first (`[f64; 3]` in a signature is not an end).
fn body_start(sig: &str) -> Option<usize> {
    let mut depth = 0i32;
    for (j, c) in sig.char_indices() {
        match c {
            '(' | '[' => depth += 1,
            ')' | ']' => depth -= 1,
            '{' if depth == 0 => return Some(j),
            ';' if depth == 0 => return None,
            _ => {}
        }
    }
    None
}

/// `(name, lines)` of every function in `code`, by matching its braces.
fn functions(code: &str) -> Vec<(String, usize)> {
    let mut out = Vec::new();
    for (k, _) in code.match_indices("fn ") {
        if code[..k]
            .chars()
            .next_back()
            .is_some_and(|c| c.is_alphanumeric() || c == '_')
        {
            continue;
        }
        let name: String = code[k + 3..]
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        let Some(open) = body_start(&code[k..]).map(|o| k + o) else {
            continue;
        };
        if name.is_empty() {
            continue;
        }
        let mut depth = 0;
        for (j, c) in code[open..].char_indices() {
            depth += match c {
                '{' => 1,
                '}' => -1,
                _ => 0,
            };
            if depth == 0 {
                out.push((name, code[k..open + j].matches('\n').count()));
                break;
            }
        }
    }
    out
}

#[test]
fn functions_outside_tests_are_at_most_100_lines() {
    let src = root().join("src");
    let mut long = Vec::new();
    let mut counted = 0;
    for file in rust_files(&src).iter().filter(|f| !is_test_file(f)) {
        let code = code_only(&std::fs::read_to_string(file).unwrap());
        let rel = file.strip_prefix(&src).unwrap().display().to_string();
        for (name, lines) in functions(without_tests(&code)) {
            counted += 1;
            let exempt = LONG_FN_EXEMPT
                .iter()
                .any(|(f, n, _)| *f == rel && *n == name);
            if lines > MAX_FN_LINES && !exempt {
                long.push(format!("src/{rel}: fn {name} is {lines} lines"));
            }
        }
    }
    assert!(counted > 500, "only {counted} functions found");
    assert!(long.is_empty(), "{}", long.join("\n"));
}

#[test]
fn files_in_src_are_at_most_500_lines() {
    let src = root().join("src");
    let long: Vec<String> = rust_files(&src)
        .into_iter()
        .filter_map(|f| {
            let n = std::fs::read_to_string(&f).unwrap().lines().count();
            (n > MAX_FILE_LINES).then(|| format!("{}: {n} lines", f.display()))
        })
        .collect();
    assert!(long.is_empty(), "{}", long.join("\n"));
}

/// The checks themselves catch what they are for, on known text.
#[test]
fn the_checks_see_through_comments_and_strings() {
    let code =
        code_only("let s = \"{ crate::cli }\"; // crate::sumo {\nlet c = '{'; fn f<'a>() {}\n");
    assert!(names_after(&code, "crate::").is_empty(), "{code}");
    assert_eq!(functions(&code), vec![("f".to_string(), 0)]);
    let long = format!("fn g(a: [f64; 3]) {{\n{}}}\n", "    x();\n".repeat(120));
    assert_eq!(functions(&code_only(&long)), vec![("g".to_string(), 121)]);
    assert!(functions("trait T { fn d(&self); }").is_empty());
    let raw = code_only("let r = r#\"crate::cli \"{\"#; crate::sim::step();");
    assert_eq!(names_after(&raw, "crate::"), vec!["sim"]);
}
