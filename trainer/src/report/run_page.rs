//! One page per run: `report.html` in a run folder — the run's settings, its
//! tables (as HTML tables), every figure (linked, not inlined: the figures the
//! run wrote beside it, and those drawn for the page in `report-figures/`;
//! no server needed) and the command that reproduces it. A prior run (`bk-train
//! prior`), an adaptation run (`bk-train adapt`) and a comparison (`bk-train
//! compare`) are told apart by the files in the folder.
//!
//! The page carries a small script that, once loaded, records in the body's
//! `data-images` attribute how many images decoded out of how many, and in
//! `data-errors` any script error: what a headless browser test reads.

use crate::report::plot::{Figure, Format};
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Why a report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The folder is not a run this knows.
    #[error(
        "{0}: not a run folder (expected config.json with log.csv, state.json, or comparison.json)"
    )]
    NotARun(PathBuf),
    /// A run file did not parse, or a figure failed.
    #[error("{path}: {reason}")]
    Bad {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        reason: String,
    },
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn bad(path: &Path, reason: impl std::fmt::Display) -> ReportError {
    ReportError::Bad {
        path: path.to_path_buf(),
        reason: reason.to_string(),
    }
}

/// Text with `&`, `<`, `>` and `"` escaped for HTML.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Fixed-width text tables as HTML. A block of lines (blocks are separated
/// by blank lines) whose second line has three or more cells — cells are
/// separated by two or more spaces — is a table: its first line the caption,
/// its second the header, then one row per line while a line has two or more
/// cells; lines after that are a paragraph. Cells that read as numbers are
/// right-aligned. Any other block stays preformatted text.
pub fn text_tables_html(text: &str) -> String {
    // (start, end) in characters of each run of non-spaces in `line`, runs
    // split where `min_gap` or more spaces separate them.
    fn spans(line: &str, min_gap: usize) -> Vec<(usize, usize)> {
        let chars: Vec<char> = line.chars().collect();
        let mut out = Vec::new();
        let mut p = 0;
        while p < chars.len() {
            if chars[p] == ' ' {
                p += 1;
                continue;
            }
            let (start, mut end) = (p, p);
            while p < chars.len() {
                if chars[p] != ' ' {
                    p += 1;
                    end = p;
                } else if chars[p..].iter().take(min_gap).all(|c| *c == ' ') {
                    break;
                } else {
                    p += 1;
                }
            }
            out.push((start, end));
        }
        out
    }
    // A line's cells: its runs two or more spaces apart.
    fn cells(line: &str) -> Vec<&str> {
        let byte: Vec<usize> = line
            .char_indices()
            .map(|(i, _)| i)
            .chain([line.len()])
            .collect();
        spans(line, 2)
            .into_iter()
            .map(|(s, e)| &line[byte[s]..byte[e]])
            .collect()
    }
    // A header's names may be one space apart ("Win (%) Foot (%)"): where it
    // has fewer cells than its widest rows, each of its words goes to the
    // first column (the character span of that cell over those rows) that
    // ends at or after it: the tables right-align a column under its name.
    fn header_cells(header: &str, rows: &[&str]) -> Vec<String> {
        let plain: Vec<String> = cells(header).into_iter().map(String::from).collect();
        let widest = rows.iter().map(|r| cells(r).len()).max().unwrap_or(0);
        if plain.len() >= widest {
            return plain;
        }
        let mut columns = vec![(usize::MAX, 0usize); widest];
        for r in rows.iter().filter(|r| cells(r).len() == widest) {
            for (c, (s, e)) in columns.iter_mut().zip(spans(r, 2)) {
                *c = (c.0.min(s), c.1.max(e));
            }
        }
        let h: Vec<char> = header.chars().collect();
        let mut out = vec![String::new(); widest];
        for (s, e) in spans(header, 1) {
            let k = columns.iter().position(|c| c.1 >= e).unwrap_or(widest - 1);
            if !out[k].is_empty() {
                out[k].push(' ');
            }
            out[k].extend(&h[s..e]);
        }
        out
    }
    let numeric = |c: &str| {
        let c = c.trim_end_matches('%');
        let head = c.split([' ', '[']).next().unwrap_or("");
        !head.is_empty() && head.parse::<f64>().is_ok()
    };
    let mut html = String::new();
    for block in text.split("\n\n").filter(|b| !b.trim().is_empty()) {
        let lines: Vec<&str> = block.lines().collect();
        if lines.len() < 3 || cells(lines[1]).len() < 3 {
            let _ = writeln!(html, "<pre>{}</pre>", escape(block));
            continue;
        }
        let _ = write!(html, "<table><caption>{}</caption>\n<tr>", escape(lines[0]));
        let rows: Vec<&str> = lines[2..]
            .iter()
            .take_while(|l| cells(l).len() >= 2)
            .copied()
            .collect();
        for h in header_cells(lines[1], &rows) {
            let _ = write!(html, "<th>{}</th>", escape(&h));
        }
        html.push_str("</tr>\n");
        let mut rest = lines.len();
        for (k, line) in lines.iter().enumerate().skip(2) {
            let row = cells(line);
            if row.len() < 2 {
                rest = k;
                break;
            }
            html.push_str("<tr>");
            for c in row {
                let class = if numeric(c) { " class=\"n\"" } else { "" };
                let _ = write!(html, "<td{class}>{}</td>", escape(c));
            }
            html.push_str("</tr>\n");
        }
        html.push_str("</table>\n");
        if rest < lines.len() {
            let _ = writeln!(html, "<p>{}</p>", escape(&lines[rest..].join("\n")));
        }
    }
    html
}

