//! One row of Table `tab:matched`: score with its 95 % bootstrap interval, gap,
//! joint coverage, CVaR10, response regret, correct-foot rate, and the win rate
//! over a comparator on matched contexts.

use super::bootstrap::{BootstrapConfig, mean_interval};
use super::score::{EvalConstants, Thresholds, cvar, win_rate};
use crate::rise::response::Response;
use serde::{Deserialize, Serialize};

/// The evaluation of one method's responses.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Rows (seeds × matched contexts).
    pub n: usize,
    /// Mean `J_eval`.
    pub score: f64,
    /// Lower bound of the 95 % bootstrap interval of the score.
    pub score_ci_low: f64,
    /// Upper bound.
    pub score_ci_high: f64,
    /// `J_max − score`.
    pub gap: f64,
    /// Share of rows with regret 0, %.
    pub coverage_pct: f64,
    /// Mean score of the worst 10 % of rows.
    pub cvar10: f64,
    /// Mean `eq:regret` over rows.
    pub regret: f64,
    /// Share of rows where the correct foot struck first, %.
    pub correct_foot_pct: f64,
    /// With a comparator: share of matched rows where this method scores higher, %.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub win_pct: Option<f64>,
}

/// Evaluates `responses`; with `against` (the same contexts, same order) also the
/// win rate over it.
///
/// # Panics
/// If `against` has another length than `responses`.
pub fn summarize(
    responses: &[Response],
    against: Option<&[Response]>,
    constants: &EvalConstants,
    thresholds: &Thresholds,
    bootstrap: &BootstrapConfig,
) -> Summary {
    let n = responses.len();
    let scores: Vec<f64> = responses.iter().map(|r| constants.j_eval(r)).collect();
    let d = n.max(1) as f64;
    let score = scores.iter().sum::<f64>() / d;
    let ci = mean_interval(&scores, bootstrap);
    let regrets: Vec<f64> = responses.iter().map(|r| thresholds.regret(r)).collect();
    let covered = regrets.iter().filter(|r| **r == 0.0).count();
    let correct = responses.iter().filter(|r| r.correct_foot).count();
    let win_pct = against.map(|other| {
        let theirs: Vec<f64> = other.iter().map(|r| constants.j_eval(r)).collect();
        100.0 * win_rate(&scores, &theirs)
    });
    Summary {
        n,
        score,
        score_ci_low: ci.low,
        score_ci_high: ci.high,
        gap: constants.gap(score),
        coverage_pct: 100.0 * covered as f64 / d,
        cvar10: cvar(&scores, 0.10),
        regret: regrets.iter().sum::<f64>() / d,
        correct_foot_pct: 100.0 * correct as f64 / d,
        win_pct,
    }
}

/// A mean over independent runs (seeds) with its 95 % Student-t interval:
/// `x̄ ± t₀.₉₇₅(k−1) · s/√k` over the `k` per-run values (NaN bounds for one run).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OverRuns {
    /// Runs.
    pub k: usize,
    /// Mean of the per-run values.
    pub mean: f64,
    /// Lower bound (NaN, `null` in JSON, with one run).
    #[serde(deserialize_with = "nan_if_null")]
    pub low: f64,
    /// Upper bound.
    #[serde(deserialize_with = "nan_if_null")]
    pub high: f64,
}

/// A number JSON wrote as `null` (serde_json's NaN) read back as NaN.
pub(crate) fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// The 0.975 quantile of Student's t with `df` degrees of freedom (tabulated
/// to 30, then the normal's 1.960; `df` = 0 gives NaN).
pub fn t_975(df: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::NAN,
        d if d <= 30 => T[d - 1],
        _ => 1.960,
    }
}

