//! Reading the project's small CSV tables (responses, calibration data,
//! reference motions) with errors that name the file, the line and the
//! reason. The parsing is the `csv` crate's (RFC 4180: a field in double
//! quotes may hold commas and doubled quotes); what is ours is the check of
//! the header, of each row's width and of each field's type.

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
    fields: csv::StringRecord,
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
    pub fn text(&self, i: usize) -> &str {
        &self.fields[i]
    }

    /// Field `i` as a finite number.
    pub fn number(&self, i: usize) -> Result<f64, CsvError> {
        let v = self.fields[i].parse::<f64>().map_err(|_| {
            self.err(format!(
                "{} = {:?} is not a number",
                self.columns[i], &self.fields[i]
            ))
        })?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(format!(
                "{} = {} is not finite",
                self.columns[i], &self.fields[i]
            )))
        }
    }

    /// Field `i` as a non-negative integer.
    pub fn integer(&self, i: usize) -> Result<u64, CsvError> {
        self.fields[i].parse::<u64>().map_err(|_| {
            self.err(format!(
                "{} = {:?} is not a non-negative integer",
                self.columns[i], &self.fields[i]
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
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    // The line a record starts on, from its byte offset: the reader's own
    // line count, and its offset, do not count the blank lines it skipped.
    let line_at = |byte: u64| {
        let bytes = text.as_bytes();
        let mut at = (byte as usize).min(bytes.len());
        while at < bytes.len() && (bytes[at] == b'\n' || bytes[at] == b'\r') {
            at += 1;
        }
        1 + bytes[..at].iter().filter(|&&b| b == b'\n').count()
    };
    let mut rows = Vec::new();
    for row in reader.records() {
        let row = row.map_err(|e| {
            let line = e.position().map_or(0, |p| line_at(p.byte()));
            err(line, e.to_string())
        })?;
        let line = row.position().map_or(0, |p| line_at(p.byte()));
        // A line of spaces only is a blank line.
        if row.iter().all(str::is_empty) && row.len() <= 1 {
            continue;
        }
        // The tables hold no field that spans lines: one that does is a
        // quote left open.
        if row.iter().any(|f| f.contains('\n')) {
            return Err(err(
                line,
                "a quoted field has no closing quote on its line".into(),
            ));
        }
        rows.push((line, row));
    }
    let mut rows = rows.into_iter();
    let Some((header_line, header)) = rows.next() else {
        return Err(err(
            1,
            format!("empty file: expected the header {}", columns.join(",")),
        ));
    };
    let names: Vec<&str> = header.iter().collect();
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
    for (line, fields) in rows {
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

/// Reads a file for [`records`]: its text, or an error naming it.
/// A table kept compressed (`NAME.gz`, see
/// [`crate::files::durable::read_maybe_compressed`]) is read the same.
pub fn read(path: &std::path::Path) -> Result<String, CsvError> {
    let err = |reason: String| CsvError {
        path: path.display().to_string(),
        line: 0,
        reason,
    };
    let bytes = crate::files::durable::read_maybe_compressed(path)
        .map_err(|e| err(format!("cannot read: {e}")))?;
    String::from_utf8(bytes).map_err(|e| err(format!("not UTF-8 text: {e}")))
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
        // CRLF line ends and a line of spaces
        let r = records("a,b\r\n1,2\r\n   \r\n3,4\r\n", "t.csv", &COLS).unwrap();
        assert_eq!((r.len(), r[1].line), (2, 4));
    }

    #[test]
    fn quoted_fields_keep_their_commas_and_quotes() {
        let r = records("a,b\n1,\"x, y\"\n\"2\" , z\n,\n", "t.csv", &COLS).unwrap();
        assert_eq!(r[0].text(1), "x, y");
        assert_eq!(r[1].number(0).unwrap(), 2.0);
        assert_eq!(r[1].text(1), "z");
        assert_eq!((r[2].text(0), r[2].text(1)), ("", ""));
        // a quote inside a quoted field, doubled (RFC 4180)
        let r = records("a,b\n1,\"the \"\"G1\"\", right foot\"\n", "t.csv", &COLS).unwrap();
        assert_eq!(r[0].text(1), "the \"G1\", right foot");
        assert_eq!(
            records("a,b\n1,\"x\n2,y\n", "t.csv", &COLS)
                .unwrap_err()
                .to_string(),
            "t.csv:2: a quoted field has no closing quote on its line"
        );
    }
}
