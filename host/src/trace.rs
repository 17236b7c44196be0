//! A recorded experiment (`flexid estimate MODEL.toml --trace FILE.csv`):
//! reading θm and Γc from a CSV file, checking its sampling period against
//! the model's, and running the model's estimator over it.
//!
//! ## The file
//!
//! A CSV file whose first line (after blank lines and `#` comment lines) is a
//! header naming at least the columns `t` (s), `theta_m` (rad) and `gamma_c`
//! (N m), in any order; every other column is ignored and may hold anything
//! (`nan` included). Then one line per sample, with as many comma-separated
//! fields as the header. This is exactly what `flexid simulate --csv` writes
//! (`t,theta_m_ref,theta_m,theta_t,gamma_c,n_tilde,d_tilde,estimate,window_std`,
//! numbers such as `0.002`, `3.17e-6`, `nan`), and what a spreadsheet or
//! numpy/pandas write from a logged experiment:
//!
//! - lines end in LF or CRLF; a UTF-8 byte-order mark is skipped;
//! - fields may be quoted per RFC 4180 (`"theta_m"`, inner quotes doubled),
//!   within one line; spaces around a field are ignored;
//! - numbers are anything Rust's `f64` parser takes (`1`, `-0.5`, `.5`,
//!   `3.17e-6`, `1E3`); in `t`, `theta_m` and `gamma_c` they must be finite;
//! - blank lines and lines starting with `#` are skipped anywhere;
//! - `t` must increase strictly from one sample to the next;
//! - at least 2 samples.
//!
//! A rig's own log is read through a [`TraceFormat`]: other column names
//! (`--columns t=time,theta_m=enc,gamma_c=gauge`), `;` or tab separators
//! (detected from the header), and units (ms; degrees or encoder counts;
//! gauge volts with a gain). The `csv` crate splits the fields.
//!
//! Every refusal is an `Err` naming the file and, where it applies, the line
//! and the column (`trace.csv:7: column `theta_m` (field 3): `abc` is not a
//! number`); nothing here panics on any input.
//!
//! ## The period
//!
//! The estimator's filters are discretised at the model's period T, so a
//! trace sampled at another rate would be identified wrongly without any
//! visible sign. [`check_period`] refuses a trace whose mean sampling
//! interval differs from T by more than a relative tolerance
//! ([`DEFAULT_PERIOD_TOLERANCE`], 1 %) and reports the jitter (the largest
//! deviation of one interval from the mean, and their standard deviation)
//! without refusing it: a logger's timestamps jitter, the samples usually
//! do not.

use crate::engine::{Sample, estimator_for};
use estimator_codegen::Discretized;
use runtime::{Method, Status};
use std::path::Path;

/// The columns a trace must have.
pub const REQUIRED_COLUMNS: [&str; 3] = ["t", "theta_m", "gamma_c"];

/// The relative mismatch of the mean sampling period that [`check_period`]
/// accepts by default: 1 %.
pub const DEFAULT_PERIOD_TOLERANCE: f64 = 0.01;

/// A recorded experiment: one entry per sample, in SI units.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// t, s (strictly increasing).
    pub t: Vec<f64>,
    /// θm, rad.
    pub theta_m: Vec<f64>,
    /// Γc, N m.
    pub gamma_c: Vec<f64>,
}

impl Trace {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// No samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// The sampling intervals of a trace, s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodCheck {
    /// The mean interval (t_last − t_first)/(samples − 1), s.
    pub mean: f64,
    /// The largest |t_k − t_{k−1} − mean|, s.
    pub max_jitter: f64,
    /// The standard deviation of the intervals (N − 1), s.
    pub std: f64,
}

/// Reads and validates a trace file in the default format (see the module
/// documentation).
pub fn read_trace(path: &Path) -> Result<Trace, String> {
    read_trace_with(path, &TraceFormat::default())
}

/// How a recorded trace's file is laid out: which columns hold t, θm and
/// Γc, how its fields are separated, and the units of each (`flexid
/// estimate`/`calibrate` `--columns`, `--delimiter`, `--time-unit`,
/// `--theta-m-unit`, `--gamma-c-unit`). The default is what `flexid
/// simulate --csv` writes.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceFormat {
    /// The header names of the t, θm and Γc columns.
    pub columns: [String; 3],
    /// The field separator; `None`: the header's (`,`, `;` or tab, in
    /// that order of precedence).
    pub delimiter: Option<u8>,
    /// s per unit of the time column.
    pub time_scale: f64,
    /// rad per unit of the θm column.
    pub theta_m_scale: f64,
    /// N m per unit of the Γc column.
    pub gamma_c_scale: f64,
}

impl Default for TraceFormat {
    fn default() -> Self {
        Self {
            columns: REQUIRED_COLUMNS.map(String::from),
            delimiter: None,
            time_scale: 1.0,
            theta_m_scale: 1.0,
            gamma_c_scale: 1.0,
        }
    }
}

