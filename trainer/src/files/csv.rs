//! Reading the project's small CSV tables (responses, calibration data) with
//! errors that name the file, the line and the reason. Fields are separated
//! by commas; a field may be enclosed in double quotes (then it may hold
//! commas; a quote inside a quoted field is not supported).

/// A defect in a CSV file.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{path}:{line}: {reason}")]
pub struct CsvError {
    /// File.
    pub path: String,
    /// Line, 1-based (0 when the file could not be read).
    pub line: usize,
    /// What is wrong.
    pub reason: String,
}

/// A data row: its line number and fields.
#[derive(Clone, Debug, PartialEq)]
pub struct Record<'a> {
    /// Line in the file.
    pub line: usize,
    fields: Vec<&'a str>,
    columns: &'a [&'a str],
    path: &'a str,
}

impl<'a> Record<'a> {
    fn err(&self, reason: String) -> CsvError {
        CsvError {
            path: self.path.to_string(),
            line: self.line,
            reason,
        }
    }

    /// Field `i` as text.
    pub fn text(&self, i: usize) -> &'a str {
        self.fields[i]
    }

    /// Field `i` as a finite number.
    pub fn number(&self, i: usize) -> Result<f64, CsvError> {
        let v = self.fields[i].parse::<f64>().map_err(|_| {
            self.err(format!(
                "{} = {:?} is not a number",
                self.columns[i], self.fields[i]
            ))
        })?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(format!(
                "{} = {} is not finite",
                self.columns[i], self.fields[i]
            )))
        }
    }

    /// Field `i` as a non-negative integer.
    pub fn integer(&self, i: usize) -> Result<u64, CsvError> {
        self.fields[i].parse::<u64>().map_err(|_| {
            self.err(format!(
                "{} = {:?} is not a non-negative integer",
                self.columns[i], self.fields[i]
            ))
        })
    }

    /// An error about this row.
    pub fn error(&self, reason: impl Into<String>) -> CsvError {
        self.err(reason.into())
    }
}

/// Splits `text` into records after checking the header is exactly `columns`.
/// Blank lines are skipped; an empty file or one without data rows is an error.
pub fn records<'a>(
    text: &'a str,
    path: &'a str,
    columns: &'a [&'a str],
) -> Result<Vec<Record<'a>>, CsvError> {
    let err = |line: usize, reason: String| CsvError {
        path: path.to_string(),
        line,
        reason,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
    let Some((header_line, header)) = lines.find(|(_, l)| !l.trim().is_empty()) else {
        return Err(err(
            1,
            format!("empty file: expected the header {}", columns.join(",")),
        ));
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    if names != columns {
        let missing: Vec<_> = columns.iter().filter(|c| !names.contains(c)).collect();
        let extra: Vec<_> = names.iter().filter(|n| !columns.contains(n)).collect();
        return Err(err(
            header_line,
            format!(
                "header must be exactly {}; missing {:?}, extra {:?}{}",
                columns.join(","),
                missing,
                extra,
                if missing.is_empty() && extra.is_empty() {
                    " (order differs)"
                } else {
                    ""
                }
            ),
        ));
    }
    let mut out = Vec::new();
    for (line, l) in lines {
        if l.trim().is_empty() {
            continue;
        }
        let fields = split_fields(l).map_err(|reason| err(line, reason))?;
        if fields.len() != columns.len() {
            return Err(err(
                line,
                format!("{} fields, expected {}", fields.len(), columns.len()),
            ));
        }
        out.push(Record {
            line,
            fields,
            columns,
            path,
        });
    }
    if out.is_empty() {
        return Err(err(header_line, "no data rows after the header".into()));
    }
    Ok(out)
}

/// The fields of one line: comma-separated, each trimmed; a field that starts
/// with a double quote runs to the next one (its commas kept, the quotes
/// dropped).
fn split_fields(line: &str) -> Result<Vec<&str>, String> {
    let mut out = Vec::new();
    let mut rest = line;
    loop {
        let t = rest.trim_start();
        if let Some(q) = t.strip_prefix('"') {
            let Some(end) = q.find('"') else {
                return Err("a quoted field has no closing quote".into());
            };
            out.push(&q[..end]);
            let after = q[end + 1..].trim_start();
            match after.strip_prefix(',') {
                Some(next) => rest = next,
                None if after.is_empty() => return Ok(out),
                None => return Err(
                    "text after a closing quote (a quote inside a quoted field is not supported)"
                        .into(),
                ),
            }
        } else {
            match rest.find(',') {
                Some(i) => {
                    out.push(rest[..i].trim());
                    rest = &rest[i + 1..];
                }
                None => {
                    out.push(rest.trim());
                    return Ok(out);
                }
            }
        }
    }
}

/// Reads a file for [`records`]: its text, or an error naming it.
pub fn read(path: &std::path::Path) -> Result<String, CsvError> {
    std::fs::read_to_string(path).map_err(|e| CsvError {
        path: path.display().to_string(),
        line: 0,
        reason: format!("cannot read: {e}"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const COLS: [&str; 2] = ["a", "b"];

    #[test]
    fn header_rows_and_errors() {
        let r = records("a,b\n1,x\n\n2.5,y\n", "t.csv", &COLS).unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r[1].line, 4);
        assert_eq!(r[1].number(0).unwrap(), 2.5);
        assert_eq!(r[0].text(1), "x");
        assert_eq!(
            r[0].number(1).unwrap_err().to_string(),
            "t.csv:2: b = \"x\" is not a number"
        );
        assert_eq!(records("b,a\n1,2\n", "t.csv", &COLS).unwrap_err().line, 1);
        assert!(
            records("b,a\n", "t.csv", &COLS)
                .unwrap_err()
                .reason
                .contains("(order differs)")
        );
        assert_eq!(
            records("a,b\n1\n", "t.csv", &COLS).unwrap_err().to_string(),
            "t.csv:2: 1 fields, expected 2"
        );
        assert!(
            records("", "t.csv", &COLS)
                .unwrap_err()
                .reason
                .starts_with("empty file")
        );
        assert_eq!(
            records("a,b\n", "t.csv", &COLS).unwrap_err().reason,
            "no data rows after the header"
        );
    }

    #[test]
    fn quoted_fields_keep_their_commas() {
        let r = records("a,b\n1,\"x, y\"\n\"2\" , z\n,\n", "t.csv", &COLS).unwrap();
        assert_eq!(r[0].text(1), "x, y");
        assert_eq!(r[1].number(0).unwrap(), 2.0);
        assert_eq!(r[1].text(1), "z");
        assert_eq!((r[2].text(0), r[2].text(1)), ("", ""));
        assert_eq!(
            records("a,b\n1,\"x\n", "t.csv", &COLS)
                .unwrap_err()
                .to_string(),
            "t.csv:2: a quoted field has no closing quote"
        );
        assert_eq!(
            records("a,b\n\"1\"2,x\n", "t.csv", &COLS).unwrap_err().line,
            2
        );
    }
}
