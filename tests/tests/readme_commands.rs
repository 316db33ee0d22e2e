//! Every command line the README shows runs as written: each line of its
//! `sh` blocks that starts a workspace binary is run with `--help` appended, so
//! a renamed flag, subcommand or value breaks this test rather than the reader
//! (clap reads the line's arguments in order and refuses an unknown one before
//! it reaches `--help`). The first of the two set-up commands is also checked
//! for what it builds and starts.

use bk_tests::workspace_bin as bin;
use std::process::Command;

/// The workspace binaries a README line may start.
const BINARIES: [&str; 11] = [
    "bk-train",
    "bk-runtime",
    "bk-g1-bridge",
    "bk-sim",
    "bk-sim2sim",
    "bk-g1-sim",
    "bk-record",
    "bk-replay",
    "bk-demo",
    "bk-ball",
    "bk-fuzz",
];

/// The README's command lines that start a workspace binary, as argument
/// lists (a trailing `&` and `# …` comments dropped; `&&`-joined commands
/// split), each with its line number.
fn readme_commands(text: &str) -> Vec<(usize, Vec<String>)> {
    let mut out = Vec::new();
    let mut in_sh = false;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with("```") {
            in_sh = !in_sh && (t == "```sh" || t == "```bash");
            continue;
        }
        if !in_sh {
            continue;
        }
        let t = t
            .split(" #")
            .next()
            .unwrap_or("")
            .trim()
            .trim_end_matches('&')
            .trim();
        for part in t.split("&&") {
            let words: Vec<String> = part.split_whitespace().map(String::from).collect();
            let Some(first) = words.first() else { continue };
            let name = first.rsplit('/').next().unwrap_or(first);
            if BINARIES.contains(&name) {
                let mut w = words.clone();
                w[0] = name.to_string();
                out.push((i + 1, w));
            }
        }
    }
    out
}

#[test]
fn the_command_reader_finds_binaries_in_sh_blocks_only() {
    let text = "intro bk-train x\n```sh\ncargo build && ./target/release/bk-demo\nbk-sim --config a.toml &   # bg\nls\n```\n```text\nbk-train no\n```\n";
    let found = readme_commands(text);
    assert_eq!(
        found,
        vec![
            (3, vec!["bk-demo".to_string()]),
            (4, vec!["bk-sim".into(), "--config".into(), "a.toml".into()]),
        ]
    );
}

#[test]
fn every_readme_command_line_is_accepted_by_its_binary() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let readme = std::fs::read_to_string(format!("{root}/README.md")).unwrap();
    let commands = readme_commands(&readme);
    assert!(
        commands.len() >= 12,
        "the README shows {} command lines",
        commands.len()
    );
    let mut refused = Vec::new();
    for (line, words) in &commands {
        let out = Command::new(bin(&words[0]))
            .args(&words[1..])
            .arg("--help")
            .current_dir(root)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        if !out.status.success() || !stdout.contains("Usage:") {
            refused.push(format!(
                "README.md:{line}: `{}`: {}",
                words.join(" "),
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
    }
    assert!(refused.is_empty(), "{}", refused.join("\n"));
    // The two set-up commands come first, as the README promises.
    let first: Vec<&str> = readme
        .lines()
        .skip_while(|l| !l.starts_with("```sh"))
        .skip(1)
        .take(2)
        .collect();
    assert_eq!(
        first,
        [
            "cargo build --release --workspace && ./target/release/bk-demo",
            "cargo test --workspace"
        ]
    );
}
