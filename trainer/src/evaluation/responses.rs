//! The responses CSV: one row per seed and matched context,
//!
//! ```text
//! seed,context,e_patch_m,v_tan_mps,spin_radps,v_ball_mps,alignment,correct_foot,spin_total_radps
//! 0,0,0.0213,8.1,11.9,8.7,0.91,1,14.2
//! ```
//!
//! `spin_radps` is the spin channel (sidespin, |ω·z|), `spin_total_radps` the
//! whole spin |ω|. Files without the last column (written before it existed,
//! or by hand) are read too, their |ω| taken as the sidespin
//! ([`ResponseTable::has_spin_total`] says which a file was).
//!
//! Every defect — a missing or extra column, a non-numeric or non-finite value, a
//! correct-foot flag other than 0 or 1, a repeated (seed, context), an empty file,
//! rows that do not match another file's — is an error naming the file, the line
//! and the reason.

use crate::rise::response::Response;
use std::collections::HashMap;
use std::path::Path;

/// The header, exactly, as written.
pub const COLUMNS: [&str; 9] = [
    "seed",
    "context",
    "e_patch_m",
    "v_tan_mps",
    "spin_radps",
    "v_ball_mps",
    "alignment",
    "correct_foot",
    "spin_total_radps",
];

pub use crate::files::csv::CsvError;

/// One row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    /// Training seed.
    pub seed: u64,
    /// Matched-context index.
    pub context: u64,
    /// The kick's response.
    pub response: Response,
    /// Line in the file.
    pub line: usize,
}

/// A parsed responses file.
#[derive(Clone, Debug, PartialEq)]
pub struct ResponseTable {
    /// Where it came from.
    pub path: String,
    /// Rows in file order.
    pub rows: Vec<Row>,
    /// Whether the file had the `spin_total_radps` column (without it, each
    /// row's |ω| is its sidespin).
    pub has_spin_total: bool,
}

impl ResponseTable {
    /// Reads and parses a file.
    pub fn read(path: impl AsRef<Path>) -> Result<ResponseTable, CsvError> {
        let path = path.as_ref();
        Self::parse(&crate::files::csv::read(path)?, &path.display().to_string())
    }

    /// Parses CSV text; `path` names it in errors.
    pub fn parse(text: &str, path: &str) -> Result<ResponseTable, CsvError> {
        let mut rows = Vec::new();
        let mut seen: HashMap<(u64, u64), usize> = HashMap::new();
        // A header one field short is the older file without |ω| (every column but the last).
        let header = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
        let has_spin_total = header.split(',').count() != COLUMNS.len() - 1;
        let columns = if has_spin_total {
            &COLUMNS[..]
        } else {
            &COLUMNS[..COLUMNS.len() - 1]
        };
        let records = crate::files::csv::records(text, path, columns).map_err(|mut e| {
            if e.reason.starts_with("header must be exactly") {
                e.reason
                    .push_str(" (the last column, spin_total_radps, may be left out)");
            }
            e
        })?;
        for rec in records {
            let seed = rec.integer(0)?;
            let context = rec.integer(1)?;
            let correct_foot = match rec.text(7) {
                "0" => false,
                "1" => true,
                other => return Err(rec.error(format!("correct_foot = {other:?} must be 0 or 1"))),
            };
            let spin = rec.number(4)?;
            let spin_total = if has_spin_total { rec.number(8)? } else { spin };
            let response = Response {
                e_patch: rec.number(2)?,
                v_tan: rec.number(3)?,
                spin,
                spin_total,
                v_ball: rec.number(5)?,
                alignment: rec.number(6)?,
                correct_foot,
            };
            if let Some(first) = seen.insert((seed, context), rec.line) {
                return Err(rec.error(format!(
                    "seed {seed}, context {context} repeats line {first}"
                )));
            }
            rows.push(Row {
                seed,
                context,
                response,
                line: rec.line,
            });
        }
        Ok(ResponseTable {
            path: path.to_string(),
            rows,
            has_spin_total,
        })
    }

    /// The responses, in file order.
    pub fn responses(&self) -> Vec<Response> {
        self.rows.iter().map(|r| r.response).collect()
    }

    /// For each row of `self`, the index of the row of `other` with the same
    /// (seed, context); every row of either file must have its match.
    pub fn match_with(&self, other: &ResponseTable) -> Result<Vec<usize>, CsvError> {
        let index: HashMap<(u64, u64), usize> = other
            .rows
            .iter()
            .enumerate()
            .map(|(i, r)| ((r.seed, r.context), i))
            .collect();
        let mut pairs = Vec::with_capacity(self.rows.len());
        for r in &self.rows {
            match index.get(&(r.seed, r.context)) {
                Some(&j) => pairs.push(j),
                None => {
                    return Err(CsvError {
                        path: self.path.clone(),
                        line: r.line,
                        reason: format!(
                            "seed {}, context {} has no match in {}",
                            r.seed, r.context, other.path
                        ),
                    });
                }
            }
        }
        if other.rows.len() != self.rows.len() {
            let mine: std::collections::HashSet<(u64, u64)> =
                self.rows.iter().map(|r| (r.seed, r.context)).collect();
            if let Some(r) = other
                .rows
                .iter()
                .find(|r| !mine.contains(&(r.seed, r.context)))
            {
                return Err(CsvError {
                    path: other.path.clone(),
                    line: r.line,
                    reason: format!(
                        "seed {}, context {} has no match in {}",
                        r.seed, r.context, self.path
                    ),
                });
            }
        }
        Ok(pairs)
    }

