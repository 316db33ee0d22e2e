//! The house rules, checked on the sources (issue 39): no import circles
//! between the modules of a crate, and no tracked file too big for a fast
//! clone.
//!
//! A module's imports are the paths it names that start at `crate::`,
//! `super::` or `self::`, and the paths into its own child modules; each is
//! resolved to the deepest module file it reaches. Test modules (from the
//! first `#[cfg(test)]` line to the end of a file) are left out: a test may
//! reach anywhere.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The workspace root.
fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The crates whose sources the house rules read.
const CRATES: [&str; 8] = [
    "shared",
    "runtime",
    "trainer",
    "tools",
    "tools/cli",
    "tools/g1-bridge",
    "firmware-config",
    "tests",
];

/// Every `.rs` file under `dir`, sorted (none where `dir` is not there).
fn rs_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries {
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

/// Module path (`["sim", "env"]`) of each library source file under `src`
/// (binaries, under `src/bin`, are left out).
fn modules(src: &Path) -> BTreeMap<Vec<String>, PathBuf> {
    let mut out = BTreeMap::new();
    for p in rs_files(src) {
        let rel = p.strip_prefix(src).unwrap();
        if rel.starts_with("bin") {
            continue;
        }
        let mut segs: Vec<String> = rel
            .with_extension("")
            .iter()
            .map(|s| s.to_string_lossy().into_owned())
            .collect();
        if segs.last().is_some_and(|l| l == "mod" || l == "lib") {
            segs.pop();
        }
        out.insert(segs, p);
    }
    out
}

/// The code of a file without comments, string literals and the items under
/// `#[cfg(test)]` (a test module, or a test-only function).
fn code(text: &str) -> String {
    let mut out = String::new();
    for line in text.lines() {
        let line = match line.find("//") {
            Some(i) => &line[..i],
            None => line,
        };
        // Drop string literals (a path inside a message is not an import).
        let mut in_str = false;
        let mut prev = ' ';
        for c in line.chars() {
            if c == '"' && prev != '\\' {
                in_str = !in_str;
            } else if !in_str {
                out.push(c);
            }
            prev = c;
        }
        out.push('\n');
    }
    while let Some(at) = out.find("#[cfg(test)]") {
        let rest = &out[at..];
        let end = match (rest.find(';'), rest.find('{')) {
            (Some(semi), Some(open)) if semi < open => at + semi + 1,
            (_, Some(open)) => {
                let mut depth = 0usize;
                let mut end = out.len();
                for (i, c) in rest[open..].char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' => {
                            depth -= 1;
                            if depth == 0 {
                                end = at + open + i + 1;
                                break;
                            }
                        }
                        _ => {}
                    }
                }
                end
            }
            (Some(semi), None) => at + semi + 1,
            (None, None) => out.len(),
        };
        out.replace_range(at..end, "");
    }
    out
}