/// A page being assembled.
struct Page {
    html: String,
    /// The run folder the page is written into.
    dir: PathBuf,
    figures: usize,
}

/// The folder, inside a run folder, of the figures drawn for its page.
pub const FIGURES_DIR: &str = "report-figures";

impl Page {
    fn new(title: &str, dir: &Path) -> Page {
        let mut html = String::new();
        let _ = write!(
            html,
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{t}</title>\n\
             <style>body{{font-family:sans-serif;max-width:980px;margin:2em auto;color:#222}}\
             pre{{background:#f4f4f4;padding:.8em;overflow-x:auto;font-size:12px}}\
             img{{max-width:100%;border:1px solid #ddd;margin:.5em 0}}\
             table{{border-collapse:collapse;margin:1em 0}}caption{{text-align:left;font-size:13px;padding:.3em 0}}td,th{{border:1px solid #ccc;padding:2px 6px;font-size:13px}}td.n{{text-align:right;font-variant-numeric:tabular-nums}}</style>\n\
             </head><body>\n<h1>{t}</h1>\n<p>Run folder: <code>{d}</code></p>\n",
            t = escape(title),
            d = escape(&dir.display().to_string())
        );
        Page {
            html,
            dir: dir.to_path_buf(),
            figures: 0,
        }
    }

    fn heading(&mut self, h: &str) {
        let _ = writeln!(self.html, "<h2>{}</h2>", escape(h));
    }

    fn para(&mut self, p: &str) {
        let _ = writeln!(self.html, "<p>{}</p>", escape(p));
    }

    fn pre(&mut self, text: &str) {
        let _ = writeln!(self.html, "<pre>{}</pre>", escape(text));
    }

    /// Fixed-width text tables ([`text_tables_html`]).
    fn text_tables(&mut self, text: &str) {
        self.html.push_str(&text_tables_html(text));
    }

    /// The folder for the page's own figures, made if need be.
    fn figures_dir(&self) -> Result<PathBuf, ReportError> {
        let d = self.dir.join(FIGURES_DIR);
        std::fs::create_dir_all(&d).map_err(io(&d))?;
        Ok(d)
    }

    /// A table from a header and rows.
    fn table(&mut self, header: &[&str], rows: &[Vec<String>]) {
        self.html.push_str("<table><tr>");
        for h in header {
            let _ = write!(self.html, "<th>{}</th>", escape(h));
        }
        self.html.push_str("</tr>\n");
        for r in rows {
            self.html.push_str("<tr>");
            for c in r {
                let _ = write!(self.html, "<td>{}</td>", escape(c));
            }
            self.html.push_str("</tr>\n");
        }
        self.html.push_str("</table>\n");
    }

    /// An image file, linked by its path relative to the page (one outside
    /// the run folder is copied into [`FIGURES_DIR`] first).
    fn image(&mut self, path: &Path, alt: &str) -> Result<(), ReportError> {
        let rel = match path.strip_prefix(&self.dir) {
            Ok(rel) => rel.to_path_buf(),
            Err(_) => {
                let name = path
                    .file_name()
                    .map(PathBuf::from)
                    .unwrap_or_else(|| "figure".into());
                let to = self.figures_dir()?.join(&name);
                std::fs::copy(path, &to).map_err(io(path))?;
                Path::new(FIGURES_DIR).join(name)
            }
        };
        let src: Vec<String> = rel
            .iter()
            .map(|c| c.to_string_lossy().into_owned())
            .collect();
        let _ = writeln!(
            self.html,
            "<figure><img alt=\"{}\" src=\"{}\"><figcaption>{}</figcaption></figure>",
            escape(alt),
            escape(&src.join("/")),
            escape(alt)
        );
        self.figures += 1;
        Ok(())
    }

    /// A figure drawn for the page (SVG, in [`FIGURES_DIR`]), linked.
    fn figure(&mut self, fig: &Figure, alt: &str) -> Result<(), ReportError> {
        let path = self.figures_dir()?.join(format!("f{}.svg", self.figures));
        fig.write(&path).map_err(|e| bad(&path, e))?;
        self.image(&path, alt)
    }

    fn finish(mut self, path: &Path) -> Result<PathBuf, ReportError> {
        self.html.push_str(
            "<script>\nwindow.addEventListener('error', function (e) {\n  var b = document.body; b.dataset.errors = (b.dataset.errors || '') + e.message + ';';\n});\n\
             window.addEventListener('load', function () {\n  var imgs = Array.prototype.slice.call(document.images);\n  var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length;\n  document.body.dataset.images = ok + '/' + imgs.length;\n});\n</script>\n</body></html>\n",
        );
        std::fs::write(path, &self.html).map_err(io(path))?;
        Ok(path.to_path_buf())
    }
}

/// Writes `report.html` into the run folder `dir` and returns its path.
pub fn write(dir: &Path) -> Result<PathBuf, ReportError> {
    let out = dir.join("report.html");
    if dir.join("comparison.json").is_file() {
        comparison(dir, &out)
    } else if crate::files::durable::is_file_maybe_compressed(&dir.join("state.json")) {
        adaptation(dir, &out)
    } else if dir.join("config.json").is_file() && dir.join("log.csv").is_file() {
        prior(dir, &out)
    } else {
        Err(ReportError::NotARun(dir.to_path_buf()))
    }
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, ReportError> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    serde_json::from_str(&text).map_err(|e| {
        bad(
            path,
            format!("line {}, column {}: {e}", e.line(), e.column()),
        )
    })
}

fn pretty(v: &serde_json::Value) -> String {
    serde_json::to_string_pretty(v).unwrap_or_default()
}

/// A prior run: settings, the last windows of the log, the curve, the command.
fn prior(dir: &Path, out: &Path) -> Result<PathBuf, ReportError> {
    let cfg =
        crate::experiment::prior::read_config(dir).map_err(|e| bad(&dir.join("config.json"), e))?;
    let log = crate::experiment::prior::read_log(&dir.join("log.csv"))
        .map_err(|e| bad(&dir.join("log.csv"), e))?;
    let mut page = Page::new(&format!("Prior training: {}", dir.display()), dir);
    page.heading("Result");
    let last = log.last().map_or(0.0, |r| r[0]);
    page.para(&format!(
        "{} iterations logged (last {last}); each row below is a window of {} iterations, rates weighted by the episodes that ended in it.",
        log.len(),
        crate::experiment::prior::CURVE_WINDOW
    ));
    let pct = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.1}"));
    let rows: Vec<Vec<String>> = crate::experiment::prior::windows(&log)
        .iter()
        .map(|w| {
            vec![
                format!("{}–{}", w.iterations.0, w.iterations.1),
                format!("{:.4}", w.mean_reward),
                format!("{}", w.episodes),
                pct(w.right_pct),
                pct(w.falls_pct),
            ]
        })
        .collect();
    page.table(
        &[
            "iterations",
            "mean reward",
            "episodes ended",
            "right foot first %",
            "falls %",
        ],
        &rows,
    );
    page.heading("Training curve");
    let fig_path = page.figures_dir()?.join("curve.svg");
    crate::experiment::prior::plot_curve(dir, &fig_path).map_err(|e| bad(&fig_path, e))?;
    page.image(
        &fig_path,
        "training curve: mean reward, right foot first, falls per window",
    )?;
    page.heading("Reproduce");
    let p = &cfg.ppo;
    let settings = format!(
        "bk-train prior --out {} --iterations {} --checkpoint-every {} --seed {} --envs {} --steps-per-env {} --minibatches {} --entropy-coef {} --randomisation RANDOMISATION.json",
        dir.display(),
        cfg.iterations,
        cfg.checkpoint_every,
        p.seed,
        p.num_envs,
        p.steps_per_env,
        p.minibatches,
        p.entropy_coef
    );
    let mut start = settings.clone();
    if let Some(i) = &cfg.init {
        let _ = write!(start, " --init {i}");
    }
    if let Some(s) = cfg.init_action_std {
        let _ = write!(start, " --init-action-std {s}");
    }
    page.pre(&format!(
        "{start}\n{settings} --resume   # continue it (the same settings)\n# RANDOMISATION.json: the config's \"randomisation\" object"
    ));
    page.heading("Settings (config.json)");
    page.pre(&pretty(
        &serde_json::to_value(&cfg).map_err(|e| bad(&dir.join("config.json"), e))?,
    ));
    page.finish(out)
}

/// An adaptation run: the rounds, the responses over accepted checkpoints, the command.
fn adaptation(dir: &Path, out: &Path) -> Result<PathBuf, ReportError> {
    let state =
        crate::experiment::adapt::load_state(dir).map_err(|e| bad(&dir.join("state.json"), e))?;
    let c = &state.config;
    let mut page = Page::new(
        &format!("{} seed {}: {}", c.method.label(), c.seed, dir.display()),
        dir,
    );
    page.heading("Rounds");
    page.para(&format!(
        "{} rounds, {} of {} PPO iterations used, bank {} contexts; the prior's mean score on the bank {:.1}.",
        state.rounds.len(),
        state.iterations_used,
        c.budget_iterations,
        c.bank_size,
        state.prior_score
    ));
    let rows: Vec<Vec<String>> = state
        .rounds
        .iter()
        .map(|r| {
            let m = &r.mean;
            vec![
                r.round.to_string(),
                if r.accepted { "accepted" } else { "rejected" }.into(),
                format!("{:?}", r.eta.to_array()),
                format!("{:.3}", m.correct_foot_rate),
                format!("{:.3}", m.y[0]),
                format!("{:.2}", m.y[1]),
                format!("{:.2}", m.y[2]),
                format!("{:.2}", m.y[3]),
                format!("{:.1}", r.score),
                format!("{:.0} + {:.0}", r.train_s, r.eval_s),
            ]
        })
        .collect();
    page.table(
        &[
            "round",
            "decision",
            "η (w_tan, w_spin, w_speed, σ_patch, σ_tan, σ_spin)",
            "q",
            "patch error (m)",
            "v_tan (m/s)",
            "sidespin (rad/s)",
            "ball (m/s)",
            "score",
            "train + eval (s)",
        ],
        &rows,
    );
    page.heading("Responses over accepted checkpoints");
    let fig = Figure::new(
        "Normalised mean responses on the bank",
        "accepted checkpoint (0 = prior)",
        "normalised value",
    )
    .caption(format!(
        "{} seed {}, bank {}",
        c.method.label(),
        c.seed,
        c.bank_size
    ))
    .mark(1.0, "");
    let fig = crate::report::comparison::response_evolution(&state)
        .into_iter()
        .fold(fig, |f, s| f.with(s));
    page.figure(
        &fig,
        "normalised mean responses and score over the accepted checkpoints",
    )?;
    page.heading("Reproduce");
    let cmd = format!(
        "bk-train adapt --method {} --out {} --seed {} --inner {} --budget {} --bank {} --prior PRIOR.bkppo --randomisation RANDOMISATION.json",
        c.method.name(),
        dir.display(),
        c.seed,
        c.inner_iterations,
        c.budget_iterations,
        c.bank_size,
    );
    page.pre(&format!(
        "{cmd}\n{cmd} --resume   # continue it (the same settings)\n# RANDOMISATION.json: the settings' \"randomisation\" object"
    ));
    page.heading("Settings (state.json's config)");
    let raw: serde_json::Value =
        serde_json::to_value(c).map_err(|e| bad(&dir.join("state.json"), e))?;
    page.pre(&pretty(&raw));
    page.finish(out)
}

/// A comparison: its tables, every figure, the command.
fn comparison(dir: &Path, out: &Path) -> Result<PathBuf, ReportError> {
    let path = dir.join("comparison.json");
    let c: crate::experiment::compare::Comparison = read_json(&path)?;
    let mut page = Page::new(&format!("Comparison: {}", dir.display()), dir);
    page.heading("Tables");
    page.text_tables(&crate::report::comparison::tables(&c));
    page.heading("Figures");
    let flights = crate::experiment::compare::flight_paths(dir, &c).map_err(|e| bad(dir, e))?;
    let figs = crate::report::comparison::figures(dir, &c, flights.as_ref(), Format::Svg)
        .map_err(|e| bad(dir, e))?;
    for (p, what) in &figs {
        page.image(p, what)?;
    }
    page.heading("Reproduce");
    let cfg = &c.config;
    page.pre(&format!(
        "bk-train compare --out {} --methods {} --seeds {} --contexts {} --inner {} --budget {} --bank {}",
        dir.display(),
        cfg.methods.iter().map(|m| m.name()).collect::<Vec<_>>().join(","),
        cfg.seeds.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(","),
        cfg.eval_contexts,
        cfg.template.inner_iterations,
        cfg.template.budget_iterations,
        cfg.template.bank_size
    ));
    page.heading("Settings");
    page.pre(&pretty(
        &serde_json::to_value(&c.config).map_err(|e| bad(&path, e))?,
    ));
    page.finish(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_tables_become_html_tables_with_numbers_right_aligned() {
        let text = "5 seeds\n\nTable A (x)\nMethod       Score [95% CI]   Gap\nRISE         369.3 [368.5,370.0]  1155.7\nLP curriculum  396.3 [1,2]  --- \n(a note)\n";
        let html = text_tables_html(text);
        assert_eq!(
            html,
            "<pre>5 seeds</pre>\n<table><caption>Table A (x)</caption>\n\
             <tr><th>Method</th><th>Score [95% CI]</th><th>Gap</th></tr>\n\
             <tr><td>RISE</td><td class=\"n\">369.3 [368.5,370.0]</td><td class=\"n\">1155.7</td></tr>\n\
             <tr><td>LP curriculum</td><td class=\"n\">396.3 [1,2]</td><td>---</td></tr>\n\
             </table>\n<p>(a note)</p>\n"
        );
    }

    #[test]
    fn escape_makes_text_inert() {
        assert_eq!(
            escape("<a href=\"x\">&</a>"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&lt;/a&gt;"
        );
    }

    #[test]
    fn a_folder_that_is_not_a_run_is_named() {
        let d = std::env::temp_dir().join(format!("bk-report-none-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let e = write(&d).unwrap_err();
        assert!(e.to_string().contains("not a run folder"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
