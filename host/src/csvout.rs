//! Small CSV writers for the CLI's result files.
//!
//! * [`write_csv`] writes a numeric table: a header line, then one line per row of
//!   `f64`s at full precision (the shortest text that parses back to the same bits).
//! * [`write_table_csv`] writes a table of strings (mixed tables: names, units,
//!   pre-formatted numbers), quoting fields per RFC 4180.
//!
//! Both create the parent directories of `path`, and both return `Err` with a
//! message naming the file instead of panicking. Lines end in `\n`; a header (or
//! field) containing a comma, a double quote, CR or LF is quoted, with inner
//! quotes doubled (RFC 4180 §2.6–2.7).
//!
//! Number format ([`format_f64`]): Rust's `{}` (shortest round-trip) for
//! `1e-5 <= |x| < 1e16` and zero, Rust's `{:e}` (also shortest round-trip, e.g.
//! `1.5e-9`, `1e300`) outside that band so that tiny/huge values do not become
//! hundreds of zeros; `nan`, `inf`, `-inf` for the non-finite values. Every one
//! of these parses back with Rust's `str::parse::<f64>()`, numpy and pandas.

use std::borrow::Cow;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// Formats one `f64` so that `s.parse::<f64>()` gives back the same bits
/// (NaN payloads aside: every NaN is written as `nan`).
pub fn format_f64(x: f64) -> String {
    if x.is_nan() {
        "nan".to_string()
    } else if x.is_infinite() {
        if x > 0.0 {
            "inf".to_string()
        } else {
            "-inf".to_string()
        }
    } else {
        let a = x.abs();
        if a == 0.0 || (1e-5..1e16).contains(&a) {
            format!("{x}")
        } else {
            format!("{x:e}")
        }
    }
}

/// Quotes a CSV field per RFC 4180 when it contains a comma, a double quote,
/// CR or LF (inner quotes are doubled); other fields are returned unchanged.
pub fn quote_field(field: &str) -> Cow<'_, str> {
    if field.contains([',', '"', '\r', '\n']) {
        Cow::Owned(format!("\"{}\"", field.replace('"', "\"\"")))
    } else {
        Cow::Borrowed(field)
    }
}

/// Writes a numeric CSV: `header` as the first line (omitted when `header` is
/// empty), then each row of `rows`, formatted with [`format_f64`].
///
/// Every row must have `header.len()` values when the header is non-empty;
/// a row of another length is an error (naming the file and the row).
pub fn write_csv(
    path: &Path,
    header: &[&str],
    rows: impl IntoIterator<Item = Vec<f64>>,
) -> Result<(), String> {
    write_rows(
        path,
        header,
        rows.into_iter().map(|r| {
            let len = r.len();
            (len, r.into_iter().map(format_f64).collect::<Vec<_>>())
        }),
    )
}

/// Writes a CSV of string fields (mixed tables): `header` as the first line
/// (omitted when empty), then each row, with every field quoted per RFC 4180
/// when needed (see [`quote_field`]).
///
/// Every row must have `header.len()` fields when the header is non-empty.
pub fn write_table_csv(
    path: &Path,
    header: &[&str],
    rows: impl IntoIterator<Item = Vec<String>>,
) -> Result<(), String> {
    write_rows(
        path,
        header,
        rows.into_iter().map(|r| {
            let len = r.len();
            (
                len,
                r.iter()
                    .map(|f| quote_field(f).into_owned())
                    .collect::<Vec<_>>(),
            )
        }),
    )
}

