//! What the `bk-train` integration tests share: a run folder's contents with
//! the seconds it measured taken out, so two runs can be compared byte for byte.

#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Every file under `dir` (relative path → bytes), with what measures seconds
/// taken out: JSON keys ending in `_s` (and `seconds`), the CSV logs'
/// `collect_s` / `update_s` columns, and the wall-clock lines of the
/// comparison's tables (`seed 1: 1 s + 0 s; …`, `cached` when resumed).
/// Figures and reports are drawn from these files, so they are left out.
pub fn contents(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
                continue;
            }
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            if name.ends_with(".png") || name.ends_with(".svg") || name == "report.html" {
                continue;
            }
            let bytes = std::fs::read(&p).unwrap();
            let bytes = if name.ends_with(".json") {
                let mut v: serde_json::Value = serde_json::from_slice(&bytes)
                    .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                strip_seconds(&mut v);
                serde_json::to_vec_pretty(&v).unwrap()
            } else if name == "log.csv" {
                let text = String::from_utf8(bytes).unwrap();
                let header: Vec<&str> = text.lines().next().unwrap_or("").split(',').collect();
                let keep: Vec<usize> = (0..header.len())
                    .filter(|&i| !header[i].ends_with("_s"))
                    .collect();
                text.lines()
                    .map(|l| {
                        let f: Vec<&str> = l.split(',').collect();
                        keep.iter().map(|&i| f[i]).collect::<Vec<_>>().join(",")
                    })
                    .collect::<Vec<_>>()
                    .join("\n")
                    .into_bytes()
            } else if name == "eval.seconds" {
                // Wall-clock: compared for being there and being a number.
                let text = String::from_utf8(bytes).unwrap();
                assert!(
                    text.trim().parse::<f64>().is_ok(),
                    "{}: {text}",
                    p.display()
                );
                Vec::new()
            } else if name == "tables.txt" {
                let text = String::from_utf8(bytes).unwrap();
                text.lines()
                    .filter(|l| !(l.contains(" seed ") && l.contains(" s + ")))
                    .collect::<Vec<_>>()
                    .join("\n")
                    .into_bytes()
            } else {
                bytes
            };
            out.insert(p.strip_prefix(root).unwrap().to_path_buf(), bytes);
        }
    }
    fn strip_seconds(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.retain(|k, _| !(k.ends_with("_s") || k == "seconds"));
                m.values_mut().for_each(strip_seconds);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip_seconds),
            _ => {}
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

pub fn assert_same(a: &Path, b: &Path) {
    let (x, y) = (contents(a), contents(b));
    assert_eq!(
        x.keys().collect::<Vec<_>>(),
        y.keys().collect::<Vec<_>>(),
        "the same files"
    );
    for (k, v) in &x {
        assert!(
            v == &y[k],
            "{} differs between {} and {}",
            k.display(),
            a.display(),
            b.display()
        );
    }
}