    /// Writes rows in this format.
    pub fn to_csv(rows: &[(u64, u64, Response)]) -> String {
        let mut s = COLUMNS.join(",");
        s.push('\n');
        for (seed, context, r) in rows {
            s.push_str(&format!(
                "{seed},{context},{},{},{},{},{},{},{}\n",
                r.e_patch,
                r.v_tan,
                r.spin,
                r.v_ball,
                r.alignment,
                r.correct_foot as u8,
                r.spin_total
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str =
        "seed,context,e_patch_m,v_tan_mps,spin_radps,v_ball_mps,alignment,correct_foot";

    fn parse(body: &str) -> Result<ResponseTable, CsvError> {
        ResponseTable::parse(&format!("{HEADER}\n{body}"), "r.csv")
    }

    #[test]
    fn parses_and_round_trips() {
        let t = parse("0,0,0.02,8.1,11.9,8.7,0.91,1\n0,1,0.05,7.0,9.0,8.0,0.85,0\n").unwrap();
        assert_eq!(t.rows.len(), 2);
        assert_eq!(t.rows[1].line, 3);
        assert!(!t.rows[1].response.correct_foot);
        let rows: Vec<_> = t
            .rows
            .iter()
            .map(|r| (r.seed, r.context, r.response))
            .collect();
        let again = ResponseTable::parse(&ResponseTable::to_csv(&rows), "r.csv").unwrap();
        assert_eq!(again.responses(), t.responses());
    }

    #[test]
    fn the_whole_spin_survives_a_round_trip_and_old_files_still_read() {
        let mut r = Response::new(0.03, 7.5, 11.0, 8.2, 0.9, true);
        r.spin_total = 14.25;
        let text = ResponseTable::to_csv(&[(3, 0, r)]);
        assert!(text.starts_with(&COLUMNS.join(",")), "{text}");
        let t = ResponseTable::parse(&text, "w.csv").unwrap();
        assert!(t.has_spin_total);
        assert_eq!(t.responses(), vec![r]);
        let old = parse("0,0,0.02,8.1,11.9,8.7,0.91,1\n").unwrap();
        assert!(!old.has_spin_total);
        assert_eq!(old.rows[0].response.spin_total, 11.9);
        let e = ResponseTable::parse(
            &format!("{}\n0,0,0.02,8.1,11.9,8.7,0.91,1\n", COLUMNS.join(",")),
            "w.csv",
        )
        .unwrap_err()
        .to_string();
        assert_eq!(e, "w.csv:2: 8 fields, expected 9");
    }

    #[test]
    fn every_defect_names_its_line() {
        let e = |body: &str| parse(body).unwrap_err().to_string();
        assert_eq!(
            e("0,0,0.02,8.1,11.9,8.7,0.91\n"),
            "r.csv:2: 7 fields, expected 8"
        );
        assert_eq!(
            e("0,0,0.02,8.1,11.9,8.7,0.91,1,5\n"),
            "r.csv:2: 9 fields, expected 8"
        );
        assert_eq!(
            e("0,0,0.02,8.1,11.9,8.7,0.91,1\n0,1,abc,8.1,11.9,8.7,0.91,1\n"),
            "r.csv:3: e_patch_m = \"abc\" is not a number"
        );
        assert_eq!(
            e("0,0,0.02,NaN,11.9,8.7,0.91,1\n"),
            "r.csv:2: v_tan_mps = NaN is not finite"
        );
        assert_eq!(
            e("0,0,0.02,8.1,inf,8.7,0.91,1\n"),
            "r.csv:2: spin_radps = inf is not finite"
        );
        assert_eq!(
            e("0,0,0.02,8.1,11.9,8.7,0.91,2\n"),
            "r.csv:2: correct_foot = \"2\" must be 0 or 1"
        );
        assert_eq!(
            e("-1,0,0.02,8.1,11.9,8.7,0.91,1\n"),
            "r.csv:2: seed = \"-1\" is not a non-negative integer"
        );
        assert_eq!(
            e("0,0,0.02,8.1,11.9,8.7,0.91,1\n0,0,0.02,8.1,11.9,8.7,0.91,1\n"),
            "r.csv:3: seed 0, context 0 repeats line 2"
        );
        assert_eq!(e(""), "r.csv:1: no data rows after the header");
        let empty = ResponseTable::parse("", "r.csv").unwrap_err().to_string();
        assert!(empty.starts_with("r.csv:1: empty file"), "{empty}");
        let bad_header = ResponseTable::parse(
            "seed,context,e_patch_m,v_tan_mps,spin,v_ball_mps,alignment,correct_foot\n",
            "r.csv",
        )
        .unwrap_err()
        .to_string();
        assert!(
            bad_header.contains("missing [\"spin_radps\"], extra [\"spin\"]")
                && bad_header.contains("spin_total_radps, may be left out"),
            "{bad_header}"
        );
    }

    #[test]
    fn matching_requires_every_row() {
        let a = parse("0,0,0.02,8,11,8,0.9,1\n0,1,0.02,8,11,8,0.9,1\n").unwrap();
        let b = ResponseTable::parse(
            &format!("{HEADER}\n0,1,0.05,6,3,8,0.8,1\n0,0,0.05,6,3,8,0.8,1\n"),
            "b.csv",
        )
        .unwrap();
        assert_eq!(a.match_with(&b).unwrap(), vec![1, 0]);
        let c =
            ResponseTable::parse(&format!("{HEADER}\n0,1,0.05,6,3,8,0.8,1\n"), "c.csv").unwrap();
        assert_eq!(
            a.match_with(&c).unwrap_err().to_string(),
            "r.csv:2: seed 0, context 0 has no match in c.csv"
        );
        assert_eq!(
            c.match_with(&a).unwrap_err().to_string(),
            "r.csv:2: seed 0, context 0 has no match in c.csv"
        );
    }
}
