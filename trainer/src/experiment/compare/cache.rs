//! A run's terminal evaluation, computed once and cached in its folder
//! (`eval.responses.csv`, `eval.flights.csv`, `eval.seconds`), so a collect or a
//! resumed comparison does not evaluate again.

use crate::evaluation::responses::ResponseTable;
use crate::experiment::adapt::{AdaptError, responses_csv, scored_response};
use crate::experiment::prior::first_impacts;
use crate::rise::Response;
use crate::sim::{Context, KickTask};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

use crate::experiment::adapt::io;

/// One flight's figures.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlightFigures {
    /// Top-view bow, m.
    pub bow_m: f64,
    /// Heading change, degrees.
    pub heading_change_deg: f64,
    /// Lateral error at the target plane, m.
    pub lateral_m: f64,
    /// Bow of the flight before the first landing ([`crate::ball::flight::Carry`]),
    /// m (`None`: launched along the ground, or evaluated before carries were
    /// recorded).
    #[serde(default)]
    pub carry_bow_m: Option<f64>,
    /// Heading change of that flight, degrees.
    #[serde(default)]
    pub carry_heading_deg: Option<f64>,
}

/// The header of `eval.flights.csv`.
pub(crate) const FLIGHTS_HEADER: &str =
    "bow_m,heading_change_deg,lateral_m,carry_bow_m,carry_heading_change_deg";

/// Evaluates the policy file `bytes` on `contexts`: the scored responses and
/// every kicked ball's flight figures.
pub fn terminal_evaluation(
    bytes: &[u8],
    task: &Arc<KickTask>,
    contexts: &[Context],
) -> Result<(Vec<Response>, Vec<FlightFigures>), AdaptError> {
    let episodes = first_impacts(bytes, task, contexts)?;
    let r = task.ball.ball.radius;
    Ok((
        episodes.iter().map(|e| scored_response(e, r)).collect(),
        episodes
            .iter()
            .filter_map(|e| e.flight.as_ref())
            .map(|f| FlightFigures {
                bow_m: f.bow_m,
                heading_change_deg: f.heading_change_deg,
                lateral_m: f.lateral_m,
                carry_bow_m: f.carry.map(|c| c.bow_m),
                carry_heading_deg: f.carry.map(|c| c.heading_change_deg),
            })
            .collect(),
    ))
}

pub(crate) fn flights_csv(f: &[FlightFigures]) -> String {
    let cell = |x: Option<f64>| x.map_or(String::new(), |v| v.to_string());
    let mut s = format!("{FLIGHTS_HEADER}\n");
    for x in f {
        s.push_str(&format!(
            "{},{},{},{},{}\n",
            x.bow_m,
            x.heading_change_deg,
            x.lateral_m,
            cell(x.carry_bow_m),
            cell(x.carry_heading_deg)
        ));
    }
    s
}

/// `eval.flights.csv`: the flights, and whether the file records carries (a
/// file written before them has only the first three columns).
pub(crate) fn read_flights_table(path: &Path) -> Result<(Vec<FlightFigures>, bool), AdaptError> {
    let bytes = crate::files::durable::read_maybe_compressed(path).map_err(io(path))?;
    let text = String::from_utf8_lossy(&bytes);
    let has_carry = text.lines().next() == Some(FLIGHTS_HEADER);
    let bad = |i: usize| AdaptError::State {
        path: path.to_path_buf(),
        what: format!("line {}: expected {FLIGHTS_HEADER}", i + 1),
    };
    let rows = text
        .lines()
        .enumerate()
        .skip(1)
        .map(|(i, l)| {
            let cells: Vec<&str> = l.split(',').collect();
            let num = |c: &str| c.parse::<f64>().map_err(|_| bad(i));
            let opt = |c: &str| -> Result<Option<f64>, AdaptError> {
                if c.is_empty() {
                    Ok(None)
                } else {
                    num(c).map(Some)
                }
            };
            let (b, h, l, cb, ch) = match cells[..] {
                [b, h, l] if !has_carry => (b, h, l, "", ""),
                [b, h, l, cb, ch] if has_carry => (b, h, l, cb, ch),
                _ => return Err(bad(i)),
            };
            Ok(FlightFigures {
                bow_m: num(b)?,
                heading_change_deg: num(h)?,
                lateral_m: num(l)?,
                carry_bow_m: opt(cb)?,
                carry_heading_deg: opt(ch)?,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((rows, has_carry))
}

pub(crate) fn read_flights(path: &Path) -> Result<Vec<FlightFigures>, AdaptError> {
    read_flights_table(path).map(|(rows, _)| rows)
}

/// Responses, flights and the seconds the evaluation took (`None`: a cache
/// written before its seconds were kept).
pub(crate) type CachedEvaluation = (Vec<Response>, Vec<FlightFigures>, Option<f64>);

/// The file beside a run's cached terminal evaluation that keeps the seconds
/// it took, so a later `--collect` still reports them.
pub(crate) const EVAL_SECONDS: &str = "eval.seconds";

/// Evaluated once, cached in `dir`: the responses and flights of `bytes`.
pub(crate) fn cached_evaluation(
    dir: &Path,
    seed: u64,
    bytes: &[u8],
    task: &Arc<KickTask>,
    contexts: &[Context],
) -> Result<CachedEvaluation, AdaptError> {
    let (rp, fp) = (dir.join("eval.responses.csv"), dir.join("eval.flights.csv"));
    use crate::files::durable::is_file_maybe_compressed as there;
    if there(&rp) && there(&fp) {
        let t = ResponseTable::read(&rp).map_err(|e| AdaptError::State {
            path: rp.clone(),
            what: e.to_string(),
        })?;
        // A cache from before |ω| or the carries were recorded is evaluated again.
        let (flights, has_carry) = read_flights_table(&fp)?;
        if t.rows.len() == contexts.len() && t.has_spin_total && has_carry {
            // The seconds the evaluation took, when it was recorded.
            let secs = std::fs::read_to_string(dir.join(EVAL_SECONDS))
                .ok()
                .and_then(|s| s.trim().parse::<f64>().ok());
            return Ok((t.responses(), flights, secs));
        }
    }
    let t0 = std::time::Instant::now();
    let (responses, flights) = terminal_evaluation(bytes, task, contexts)?;
    let secs = t0.elapsed().as_secs_f64();
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    // The seconds first: the cache is whole only once both tables are
    // written, so a run killed in between evaluates again and keeps them.
    let sp = dir.join(EVAL_SECONDS);
    crate::files::durable::write_atomic(&sp, format!("{secs:.1}\n").as_bytes()).map_err(io(&sp))?;
    crate::files::durable::write_atomic(&rp, responses_csv(seed, &responses).as_bytes())
        .map_err(io(&rp))?;
    crate::files::durable::write_atomic(&fp, flights_csv(&flights).as_bytes()).map_err(io(&fp))?;
    Ok((responses, flights, Some(secs)))
}