/// The mean of `values` (one per run) and its 95 % Student-t interval.
pub fn over_runs(values: &[f64]) -> OverRuns {
    let k = values.len();
    let mean = values.iter().sum::<f64>() / k.max(1) as f64;
    if k < 2 {
        return OverRuns {
            k,
            mean,
            low: f64::NAN,
            high: f64::NAN,
        };
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (k - 1) as f64;
    let half = t_975(k - 1) * (var / k as f64).sqrt();
    OverRuns {
        k,
        mean,
        low: mean - half,
        high: mean + half,
    }
}

/// The header of [`table_row`], in the paper's column order.
pub fn table_header(method_width: usize, win: &str) -> String {
    format!(
        "{:<w$}  {:<26}  {:>7}  {:>13}  {:>8}  {:>9}  {:>12}  {:>8}",
        "Method",
        "Score [95% CI]",
        "Gap ↓",
        "Coverage (%)",
        "CVaR10",
        "Regret ↓",
        win,
        "Foot (%)",
        w = method_width
    )
}

/// One formatted table row; `win_pct` is shown as Table II does, in the row of
/// the method that was beaten (the first method's win rate over this one).
pub fn table_row(method: &str, s: &Summary, method_width: usize) -> String {
    let win = s.win_pct.map_or("---".to_string(), |w| format!("{w:.2}"));
    format!(
        "{:<w$}  {:<26}  {:>7.1}  {:>13.3}  {:>8.1}  {:>9.4}  {:>12}  {:>8.2}",
        method,
        format!(
            "{:.1} [{:.1},{:.1}]",
            s.score, s.score_ci_low, s.score_ci_high
        ),
        s.gap,
        s.coverage_pct,
        s.cvar10,
        s.regret,
        win,
        s.correct_foot_pct,
        w = method_width
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_interval_over_runs_is_students_t_hand_computed() {
        // 1..=5: mean 3, s = √2.5, s/√5 = 0.70711, t(4) = 2.776 → ±1.96293.
        let o = over_runs(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!((o.k, o.mean), (5, 3.0));
        assert!((o.low - 1.037_07).abs() < 1e-4, "{o:?}");
        assert!((o.high - 4.962_93).abs() < 1e-4, "{o:?}");
        // two runs 10 and 12: s/√2 = 1, t(1) = 12.706.
        let two = over_runs(&[10.0, 12.0]);
        assert!((two.low - (11.0 - 12.706)).abs() < 1e-9, "{two:?}");
        let one = over_runs(&[7.0]);
        assert_eq!(one.mean, 7.0);
        assert!(one.low.is_nan() && one.high.is_nan());
        assert_eq!(t_975(40), 1.960);
        assert!(t_975(0).is_nan());
        let json = serde_json::to_string(&one).unwrap();
        let back: OverRuns = serde_json::from_str(&json).unwrap();
        assert!(back.low.is_nan() && back.mean == 7.0);
    }

    fn r(e: f64, t: f64, w: f64, v: f64, a: f64, ok: bool) -> Response {
        Response::new(e, t, w, v, a, ok)
    }

    #[test]
    fn summary_hand_computed() {
        let c = EvalConstants::default();
        let th = Thresholds::default();
        let a = [
            r(0.0, 12.0, 1e9, 1e9, 1.0, true),
            r(0.09, 7.0, 5.0, 9.0, 0.81, false),
        ];
        let b = [
            r(0.0, 12.0, 0.0, 0.0, 1.0, true),
            r(0.0, 12.0, 0.0, 0.0, 1.0, true),
        ];
        let s = summarize(&a, Some(&b), &c, &th, &BootstrapConfig::default());
        let j1 = 1525.0;
        let j2 = c.j_eval(&a[1]);
        assert_eq!(s.n, 2);
        assert!((s.score - (j1 + j2) / 2.0).abs() < 1e-9);
        assert!((s.gap - (1525.0 - s.score)).abs() < 1e-9);
        assert_eq!(s.coverage_pct, 50.0);
        assert_eq!(s.cvar10, j2.min(j1));
        assert!((s.regret - 0.51f64.sqrt() / 2.0).abs() < 1e-12);
        assert_eq!(s.correct_foot_pct, 50.0);
        // b scores 1300 on both; a wins the first (1525), loses the second (< 1300).
        assert!(j2 < 1300.0);
        assert_eq!(s.win_pct, Some(50.0));
        assert!(s.score_ci_low <= s.score && s.score <= s.score_ci_high);
        let row = table_row("a", &s, 6);
        assert!(row.contains("50.000") && row.contains("50.00"), "{row}");
    }
}