impl TraceFormat {
    /// Applies `--columns t=time,theta_m=enc,gamma_c=gauge` (any subset,
    /// any order; the names are the file's header names).
    pub fn with_columns(mut self, spec: &str) -> Result<Self, String> {
        let mut seen = [false; 3];
        for part in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let Some((key, name)) = part.split_once('=') else {
                return Err(format!(
                    "--columns `{part}`: expected KEY=COLUMN with KEY one of t, theta_m, gamma_c (e.g. t=time,theta_m=enc,gamma_c=gauge)"
                ));
            };
            let (key, name) = (key.trim(), name.trim());
            let Some(i) = REQUIRED_COLUMNS.iter().position(|k| *k == key) else {
                return Err(format!(
                    "--columns `{part}`: unknown key `{key}` (expected t, theta_m or gamma_c)"
                ));
            };
            if seen[i] {
                return Err(format!("--columns: `{key}` is mapped twice"));
            }
            if name.is_empty() {
                return Err(format!("--columns `{part}`: the column name is empty"));
            }
            seen[i] = true;
            self.columns[i] = name.to_string();
        }
        if self.columns[0] == self.columns[1]
            || self.columns[0] == self.columns[2]
            || self.columns[1] == self.columns[2]
        {
            return Err(format!(
                "--columns: t, theta_m and gamma_c must be three different columns, got {:?}",
                self.columns
            ));
        }
        Ok(self)
    }

    /// Applies `--delimiter`: `,`/`comma`, `;`/`semicolon`, `tab`/`\t`.
    pub fn with_delimiter(mut self, d: &str) -> Result<Self, String> {
        self.delimiter = Some(match d {
            "," | "comma" => b',',
            ";" | "semicolon" => b';',
            "tab" | "\t" | "\\t" => b'\t',
            "auto" => {
                self.delimiter = None;
                return Ok(self);
            }
            o => {
                return Err(format!(
                    "--delimiter `{o}`: expected comma, semicolon, tab (or `,`, `;`) or auto"
                ));
            }
        });
        Ok(self)
    }

    /// Applies `--time-unit`: `s`, `ms`, `us`, or a number (s per unit).
    pub fn with_time_unit(mut self, u: &str) -> Result<Self, String> {
        self.time_scale = match u {
            "s" => 1.0,
            "ms" => 1e-3,
            "us" | "µs" => 1e-6,
            o => scale("--time-unit", o, "s, ms, us or a number of s per unit")?,
        };
        Ok(self)
    }

    /// Applies `--theta-m-unit`: `rad`, `deg`, `counts:N` (an encoder of N
    /// counts per revolution: 2π/N rad per count), or a number (rad per unit).
    pub fn with_theta_m_unit(mut self, u: &str) -> Result<Self, String> {
        let what = "rad, deg, counts:N (N counts per revolution) or a number of rad per unit";
        self.theta_m_scale = match u {
            "rad" => 1.0,
            "deg" => std::f64::consts::PI / 180.0,
            o => match o.strip_prefix("counts:") {
                Some(n) => {
                    let n = scale(
                        "--theta-m-unit counts:N",
                        n,
                        "a positive count per revolution",
                    )?;
                    2.0 * std::f64::consts::PI / n
                }
                None => scale("--theta-m-unit", o, what)?,
            },
        };
        Ok(self)
    }

    /// Applies `--gamma-c-unit`: `Nm`, `Nmm`, `V:GAIN` (a gauge amplifier's
    /// volts with GAIN N m per volt), or a number (N m per unit).
    pub fn with_gamma_c_unit(mut self, u: &str) -> Result<Self, String> {
        let what = "Nm, Nmm, V:GAIN (GAIN N m per volt) or a number of N m per unit";
        self.gamma_c_scale = match u {
            "Nm" | "N*m" | "N.m" => 1.0,
            "Nmm" => 1e-3,
            o => match o.strip_prefix("V:") {
                Some(g) => scale("--gamma-c-unit V:GAIN", g, "the gain in N m per volt")?,
                None => scale("--gamma-c-unit", o, what)?,
            },
        };
        Ok(self)
    }
}

/// A finite, non-zero scale factor (negative allowed: a sensor mounted the
/// other way round).
fn scale(flag: &str, s: &str, what: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() && x != 0.0 => Ok(x),
        _ => Err(format!("{flag} `{s}`: expected {what}")),
    }
}

/// Parses trace text in the default format; `label` names the file in
/// messages.
pub fn parse_trace(text: &str, label: &str) -> Result<Trace, String> {
    parse_trace_with(text, label, &TraceFormat::default())
}

/// Reads a trace file laid out as `format`.
pub fn read_trace_with(path: &Path, format: &TraceFormat) -> Result<Trace, String> {
    let label = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| format!("{label}: cannot read the file: {e}"))?;
    let text = utf8(bytes, &label)?;
    parse_trace_with(&text, &label, format)
}

fn utf8(bytes: Vec<u8>, label: &str) -> Result<String, String> {
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        format!("{label}:{line}: not a CSV text file: invalid UTF-8 at byte {at}")
    })
}

/// One record of the file: its 1-based line and its fields (untrimmed).
type Record = (usize, Vec<String>);

