//! One page per run: `report.html` in a run folder — the run's settings, its
//! tables, every figure inline (SVG, base64 data URIs: no files beside it, no
//! server) and the command that reproduces it. A prior run (`bk-train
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

/// Standard base64 (RFC 4648, with padding), for the figures' data URIs.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Text with `&`, `<`, `>` and `"` escaped for HTML.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A page being assembled.
struct Page {
    html: String,
    scratch: PathBuf,
    figures: usize,
}

impl Page {
    fn new(title: &str, dir: &Path) -> Page {
        let mut html = String::new();
        let _ = write!(
            html,
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{t}</title>\n\
             <style>body{{font-family:sans-serif;max-width:980px;margin:2em auto;color:#222}}\
             pre{{background:#f4f4f4;padding:.8em;overflow-x:auto;font-size:12px}}\
             img{{max-width:100%;border:1px solid #ddd;margin:.5em 0}}\
             table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 6px;font-size:13px}}</style>\n\
             </head><body>\n<h1>{t}</h1>\n<p>Run folder: <code>{d}</code></p>\n",
            t = escape(title),
            d = escape(&dir.display().to_string())
        );
        Page {
            html,
            scratch: std::env::temp_dir().join(format!(
                "bk-report-{}-{}",
                std::process::id(),
                SCRATCH.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
            )),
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

    /// An image file inlined (SVG or PNG by its name).
    fn image(&mut self, path: &Path, alt: &str) -> Result<(), ReportError> {
        let bytes = std::fs::read(path).map_err(io(path))?;
        let mime = match Format::of(path) {
            Format::Svg => "image/svg+xml",
            Format::Png => "image/png",
        };
        let _ = writeln!(
            self.html,
            "<figure><img alt=\"{}\" src=\"data:{mime};base64,{}\"><figcaption>{}</figcaption></figure>",
            escape(alt),
            base64(&bytes),
            escape(alt)
        );
        self.figures += 1;
        Ok(())
    }

    /// A figure drawn for the page (SVG), inlined.
    fn figure(&mut self, fig: &Figure, alt: &str) -> Result<(), ReportError> {
        std::fs::create_dir_all(&self.scratch).map_err(io(&self.scratch))?;
        let path = self.scratch.join(format!("f{}.svg", self.figures));
        fig.write(&path).map_err(|e| bad(&path, e))?;
        self.image(&path, alt)
    }

    fn finish(mut self, path: &Path) -> Result<PathBuf, ReportError> {
        self.html.push_str(
            "<script>\nwindow.addEventListener('error', function (e) {\n  var b = document.body; b.dataset.errors = (b.dataset.errors || '') + e.message + ';';\n});\n\
             window.addEventListener('load', function () {\n  var imgs = Array.prototype.slice.call(document.images);\n  var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length;\n  document.body.dataset.images = ok + '/' + imgs.length;\n});\n</script>\n</body></html>\n",
        );
        let _ = std::fs::remove_dir_all(&self.scratch);
        std::fs::write(path, &self.html).map_err(io(path))?;
        Ok(path.to_path_buf())
    }
}

static SCRATCH: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Writes `report.html` into the run folder `dir` and returns its path.
pub fn write(dir: &Path) -> Result<PathBuf, ReportError> {
    let out = dir.join("report.html");
    if dir.join("comparison.json").is_file() {
        comparison(dir, &out)
    } else if dir.join("state.json").is_file() {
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
    let fig_path = page.scratch.join("curve.svg");
    std::fs::create_dir_all(&page.scratch).map_err(io(&page.scratch))?;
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
    page.pre(&crate::report::comparison::tables(&c));
    page.heading("Figures");
    std::fs::create_dir_all(&page.scratch).map_err(io(&page.scratch))?;
    let figs = crate::report::comparison::figures(dir, &c, Format::Svg).map_err(|e| bad(dir, e))?;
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
    fn base64_of_hand_checked_strings() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
        assert_eq!(base64(&[0xff, 0xfe, 0x00]), "//4A");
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