/// Every path `a::b::c` in `code`, as its segments, with how many inline
/// modules (`mod name { … }`) it is written inside.
fn paths(code: &str) -> Vec<(usize, Vec<String>)> {
    let ident = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let chars: Vec<char> = code.chars().collect();
    let mut out = Vec::new();
    let mut braces: Vec<bool> = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c == '{' {
            let before: String = chars[..i].iter().collect();
            let words: Vec<&str> = before.split_whitespace().rev().take(2).collect();
            braces.push(words.len() == 2 && words[1] == "mod" && words[0].chars().all(ident));
            i += 1;
        } else if c == '}' {
            braces.pop();
            i += 1;
        } else if ident(c) && (i == 0 || !(ident(chars[i - 1]) || chars[i - 1] == ':')) {
            let mut segs = Vec::new();
            let mut j = i;
            loop {
                let s = j;
                while j < chars.len() && ident(chars[j]) {
                    j += 1;
                }
                segs.push(chars[s..j].iter().collect::<String>());
                if j + 2 < chars.len()
                    && chars[j] == ':'
                    && chars[j + 1] == ':'
                    && ident(chars[j + 2])
                {
                    j += 2;
                } else {
                    break;
                }
            }
            if segs.len() > 1 {
                out.push((braces.iter().filter(|b| **b).count(), segs));
            }
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

/// `p` (as written in module `me`, inside `inline` inline modules) from the
/// crate root, if it is a path of this crate outside the file.
fn absolute(
    me: &[String],
    inline: usize,
    p: &[String],
    mods: &BTreeMap<Vec<String>, PathBuf>,
) -> Option<Vec<String>> {
    Some(match p[0].as_str() {
        "crate" => p[1..].to_vec(),
        "self" if inline > 0 => return None,
        "self" => [me, &p[1..]].concat(),
        "super" => {
            // The first `super`s of a path inside inline modules stay in the file.
            let k = p.iter().take_while(|s| *s == "super").count();
            let up = k.saturating_sub(inline);
            if up == 0 {
                return None;
            }
            [&me[..me.len().saturating_sub(up)], &p[k..]].concat()
        }
        child if mods.contains_key(&[me, &[child.to_string()]].concat()) => [me, p].concat(),
        _ => return None,
    })
}

/// The names each module re-exports (`pub use a::b::{C, D as E};`): (module,
/// name) → the path it stands for, from the crate root.
fn reexports(
    mods: &BTreeMap<Vec<String>, PathBuf>,
    codes: &BTreeMap<Vec<String>, String>,
) -> BTreeMap<(Vec<String>, String), Vec<String>> {
    let mut out = BTreeMap::new();
    for (me, text) in codes {
        for stmt in text.split("pub use ").skip(1) {
            let stmt: String = stmt
                .split(';')
                .next()
                .unwrap_or("")
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" ");
            let (prefix, names) = match stmt.find("::{") {
                Some(i) => (
                    &stmt[..i],
                    stmt[i + 3..]
                        .trim_end_matches('}')
                        .split(',')
                        .collect::<Vec<_>>(),
                ),
                None => match stmt.rfind("::") {
                    Some(i) => (&stmt[..i], vec![&stmt[i + 2..]]),
                    None => continue,
                },
            };
            let prefix: Vec<String> = prefix.split("::").map(|s| s.trim().to_string()).collect();
            for name in names {
                let mut parts = name.split(" as ").map(str::trim);
                let (Some(item), alias) = (parts.next(), parts.next()) else {
                    continue;
                };
                if item.is_empty() || item == "self" || item == "*" {
                    continue;
                }
                let path = [prefix.clone(), vec![item.to_string()]].concat();
                if let Some(abs) = absolute(me, 0, &path, mods) {
                    out.insert((me.clone(), alias.unwrap_or(item).to_string()), abs);
                }
            }
        }
    }
    out
}

/// The module-to-module imports of the library under `src` (a name re-exported
/// by a module counts as an import of the module it comes from).
fn imports(src: &Path) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let mods = modules(src);
    let codes: BTreeMap<_, _> = mods
        .iter()
        .map(|(m, f)| (m.clone(), code(&std::fs::read_to_string(f).unwrap())))
        .collect();
    let re = reexports(&mods, &codes);
    // A re-export is a module's face, not a use: followed, not counted.
    let codes: BTreeMap<_, _> = codes
        .into_iter()
        .map(|(m, c)| {
            let kept: Vec<&str> = c
                .split("pub use ")
                .enumerate()
                .map(|(i, part)| match (i, part.find(';')) {
                    (0, _) | (_, None) => part,
                    (_, Some(end)) => &part[end + 1..],
                })
                .collect();
            (m, kept.concat())
        })
        .collect();
    let mut graph = BTreeMap::new();
    for (me, text) in &codes {
        let mut to = BTreeSet::new();
        for (inline, p) in paths(text) {
            let Some(mut abs) = absolute(me, inline, &p, &mods) else {
                continue;
            };
            let mut hops = 0;
            let target = loop {
                let mut m = abs.clone();
                while !m.is_empty() && !mods.contains_key(&m) {
                    m.pop();
                }
                let next = abs
                    .get(m.len())
                    .and_then(|n| re.get(&(m.clone(), n.clone())));
                match next {
                    Some(t) if &m != me && hops < 8 => {
                        abs = [t.clone(), abs[m.len() + 1..].to_vec()].concat();
                        hops += 1;
                    }
                    _ => break m,
                }
            };
            if &target != me {
                to.insert(target);
            }
        }
        graph.insert(me.clone(), to);
    }
    graph
}