/// Parses trace text laid out as `format` (the `csv` crate does the
/// splitting and RFC 4180 quoting; blank and `#` lines are blanked first so
/// that every record keeps its own line number).
pub fn parse_trace_with(text: &str, label: &str, format: &TraceFormat) -> Result<Trace, String> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let names = format.columns.clone().map(|c| c);
    let names_list = format!("{}, {} and {}", names[0], names[1], names[2]);
    if text.trim().is_empty() {
        return Err(format!(
            "{label}: empty file: expected a CSV header naming the columns {names_list}, then one line per sample"
        ));
    }
    if let Some(at) = text.find('\0') {
        let line = text[..at].matches('\n').count() + 1;
        return Err(format!(
            "{label}:{line}: not a CSV text file (it contains NUL bytes)"
        ));
    }
    // Blank and comment lines become empty lines (which csv skips), so
    // csv's line numbers are the file's.
    let cleaned: String = text
        .split('\n')
        .map(|l| {
            let body = l.strip_suffix('\r').unwrap_or(l);
            let t = body.trim();
            if t.is_empty() || t.starts_with('#') {
                ""
            } else {
                body
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let header_text = cleaned
        .split('\n')
        .find(|l| !l.is_empty())
        .unwrap_or_default()
        .to_string();
    let delimiter = format.delimiter.unwrap_or_else(|| {
        [b',', b';', b'\t']
            .into_iter()
            .find(|&c| header_text.as_bytes().contains(&c))
            .unwrap_or(b',')
    });
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .delimiter(delimiter)
        .from_reader(cleaned.as_bytes());
    // Line numbers from byte offsets (csv's own line count skips the
    // blanked lines).
    let starts: Vec<usize> = std::iter::once(0)
        .chain(cleaned.match_indices('\n').map(|(i, _)| i + 1))
        .collect();
    let lines: Vec<&str> = cleaned.split('\n').collect();
    // csv may place a record's start before the blank lines it skipped.
    let line_of = |byte: u64| {
        let mut l = starts.partition_point(|&s| s as u64 <= byte);
        while l < lines.len() && lines.get(l - 1).is_some_and(|x| x.is_empty()) {
            l += 1;
        }
        l
    };
    let mut records = reader.records().map(|r| -> Result<Record, String> {
        let r = r.map_err(|e| {
            let line = e.position().map_or(0, |p| line_of(p.byte()));
            format!("{label}:{line}: not a CSV text file: {e}")
        })?;
        let line = r.position().map_or(0, |p| line_of(p.byte()));
        // Spaces around a quoted field (` "t" `) are not RFC 4180, but
        // spreadsheets write them: such a field is unquoted here.
        let fields: Vec<String> = r
            .iter()
            .map(|f| {
                let t = f.trim();
                match t.strip_prefix('"').and_then(|x| x.strip_suffix('"')) {
                    Some(inner) if t.len() >= 2 && t != f => inner.replace("\"\"", "\""),
                    _ => f.to_string(),
                }
            })
            .collect();
        // A quoted field must end on its line.
        if let Some(i) = fields.iter().position(|f| f.contains('\n')) {
            return Err(format!(
                "{label}:{line}: field {}: unterminated quoted field (a quoted field must end on its line)",
                i + 1
            ));
        }
        Ok((line, fields))
    });

    // The header.
    let Some(first) = records.next() else {
        return Err(format!(
            "{label}: no header: the file holds only blank or comment lines; expected a CSV header naming the columns {names_list}"
        ));
    };
    let (header_line, header) = first.map_err(|e| {
        if let Some(rest) = e.split_once(": field ").map(|(_, r)| r) {
            let line = e.split(':').nth(1).unwrap_or("1");
            format!(
                "{label}:{line}: not a CSV header: `{}` (field {rest})",
                shorten(header_text.trim())
            )
        } else {
            e
        }
    })?;
    let columns = header_columns(&header, &header_text, label, header_line, &names, delimiter)?;

    // The samples.
    let scales = [
        format.time_scale,
        format.theta_m_scale,
        format.gamma_c_scale,
    ];
    let mut trace = Trace::default();
    let mut prev_line = header_line;
    for rec in records {
        let (line_no, fields) = rec?;
        if fields.len() != header.len() {
            return Err(format!(
                "{label}:{line_no}: {} field{} where the header (line {header_line}) has {}",
                fields.len(),
                if fields.len() == 1 { "" } else { "s" },
                header.len()
            ));
        }
        let mut values = [0.0; 3];
        for (k, v) in values.iter_mut().enumerate() {
            let idx = columns[k];
            let name = &names[k];
            let cell = fields[idx].trim();
            let at = || format!("{label}:{line_no}: column `{name}` (field {})", idx + 1);
            if cell.is_empty() {
                return Err(format!("{}: empty cell (a number is required)", at()));
            }
            let x: f64 = cell
                .parse()
                .map_err(|_| format!("{}: `{}` is not a number", at(), shorten(cell)))?;
            let x = x * scales[k];
            if !x.is_finite() {
                return Err(format!(
                    "{}: `{}` is not finite; {names_list} must be finite in every sample",
                    at(),
                    shorten(cell)
                ));
            }
            *v = x;
        }
        let [t, theta_m, gamma_c] = values;
        if let Some(&prev) = trace.t.last()
            && t <= prev
        {
            return Err(format!(
                "{label}:{line_no}: column `{}` (field {}): time does not increase: t = {t} s after t = {prev} s on line {prev_line}",
                names[0],
                columns[0] + 1
            ));
        }
        trace.t.push(t);
        trace.theta_m.push(theta_m);
        trace.gamma_c.push(gamma_c);
        prev_line = line_no;
    }
    match trace.len() {
        0 => Err(format!(
            "{label}: no samples after the header (line {header_line}); at least 2 are needed"
        )),
        1 => Err(format!(
            "{label}: only 1 sample (line {prev_line}); at least 2 are needed"
        )),
        _ => Ok(trace),
    }
}

/// The field index of each required column, or why the header is unusable.
fn header_columns(
    header: &[String],
    header_text: &str,
    label: &str,
    line: usize,
    wanted: &[String; 3],
    delimiter: u8,
) -> Result<[usize; 3], String> {
    let names: Vec<&str> = header.iter().map(|h| h.trim()).collect();
    let shown = shorten(header_text.trim());
    let list = format!("{}, {} and {}", wanted[0], wanted[1], wanted[2]);
    if names.iter().all(|n| n.parse::<f64>().is_ok()) {
        return Err(format!(
            "{label}:{line}: no header: the first line `{shown}` holds numbers; it must name the columns (at least {list})"
        ));
    }
    let delim = delimiter as char;
    if names.len() == 1 && !wanted.iter().any(|w| w == names[0]) {
        let sep = [',', ';', '\t', '|']
            .into_iter()
            .filter(|&c| c != delim)
            .find(|c| header_text.contains(*c))
            .map(|c| {
                format!(" (fields must be separated by {delim:?}, not {c:?}; see --delimiter)")
            })
            .unwrap_or_default();
        return Err(format!(
            "{label}:{line}: not a CSV header: `{shown}`{sep}; expected {delim:?}-separated column names including {list}"
        ));
    }
    let mut idx = [usize::MAX; 3];
    let mut missing = Vec::new();
    for (slot, want) in idx.iter_mut().zip(wanted) {
        let found: Vec<usize> = (0..names.len()).filter(|&i| names[i] == want).collect();
        match found.as_slice() {
            [i] => *slot = *i,
            [] => missing.push(want.as_str()),
            [a, b, ..] => {
                return Err(format!(
                    "{label}:{line}: column `{want}` appears more than once (fields {} and {})",
                    a + 1,
                    b + 1
                ));
            }
        }
    }
    if !missing.is_empty() {
        let list = missing
            .iter()
            .map(|m| format!("`{m}`"))
            .collect::<Vec<_>>()
            .join(", ");
        let hints: Vec<String> = missing
            .iter()
            .filter_map(|m| {
                names
                    .iter()
                    .find(|n| n.eq_ignore_ascii_case(m))
                    .map(|n| format!("`{n}` is not `{m}`: names are case-sensitive"))
            })
            .collect();
        let hint = if hints.is_empty() {
            " (map other names with --columns t=...,theta_m=...,gamma_c=...)".to_string()
        } else {
            format!(" ({})", hints.join("; "))
        };
        return Err(format!(
            "{label}:{line}: missing required column{} {list} in the header `{shown}`{hint}",
            if missing.len() == 1 { "" } else { "s" }
        ));
    }
    Ok(idx)
}

/// At most 60 characters of `s` for a message.
fn shorten(s: &str) -> String {
    const MAX: usize = 60;
    if s.chars().count() <= MAX {
        s.to_string()
    } else {
        let mut out: String = s.chars().take(MAX).collect();
        out.push('…');
        out
    }
}

/// `x` s rounded to the nanosecond, for messages.
fn seconds(x: f64) -> String {
    format!("{} s", (x * 1e9).round() / 1e9)
}

/// Checks the trace's sampling period against the model's period T.
///
/// Refuses (with both periods in the message) a mean interval that differs
/// from `model_period` by more than `tolerance` (relative, e.g.
/// [`DEFAULT_PERIOD_TOLERANCE`]); reports the jitter without refusing it.
/// The message does not name the file: the caller prefixes it.
pub fn check_period(
    trace: &Trace,
    model_period: f64,
    tolerance: f64,
) -> Result<PeriodCheck, String> {
    if !(model_period.is_finite() && model_period > 0.0) {
        return Err(format!(
            "the model's period must be a positive number, got {model_period}"
        ));
    }
    if !(tolerance.is_finite() && tolerance >= 0.0) {
        return Err(format!(
            "the period tolerance must be a non-negative number, got {tolerance}"
        ));
    }
    let n = trace.t.len();
    if n < 2 {
        return Err(format!(
            "{n} sample{}: at least 2 are needed to measure the sampling period",
            if n == 1 { "" } else { "s" }
        ));
    }
    let (first, last) = (trace.t[0], trace.t[n - 1]);
    let mean = (last - first) / (n - 1) as f64;
    if !(mean.is_finite() && mean > 0.0) {
        return Err(format!(
            "the trace's time runs from {first} s to {last} s: no usable sampling period"
        ));
    }
    let mut max_jitter = 0.0f64;
    let mut ss = 0.0;
    for w in trace.t.windows(2) {
        let dev = (w[1] - w[0]) - mean;
        max_jitter = max_jitter.max(dev.abs());
        ss += dev * dev;
    }
    let std = if n > 2 {
        (ss / (n - 2) as f64).sqrt()
    } else {
        0.0
    };
    let rel = (mean - model_period) / model_period;
    if rel.abs() > tolerance {
        return Err(format!(
            "the trace's mean sampling period is {} ({:.6} Hz) but the model's period is {} ({:.6} Hz): {:+.3} %, beyond the tolerance of {} %; resample the trace to the model's period or use a model with [sampling].period = {}",
            seconds(mean),
            1.0 / mean,
            seconds(model_period),
            1.0 / model_period,
            100.0 * rel,
            100.0 * tolerance,
            seconds(mean).trim_end_matches(" s"),
        ));
    }
    Ok(PeriodCheck {
        mean,
        max_jitter,
        std,
    })
}

/// One sample of [`run_trace`].
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct TraceRow {
    /// t, s (from the trace).
    pub t: f64,
    /// `Step::n`: Ñ (ratio, lsq, iv) or the bank's cost J (oe); see
    /// `runtime::Step::statistics`. CSV column `n_tilde` or `cost`.
    pub n: f64,
    /// `Step::d`: D̃ (ratio, lsq, iv) or the information Σŝ² (oe). CSV
    /// column `d_tilde` or `information`.
    pub d: f64,
    /// What the estimator reports after this sample, kg ([`runtime::Step::estimate`]).
    pub estimate: f64,
    /// Window std, kg.
    pub std: f64,
    /// ζ identified with the payload ([`runtime::Step::damping`]; NaN where
    /// the model gives it).
    pub damping: f64,
    /// [`runtime::Step::damping_information`].
    pub damping_information: f64,
    /// The gauges' offset identified with the payload, N m
    /// ([`runtime::Step::gauge_offset`]; NaN where it is not estimated).
    pub gauge_offset: f64,
}

/// What the estimator made of a trace (as [`crate::scenario::Outcome`]).
#[derive(Clone, Debug)]
pub struct TraceOutcome {
    /// The converged estimate, or the last reported estimate, kg.
    pub estimate_kg: f64,
    /// Whether the stopping rule fired.
    pub converged: bool,
    /// The 0-based sample at which it fired.
    pub sample: Option<usize>,
    /// When it fired, s, on the trace's own clock (`t` of that sample).
    pub time_s: Option<f64>,
    /// "generated" or "interpreted".
    pub engine: &'static str,
    /// One row per sample of the trace.
    pub rows: Vec<TraceRow>,
}

/// Runs the estimator of `d` ([`estimator_for`] in type `T`, with the
/// optional method override) over every sample of `trace`, in order.
///
/// The period is not checked here: call [`check_period`] first.
pub fn run_trace<T: Sample>(
    d: &Discretized,
    trace: &Trace,
    method: Option<Method>,
) -> TraceOutcome {
    let mut est = estimator_for::<T>(d, method);
    let engine = est.filters().engine();
    let mut rows = Vec::with_capacity(trace.len());
    let mut last = f64::NAN;
    for ((&t, &theta_m), &gamma_c) in trace.t.iter().zip(&trace.theta_m).zip(&trace.gamma_c) {
        let step = est.update(T::from_f64(theta_m), T::from_f64(gamma_c));
        last = step.estimate.to_f64();
        rows.push(TraceRow {
            t,
            n: step.n.to_f64(),
            d: step.d.to_f64(),
            estimate: last,
            std: step.std.to_f64(),
            damping: step.damping.to_f64(),
            damping_information: step.damping_information.to_f64(),
            gauge_offset: step.gauge_offset.to_f64(),
        });
    }
    let (estimate_kg, converged, sample, time_s) = match est.status() {
        Status::Converged { sample, estimate } => {
            let k = sample as usize;
            (estimate.to_f64(), true, Some(k), trace.t.get(k).copied())
        }
        Status::Running => (last, false, None, None),
    };
    TraceOutcome {
        estimate_kg,
        converged,
        sample,
        time_s,
        engine,
        rows,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Loop, Scenario, run};
    use model_derive::model::Model;
    use simulator::{Measurement, PlantConfig, PlantKind, Reference};

    const L: &str = "rec.csv";

    fn err(text: &str) -> String {
        let e = parse_trace(text, L).unwrap_err();
        assert!(e.starts_with(L), "{e}");
        e
    }

    fn has(e: &str, parts: &[&str]) {
        for p in parts {
            assert!(e.contains(p), "`{p}` not in: {e}");
        }
    }

    fn lab_arm() -> Model {
        crate::models::load("lab_arm").unwrap()
    }

    /// The header and number format of `flexid simulate --csv`.
    const SIMULATE_HEAD: &str = "t,theta_m_ref,theta_m,theta_t,gamma_c,n_tilde,d_tilde,estimate,window_std\n\
        0,0,0,0,0,0,0,-2,0\n\
        0.002,0.002,3.17e-6,2.1e-8,0.0003912,nan,nan,-2,0\n\
        0.004,0.004,2.4930131e-5,4.2e-7,0.0007001,-1.5e-9,inf,-2,nan\n";

    #[test]
    fn accepts_the_simulate_format() {
        let t = parse_trace(SIMULATE_HEAD, L).unwrap();
        assert_eq!(t.t, vec![0.0, 0.002, 0.004]);
        assert_eq!(t.theta_m, vec![0.0, 3.17e-6, 2.4930131e-5]);
        assert_eq!(t.gamma_c, vec![0.0, 0.0003912, 0.0007001]);
        // CRLF, a BOM, quoted names, other column orders, spaces, comments.
        let t2 = parse_trace(
            "\u{feff}# logged 2026-01-01\r\n\"gamma_c\", \"t\" ,x,theta_m\r\n\r\n1e-3, 0 ,a b,2\r\n# gap\r\n-2E-3,0.001,\"q,\"\"r\",3.5\r\n",
            L,
        )
        .unwrap();
        assert_eq!(t2.t, vec![0.0, 0.001]);
        assert_eq!(t2.theta_m, vec![2.0, 3.5]);
        assert_eq!(t2.gamma_c, vec![1e-3, -2e-3]);
    }

    /// A real `flexid simulate` run written by the same writer and header
    /// (`Outcome::write_csv`), read back: the trace's estimator gives the
    /// simulation's estimate bit for bit (the CSV round-trips every f64).
    #[test]
    fn a_simulated_run_read_back_gives_the_same_estimate() {
        let m = lab_arm();
        let d = estimator_codegen::discretize_default(&m).unwrap();
        let sc = Scenario {
            plant: PlantConfig::new(
                m.plant_beam(),
                0.06082,
                // The arm the file describes (its beam has mass).
                PlantKind::Distributed(5),
            ),
            reference: Reference::Ramp { rate: 1.0 },
            duration: 2.0,
            measurement: Measurement {
                noise_variance: 1e-6,
                seed: 3,
                encoder_step: Some(7e-5),
            },
            outer: Loop::Open,
            stop_at_convergence: false,
            fault: None,
        };
        let o = run::<f64>(&d, &sc, None, true).unwrap();
        assert!(o.converged);
        let dir = std::env::temp_dir().join(format!("flexid-trace-{}", std::process::id()));
        let path = dir.join("run.csv");
        o.write_csv(&path, true).unwrap();
        let tr = read_trace(&path).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(tr.len(), o.rows.len());
        let p = check_period(&tr, m.period, DEFAULT_PERIOD_TOLERANCE).unwrap();
        assert!(
            (p.mean - m.period).abs() < 1e-12 && p.max_jitter < 1e-12,
            "{p:?}"
        );
        let r = run_trace::<f64>(&d, &tr, None);
        assert_eq!(r.engine, o.engine);
        assert!(r.converged);
        assert_eq!(r.estimate_kg.to_bits(), o.estimate_kg.to_bits());
        assert_eq!(r.time_s, o.time_s);
        for (a, b) in r.rows.iter().zip(&o.rows) {
            assert_eq!(a.estimate.to_bits(), b.estimate.to_bits());
            assert_eq!(a.std.to_bits(), b.std.to_bits());
            assert_eq!(a.t, b.t);
        }
        // f32 runs the same samples.
        let r32 = run_trace::<f32>(&d, &tr, None);
        assert!(r32.converged);
        assert!((r32.estimate_kg - 0.06082).abs() < 0.01 * 0.06082);
        // A method override reaches the estimator.
        let rr = run_trace::<f64>(&d, &tr, Some(Method::Ratio));
        assert_ne!(rr.rows[300].estimate, r.rows[300].estimate);
    }

    #[test]
    fn empty_file() {
        for text in ["", "\n\n", "  \r\n\t\n"] {
            has(
                &err(text),
                &["rec.csv: empty file", "t, theta_m and gamma_c"],
            );
        }
        has(&err("# only a comment\n"), &["rec.csv: no header"]);
        let missing = Path::new("/nonexistent/flexid/trace.csv");
        let e = read_trace(missing).unwrap_err();
        has(&e, &["/nonexistent/flexid/trace.csv: cannot read the file"]);
    }

    #[test]
    fn not_csv_or_no_header() {
        has(
            &err("0,0.1,0.2\n0.002,0.1,0.3\n"),
            &["rec.csv:1: no header", "`0,0.1,0.2`", "holds numbers"],
        );
        // With the delimiter given as a comma, a semicolon file is named.
        let comma = TraceFormat::default().with_delimiter(",").unwrap();
        has(
            &parse_trace_with("t;theta_m;gamma_c\n0;1;2\n", L, &comma).unwrap_err(),
            &[
                "rec.csv:1: not a CSV header",
                "`t;theta_m;gamma_c`",
                "not ';'",
            ],
        );
        has(
            &err("{\"t\": [0, 1], \"theta_m\": [0, 1]}\n"),
            &["rec.csv:1: missing required columns"],
        );
        has(
            &err("\n\nhello world\n"),
            &["rec.csv:3: not a CSV header", "`hello world`"],
        );
        has(
            &err("t,theta_m,gamma_c\n0,1\0,2\n"),
            &["rec.csv:2: not a CSV text file", "NUL"],
        );
        has(
            &err("\"t,theta_m,gamma_c\n"),
            &[
                "rec.csv:1: not a CSV header",
                "field 1: unterminated quoted field",
            ],
        );
        // Invalid UTF-8 through the file reader.
        let dir = std::env::temp_dir().join(format!("flexid-trace-bin-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("bin.csv");
        std::fs::write(&p, b"t,theta_m,gamma_c\n0,1,2\n\xff\xfe\x00\x01").unwrap();
        let e = read_trace(&p).unwrap_err();
        let _ = std::fs::remove_dir_all(&dir);
        has(
            &e,
            &[
                &format!("{}:3: not a CSV text file", p.display()),
                "invalid UTF-8",
            ],
        );
    }

    #[test]
    fn missing_required_column() {
        has(
            &err("t,theta_m_ref,theta_m,estimate\n0,0,0,0\n"),
            &[
                "rec.csv:1: missing required column `gamma_c`",
                "t,theta_m_ref,theta_m,estimate",
            ],
        );
        let e = err("time,theta_m\n0,1\n");
        has(&e, &["missing required columns `t`, `gamma_c`"]);
        has(
            &err("t,Theta_M,gamma_c\n0,1,2\n0.1,1,2\n"),
            &[
                "missing required column `theta_m`",
                "`Theta_M` is not `theta_m`",
            ],
        );
        has(
            &err("t,theta_m,gamma_c,t\n0,1,2,3\n"),
            &["rec.csv:1: column `t` appears more than once (fields 1 and 4)"],
        );
    }

    #[test]
    fn non_numeric_cell() {
        has(
            &err("t,theta_m,gamma_c\n0,0,0\n0.002,abc,0\n"),
            &["rec.csv:3: column `theta_m` (field 2): `abc` is not a number"],
        );
        has(
            &err("gamma_c,x,t,theta_m\n0,0,0,0\n1.2.3,0,0.002,0\n"),
            &["rec.csv:3: column `gamma_c` (field 1): `1.2.3` is not a number"],
        );
        has(
            &err("t,theta_m,gamma_c\n0,,0\n"),
            &["rec.csv:2: column `theta_m` (field 2): empty cell"],
        );
        // Other columns may hold anything.
        parse_trace("t,theta_m,gamma_c,note\n0,0,0,abc\n1,0,0,\n", L).unwrap();
    }

    #[test]
    fn non_finite_required_value() {
        for (cell, col, field) in [
            ("nan", "theta_m", 2),
            ("inf", "gamma_c", 3),
            ("-inf", "gamma_c", 3),
            ("NaN", "t", 1),
            ("1e999", "theta_m", 2),
        ] {
            let mut row = ["0.002", "0", "0"];
            row[field - 1] = cell;
            let text = format!("t,theta_m,gamma_c\n0,0,0\n{}\n", row.join(","));
            has(
                &err(&text),
                &[&format!(
                    "rec.csv:3: column `{col}` (field {field}): `{cell}` is not finite"
                )],
            );
        }
    }

    /// A rig's own file: other column names, `;` or tab, ms, degrees,
    /// encoder counts, gauge volts — read into the same SI trace.
    #[test]
    fn rig_formats_map_to_the_same_trace() {
        let si = parse_trace(
            "t,theta_m,gamma_c\n0,0,0\n0.002,0.01,0.003\n0.004,0.02,-0.001\n",
            L,
        )
        .unwrap();
        let rig = TraceFormat::default()
            .with_columns("t=time,theta_m=enc,gamma_c=gauge")
            .unwrap()
            .with_time_unit("ms")
            .unwrap()
            .with_gamma_c_unit("V:0.5")
            .unwrap();
        let deg = rig.clone().with_theta_m_unit("deg").unwrap();
        let d = |r: f64| r * 180.0 / std::f64::consts::PI;
        let semi = format!(
            "time;enc;gauge;note\n0;{};0;a\n2;{};0.006;\"b;c\"\n4;{};-0.002;d\n",
            d(0.0),
            d(0.01),
            d(0.02)
        );
        let a = parse_trace_with(&semi, L, &deg).unwrap();
        let tab = semi.replace(';', "\t").replace("\"b\tc\"", "bc");
        let b = parse_trace_with(&tab, L, &deg).unwrap();
        for tr in [&a, &b] {
            for k in 0..3 {
                assert!((tr.t[k] - si.t[k]).abs() < 1e-15);
                assert!((tr.theta_m[k] - si.theta_m[k]).abs() < 1e-15);
                assert!((tr.gamma_c[k] - si.gamma_c[k]).abs() < 1e-15);
            }
        }
        // Encoder counts: 4096 per revolution.
        let counts = rig.with_theta_m_unit("counts:4096").unwrap();
        let c = parse_trace_with("time,enc,gauge\n0,0,0\n2,1024,0\n", L, &counts).unwrap();
        assert!((c.theta_m[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        // A mapped name that is not in the file is named, with the hint.
        has(
            &parse_trace_with("t,theta_m,gamma_c\n0,0,0\n1,0,0\n", L, &counts).unwrap_err(),
            &["rec.csv:1: missing required columns `time`, `enc`, `gauge`"],
        );
        // Errors name the file's column and field, line by line.
        has(
            &parse_trace_with("time;enc;gauge\n0;0;0\n2;x;0\n", L, &counts).unwrap_err(),
            &["rec.csv:3: column `enc` (field 2): `x` is not a number"],
        );
        // Bad flags.
        for (r, want) in [
            (
                TraceFormat::default().with_columns("t=time,speed=v"),
                "unknown key `speed`",
            ),
            (
                TraceFormat::default().with_columns("t=a,theta_m=a"),
                "three different columns",
            ),
            (
                TraceFormat::default().with_columns("t"),
                "expected KEY=COLUMN",
            ),
            (
                TraceFormat::default().with_delimiter("|"),
                "--delimiter `|`",
            ),
            (
                TraceFormat::default().with_theta_m_unit("counts:0"),
                "counts:N",
            ),
            (
                TraceFormat::default().with_theta_m_unit("grad"),
                "--theta-m-unit `grad`",
            ),
            (TraceFormat::default().with_gamma_c_unit("V:abc"), "V:GAIN"),
            (
                TraceFormat::default().with_time_unit("min"),
                "--time-unit `min`",
            ),
        ] {
            has(&r.unwrap_err(), &[want]);
        }
    }

    #[test]
    fn time_must_increase() {
        has(
            &err("t,theta_m,gamma_c\n0,0,0\n0.002,0,0\n0.001,0,0\n"),
            &[
                "rec.csv:4: column `t` (field 1): time does not increase",
                "t = 0.001 s after t = 0.002 s on line 3",
            ],
        );
        has(
            &err("theta_m,gamma_c,t\n0,0,0\n\n0,0,0\n"),
            &[
                "rec.csv:4: column `t` (field 3)",
                "t = 0 s after t = 0 s on line 2",
            ],
        );
    }

    #[test]
    fn ragged_rows() {
        has(
            &err("t,theta_m,gamma_c,x\n0,0,0,1\n0.002,0,0\n"),
            &["rec.csv:3: 3 fields where the header (line 1) has 4"],
        );
        has(
            &err("t,theta_m,gamma_c\n0,0,0\n0.002,0,0,5,6\n"),
            &["rec.csv:3: 5 fields where the header (line 1) has 3"],
        );
        has(
            &err("t,theta_m,gamma_c\n0,0,0\n0.002,\"0,0\n"),
            &["rec.csv:3: field 2: unterminated quoted field"],
        );
    }

    #[test]
    fn fewer_than_two_samples() {
        has(
            &err("t,theta_m,gamma_c\n"),
            &[
                "rec.csv: no samples after the header (line 1)",
                "at least 2",
            ],
        );
        has(
            &err("t,theta_m,gamma_c\n0,0,0\n\n"),
            &["rec.csv: only 1 sample (line 2)", "at least 2"],
        );
    }

    fn trace_at(dts: &[f64]) -> Trace {
        let mut t = vec![0.0];
        for dt in dts {
            t.push(t.last().unwrap() + dt);
        }
        Trace {
            theta_m: vec![0.0; t.len()],
            gamma_c: vec![0.0; t.len()],
            t,
        }
    }

    #[test]
    fn period_mismatch_is_refused_jitter_is_reported() {
        let t = trace_at(&[0.001; 100]);
        let e = check_period(&t, 0.002, DEFAULT_PERIOD_TOLERANCE).unwrap_err();
        has(
            &e,
            &["0.001 s", "1000", "0.002 s", "500", "-50.000 %", "1 %"],
        );
        // 0.5 % off: accepted at 1 %, refused at 0.1 %.
        let t = trace_at(&[0.00201; 100]);
        let p = check_period(&t, 0.002, DEFAULT_PERIOD_TOLERANCE).unwrap();
        assert!((p.mean - 0.00201).abs() < 1e-15);
        has(
            &check_period(&t, 0.002, 0.001).unwrap_err(),
            &["0.00201 s", "0.002 s", "+0.500 %"],
        );
        // Jitter: reported, not refused.
        let mut dts = vec![0.002; 99];
        dts[10] = 0.0025;
        dts[11] = 0.0015;
        let p = check_period(&trace_at(&dts), 0.002, DEFAULT_PERIOD_TOLERANCE).unwrap();
        assert!((p.mean - 0.002).abs() < 1e-15, "{p:?}");
        assert!((p.max_jitter - 0.0005).abs() < 1e-12, "{p:?}");
        assert!(p.std > 0.0 && p.std < 0.0005, "{p:?}");
        // Bad arguments and too short traces are errors, not panics.
        assert!(check_period(&trace_at(&[]), 0.002, 0.01).is_err());
        assert!(check_period(&trace_at(&[0.002]), f64::NAN, 0.01).is_err());
        assert!(check_period(&trace_at(&[0.002]), 0.002, -1.0).is_err());
        assert_eq!(
            check_period(&trace_at(&[0.002]), 0.002, 0.01).unwrap().std,
            0.0
        );
    }

    #[test]
    fn arbitrary_text_never_panics() {
        // A deterministic sweep of short strings over the characters that matter.
        let alphabet = [
            't', ',', '"', '\n', '\r', '0', '.', 'e', '-', 'n', ' ', '#', 'é', '\0',
        ];
        let mut x: u64 = 0x243F_6A88_85A3_08D3;
        for _ in 0..20_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let len = (x % 24) as usize;
            let s: String = (0..len)
                .map(|i| alphabet[((x >> (i % 60)) as usize + i) % alphabet.len()])
                .collect();
            let head = format!("t,theta_m,gamma_c\n{s}");
            for text in [s.as_str(), head.as_str()] {
                if let Err(e) = parse_trace(text, L) {
                    assert!(e.starts_with(L), "{e}");
                }
            }
        }
    }
}