/// Shared writer: `rows` yields (original field count, already-encoded fields).
fn write_rows(
    path: &Path,
    header: &[&str],
    rows: impl Iterator<Item = (usize, Vec<String>)>,
) -> Result<(), String> {
    let shown = path.display();
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .map_err(|e| format!("{shown}: cannot create directory {}: {e}", parent.display()))?;
    }
    let file = File::create(path).map_err(|e| format!("{shown}: cannot create CSV file: {e}"))?;
    let mut out = BufWriter::new(file);
    let io = |e: std::io::Error| format!("{shown}: write error: {e}");
    if !header.is_empty() {
        let line: Vec<Cow<'_, str>> = header.iter().map(|h| quote_field(h)).collect();
        writeln!(out, "{}", line.join(",")).map_err(io)?;
    }
    for (i, (len, fields)) in rows.enumerate() {
        if !header.is_empty() && len != header.len() {
            return Err(format!(
                "{shown}: row {i} has {len} fields but the header has {} ({})",
                header.len(),
                header.join(",")
            ));
        }
        writeln!(out, "{}", fields.join(",")).map_err(io)?;
    }
    out.flush().map_err(io)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn temp_dir(name: &str) -> PathBuf {
        crate::testutil::temp_dir("csvout", name)
    }

    /// A minimal RFC 4180 parser for the tests (quoted fields, doubled quotes,
    /// newlines inside quotes).
    fn parse_csv(text: &str) -> Vec<Vec<String>> {
        let mut rows = Vec::new();
        let mut row = Vec::new();
        let mut field = String::new();
        let mut chars = text.chars().peekable();
        let mut in_quotes = false;
        while let Some(c) = chars.next() {
            if in_quotes {
                match c {
                    '"' if chars.peek() == Some(&'"') => {
                        chars.next();
                        field.push('"');
                    }
                    '"' => in_quotes = false,
                    _ => field.push(c),
                }
            } else {
                match c {
                    '"' => in_quotes = true,
                    ',' => row.push(std::mem::take(&mut field)),
                    '\n' => {
                        row.push(std::mem::take(&mut field));
                        rows.push(std::mem::take(&mut row));
                    }
                    _ => field.push(c),
                }
            }
        }
        assert!(!in_quotes, "unterminated quote");
        assert!(field.is_empty() && row.is_empty(), "missing final newline");
        rows
    }

    #[test]
    fn numbers_round_trip_bit_for_bit() {
        let dir = temp_dir("roundtrip");
        let path = dir.join("nested/deeper/values.csv");
        let specials = [
            0.0,
            -0.0,
            1.0,
            -1.5,
            0.1 + 0.2,
            std::f64::consts::PI,
            1e-5,
            9.999999999999999e-6,
            1e16,
            9_999_999_999_999_998.0,
            1e300,
            -1e-300,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            123456789.12345679,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        // Plus a deterministic pseudo-random spread over many magnitudes.
        let mut s = 0x9E37_79B9_7F4A_7C15u64;
        let mut values: Vec<f64> = specials.to_vec();
        while values.len() < 3 * 200 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let v = f64::from_bits(s);
            if !v.is_nan() {
                values.push(v);
            }
        }
        values.push(0.25);
        values.truncate(values.len() / 3 * 3);
        let rows: Vec<Vec<f64>> = values.chunks(3).map(|c| c.to_vec()).collect();
        write_csv(&path, &["t", "mass, kg", "say \"hi\""], rows.clone()).unwrap();

        let text = std::fs::read_to_string(&path).unwrap();
        let parsed = parse_csv(&text);
        assert_eq!(parsed[0], vec!["t", "mass, kg", "say \"hi\""]);
        assert!(text.starts_with("t,\"mass, kg\",\"say \"\"hi\"\"\"\n"));
        assert_eq!(parsed.len(), rows.len() + 1);
        for (want, got) in rows.iter().zip(&parsed[1..]) {
            assert_eq!(got.len(), 3);
            for (w, g) in want.iter().zip(got) {
                let back: f64 = g.parse().unwrap_or_else(|e| panic!("{g:?}: {e}"));
                if w.is_nan() {
                    assert!(back.is_nan());
                    assert_eq!(g, "nan");
                } else {
                    assert_eq!(back.to_bits(), w.to_bits(), "{w:?} written as {g:?}");
                }
            }
        }
        assert!(text.contains(",inf,") || text.contains("inf,-inf,nan"));
        assert!(text.contains("-inf"));
        // `{}` inside the plain band, `{:e}` outside it.
        assert_eq!(format_f64(0.1 + 0.2), "0.30000000000000004");
        assert_eq!(format_f64(-0.0), "-0");
        assert_eq!(format_f64(1e300), "1e300");
        assert_eq!(format_f64(1.5e-9), "1.5e-9");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn rfc4180_quoting() {
        assert_eq!(quote_field("plain"), "plain");
        assert_eq!(quote_field(""), "");
        assert_eq!(quote_field("a,b"), "\"a,b\"");
        assert_eq!(quote_field("say \"x\""), "\"say \"\"x\"\"\"");
        assert_eq!(quote_field("two\nlines"), "\"two\nlines\"");
        assert_eq!(quote_field("cr\r"), "\"cr\r\"");

        let dir = temp_dir("quoting");
        let path = dir.join("table.csv");
        let rows = vec![
            vec!["payload A".to_string(), "0.5".to_string(), "ok".to_string()],
            vec![
                "B, heavy".to_string(),
                "2".to_string(),
                "he said \"no\"".to_string(),
            ],
            vec!["multi\nline".to_string(), "".to_string(), "\"".to_string()],
        ];
        write_table_csv(&path, &["name", "mass [kg]", "note"], rows.clone()).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(
            text,
            "name,mass [kg],note\n\
             payload A,0.5,ok\n\
             \"B, heavy\",2,\"he said \"\"no\"\"\"\n\
             \"multi\nline\",,\"\"\"\"\n"
        );
        let parsed = parse_csv(&text);
        assert_eq!(parsed[0], vec!["name", "mass [kg]", "note"]);
        assert_eq!(&parsed[1..], &rows[..]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn errors_name_the_file() {
        let dir = temp_dir("errors");
        let path = dir.join("short_row.csv");
        let err = write_csv(&path, &["a", "b"], vec![vec![1.0, 2.0], vec![3.0]]).unwrap_err();
        assert!(err.contains(&path.display().to_string()), "{err}");
        assert!(err.contains("row 1"), "{err}");

        // A parent "directory" that is a file cannot be created.
        std::fs::write(dir.join("plainfile"), b"x").unwrap();
        let bad = dir.join("plainfile/sub/x.csv");
        let err = write_table_csv(&bad, &["a"], vec![vec!["1".to_string()]]).unwrap_err();
        assert!(err.contains(&bad.display().to_string()), "{err}");

        // No header: rows of any length, no header line.
        let free = dir.join("free.csv");
        write_csv(&free, &[], vec![vec![1.0], vec![2.0, 3.0]]).unwrap();
        assert_eq!(std::fs::read_to_string(&free).unwrap(), "1\n2,3\n");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