/// The import circles: each strongly connected set of two or more modules.
fn circles(graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>) -> Vec<Vec<String>> {
    let reach = |from: &Vec<String>| {
        let mut seen = BTreeSet::new();
        let mut stack = vec![from.clone()];
        while let Some(m) = stack.pop() {
            for n in graph.get(&m).into_iter().flatten() {
                if seen.insert(n.clone()) {
                    stack.push(n.clone());
                }
            }
        }
        seen
    };
    let reaches: BTreeMap<_, _> = graph.keys().map(|m| (m.clone(), reach(m))).collect();
    let mut done = BTreeSet::new();
    let mut out = Vec::new();
    for m in graph.keys() {
        if done.contains(m) || !reaches[m].contains(m) {
            continue;
        }
        let set: Vec<String> = graph
            .keys()
            .filter(|n| reaches[m].contains(*n) && reaches[*n].contains(m))
            .inspect(|n| {
                done.insert((*n).clone());
            })
            .map(|n| format!("crate::{}", n.join("::")))
            .collect();
        out.push(set);
    }
    out
}

#[test]
fn the_path_reader_resolves_crate_super_self_and_child_paths() {
    let p = paths("use crate::sim::env::DECIMATION; let x = super::a::b(); mod m { s::t }");
    assert_eq!(
        p,
        vec![
            (
                0,
                ["crate", "sim", "env", "DECIMATION"]
                    .map(String::from)
                    .to_vec()
            ),
            (0, ["super", "a", "b"].map(String::from).to_vec()),
            (1, ["s", "t"].map(String::from).to_vec()),
        ]
    );
    assert_eq!(
        code("a::b // crate::x\n\"crate::y\" c::d"),
        "a::b \n c::d\n"
    );
    assert_eq!(
        code("x;\n#[cfg(test)]\nmod t { fn f() { a::b } }\ny"),
        "x;\n\ny\n"
    );
    // A made-up crate with one circle (a ↔ b) and one clean import (c → a).
    let dir = std::env::temp_dir().join(format!("bk-house-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("a")).unwrap();
    std::fs::write(dir.join("lib.rs"), "pub mod a; pub mod b; pub mod c;").unwrap();
    std::fs::write(dir.join("a/mod.rs"), "pub mod x; use crate::b::F;").unwrap();
    std::fs::write(dir.join("a/x.rs"), "").unwrap();
    std::fs::write(
        dir.join("b.rs"),
        "pub const F: u8 = crate::a::H + crate::a::x::G;",
    )
    .unwrap();
    std::fs::write(
        dir.join("c.rs"),
        "use super::a;\n#[cfg(test)]\nfn t() { crate::b::F; }\nfn u() {}",
    )
    .unwrap();
    let found = circles(&imports(&dir));
    let _ = std::fs::remove_dir_all(&dir);
    // a/x.rs is reached from b but reaches nothing: only a/mod.rs and b circle.
    assert_eq!(
        found,
        vec![vec!["crate::a".to_string(), "crate::b".to_string()]]
    );
}

#[test]
fn no_crate_has_an_import_circle() {
    let mut all = Vec::new();
    for krate in CRATES {
        let src = root().join(krate).join("src");
        if !src.is_dir() {
            continue;
        }
        for c in circles(&imports(&src)) {
            all.push(format!("{krate}: {}", c.join(" ↔ ")));
        }
    }
    assert!(all.is_empty(), "import circles:\n{}", all.join("\n"));
}

#[test]
fn no_tracked_file_is_over_6_mb() {
    let out = std::process::Command::new("git")
        .args(["ls-files", "-z"])
        .current_dir(root())
        .output();
    let out = match out {
        Ok(o) if o.status.success() => o,
        _ => {
            println!("SKIPPED: not a git checkout (or no git): nothing to check");
            return;
        }
    };
    let mut big = Vec::new();
    for name in out.stdout.split(|&b| b == 0).filter(|n| !n.is_empty()) {
        let name = String::from_utf8_lossy(name).into_owned();
        if let Ok(m) = std::fs::metadata(root().join(&name))
            && m.len() > 6_000_000
        {
            big.push(format!("{name}: {:.1} MB", m.len() as f64 / 1e6));
        }
    }
    assert!(
        big.is_empty(),
        "tracked files over 6 MB (draw them smaller, compress them or make them regenerable):\n{}",
        big.join("\n")
    );
}
#[test]
fn debug_graph() {
    let g = imports(&root().join("trainer/src"));
    for (k, v) in &g {
        if true {
            println!("{k:?} -> {v:?}");
        }
    }
}

/// Each function of `text` (outside its test module) over `limit` lines, as
/// `name (lines)`. A function runs from its `fn` line to the brace that closes
/// its body (braces counted per character; the sources keep braces in strings
/// balanced).
fn long_functions(text: &str, limit: usize) -> Vec<String> {
    let lines: Vec<&str> = text.lines().collect();
    let end = lines
        .iter()
        .position(|l| l.trim() == "#[cfg(test)]")
        .unwrap_or(lines.len());
    let mut out = Vec::new();
    let mut i = 0;
    while i < end {
        let t = lines[i].trim_start();
        let t = t.strip_prefix("pub ").unwrap_or(t);
        let t = t.strip_prefix("pub(crate) ").unwrap_or(t);
        let t = t.strip_prefix("const ").unwrap_or(t);
        let t = t.strip_prefix("unsafe ").unwrap_or(t);
        let Some(rest) = t.strip_prefix("fn ") else {
            i += 1;
            continue;
        };
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        let (mut depth, mut opened, mut j) = (0i64, false, i);
        while j < lines.len() {
            for c in lines[j].chars() {
                match c {
                    '{' => {
                        depth += 1;
                        opened = true;
                    }
                    '}' => depth -= 1,
                    _ => {}
                }
            }
            if (opened && depth == 0) || (!opened && lines[j].trim_end().ends_with(';')) {
                break;
            }
            j += 1;
        }
        let n = j - i + 1;
        if opened && n > limit {
            out.push(format!("{name} ({n} lines)"));
        }
        i = if opened { j + 1 } else { i + 1 };
    }
    out
}

#[test]
fn the_function_measure_counts_from_fn_to_its_closing_brace() {
    let text = "fn a() {\n    if x {\n    }\n}\nfn b();\npub fn c() { 1 }\n#[cfg(test)]\nfn long() {\n\n\n}\n";
    assert_eq!(long_functions(text, 3), vec!["a (4 lines)".to_string()]);
    assert!(long_functions(text, 4).is_empty());
}

/// No library or binary function is longer than 150 lines (issue 39).
#[test]
fn no_function_outside_tests_is_over_150_lines() {
    let mut long = Vec::new();
    for krate in CRATES {
        for p in rs_files(&root().join(krate).join("src")) {
            for f in long_functions(&std::fs::read_to_string(&p).unwrap(), 150) {
                long.push(format!(
                    "{}: {f}",
                    p.strip_prefix(root()).unwrap_or(&p).display()
                ));
            }
        }
    }
    long.sort();
    assert!(
        long.is_empty(),
        "functions over 150 lines:\n{}",
        long.join("\n")
    );
}
