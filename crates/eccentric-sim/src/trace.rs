//! The result of a simulation: named, unit-carrying columns sampled at the same instants
//! (python-control calls it a `TimeResponse`).

use std::borrow::Cow;
use std::io::Write;
use std::sync::atomic::{AtomicU64, Ordering};

/// Name, unit and description of a trace column.
///
/// The name is usually a constant; it is owned when it is made at run time (the member
/// `name_index` of a compensator's indexed family of signals).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ColumnSpec {
    /// Column name, as written in the CSV header.
    pub name: Cow<'static, str>,
    /// Unit, for axis labels (`"rad/s"`, `"N m"`, `"-"` for dimensionless).
    pub unit: &'static str,
    /// A short human description, for legends.
    pub label: &'static str,
}

impl ColumnSpec {
    /// A column description.
    pub const fn new(name: &'static str, unit: &'static str, label: &'static str) -> Self {
        Self {
            name: Cow::Borrowed(name),
            unit,
            label,
        }
    }
}

/// The most rows [`TimeResponse::new`] reserves up front (2¹⁶: 512 KiB a column).
pub const MAX_RESERVED_ROWS: usize = 1 << 16;

/// Columns of equal length.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TimeResponse {
    specs: Vec<ColumnSpec>,
    data: Vec<Vec<f64>>,
}

impl TimeResponse {
    /// An empty response with these columns, with room for `capacity` rows, but at most
    /// [`MAX_RESERVED_ROWS`] reserved up front: the columns grow as rows are produced, so
    /// a run that stops early (or a long one under a memory limit) never holds memory for
    /// rows it did not record.
    pub fn new(specs: Vec<ColumnSpec>, capacity: usize) -> Self {
        let reserve = capacity.min(MAX_RESERVED_ROWS);
        let data = specs.iter().map(|_| Vec::with_capacity(reserve)).collect();
        Self { specs, data }
    }

    /// Capacity reserved per column (rows), for tests of the reservation.
    pub fn reserved_rows(&self) -> usize {
        self.data.first().map_or(0, Vec::capacity)
    }

    /// Whether row `r` has a non-finite value in any column.
    pub fn row_is_finite(&self, r: usize) -> bool {
        self.data.iter().all(|c| c[r].is_finite())
    }

    /// This response without its rows that hold a non-finite value (borrowed when there is
    /// none), and how many were left out.
    pub fn finite_rows(&self) -> (Cow<'_, TimeResponse>, usize) {
        // The common case, every value finite, is decided column by column (contiguous,
        // vectorised) rather than row by row across the columns.
        if self.data.iter().all(|c| all_finite(c)) {
            return (Cow::Borrowed(self), 0);
        }
        // Here at least one value, so at least one row, is not finite.
        let keep: Vec<usize> = (0..self.len()).filter(|&r| self.row_is_finite(r)).collect();
        let bad = self.len() - keep.len();
        let data = self
            .data
            .iter()
            .map(|c| keep.iter().map(|&r| c[r]).collect())
            .collect();
        let specs = self.specs.clone();
        (Cow::Owned(TimeResponse { specs, data }), bad)
    }

    /// Appends one row; `row` must have one value per column.
    pub fn push(&mut self, row: &[f64]) {
        debug_assert_eq!(row.len(), self.specs.len());
        for (col, &v) in self.data.iter_mut().zip(row) {
            col.push(v);
        }
    }

    /// The column descriptions.
    pub fn specs(&self) -> &[ColumnSpec] {
        &self.specs
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.data.first().map_or(0, Vec::len)
    }

    /// Whether there is no row.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The column called `name`.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.index(name).map(|i| self.data[i].as_slice())
    }

    /// The description of the column called `name`.
    pub fn spec(&self, name: &str) -> Option<&ColumnSpec> {
        self.index(name).map(|i| &self.specs[i])
    }

    fn index(&self, name: &str) -> Option<usize> {
        self.specs.iter().position(|s| s.name == name)
    }

    /// The time column `t`.
    ///
    /// # Panics
    /// If the response has no `t` column (every response the simulator builds has one).
    pub fn t(&self) -> &[f64] {
        self.column("t")
            .expect("every time response has a `t` column")
    }

    /// Writes the response as CSV: a header row, then one row per sample. Numbers are
    /// printed in the shortest form that reads back to the same `f64`, so the file is a
    /// bit-exact record of the run.
    pub fn write_csv(&self, mut out: impl Write) -> std::io::Result<()> {
        let mut w = csv::Writer::from_writer(&mut out);
        w.write_record(self.specs.iter().map(|s| s.name.as_bytes()))
            .map_err(std::io::Error::other)?;
        w.flush()?;
        drop(w);
        // The rows hold numbers only, which CSV never quotes: they are written as the
        // `csv` writer would write them, a row at a time, without its per-field scan.
        // Each number is its shortest representation that reads back to the same bits,
        // by `zmij` (Schubfach): the text `ryu` wrote, but for a `+` in a positive
        // exponent (`1e+16`, as Python's `repr`), in half `ryu`'s time on this machine
        // (31.6 against 64.0 ns a number), which was most of the writing of a trace.
        // The text goes out in blocks of about 256 KiB, not a row at a time through the
        // writer's buffer: the kernel's cost of a write is mostly per call and per page
        // cache folio, which a larger write makes larger (64 KiB blocks spent 5.6 % of
        // the AEC run's CPU in `write`, 256 KiB ones 4.4 %, 1 MiB ones 3.7 % but no less
        // CPU in all: the larger buffer's page faults ate the gain).
        const BLOCK: usize = 1 << 18;
        let mut buf = zmij::Buffer::new();
        let mut block = Vec::with_capacity(BLOCK + 32 * self.data.len());
        for r in 0..self.len() {
            for (k, c) in self.data.iter().enumerate() {
                if k > 0 {
                    block.push(b',');
                }
                block.extend_from_slice(buf.format(c[r]).as_bytes());
            }
            block.push(b'\n');
            if block.len() >= BLOCK {
                out.write_all(&block)?;
                block.clear();
            }
        }
        out.write_all(&block)?;
        out.flush()
    }
}

/// Whether every value is finite. A value is not when its exponent bits are all ones
/// (an infinity or a NaN); the flags are or-ed over blocks without an early exit inside
/// a block, which the compiler vectorises (an `all` of `is_finite` stops at each value).
fn all_finite(values: &[f64]) -> bool {
    const EXPONENT: u64 = 0x7ff0_0000_0000_0000;
    values.chunks(256).all(|block| {
        !block
            .iter()
            .fold(false, |bad, v| bad | (v.to_bits() & EXPONENT == EXPONENT))
    })
}

/// Where the simulator puts the rows of a run: a [`TimeResponse`] keeps them all; the
/// streaming metrics ([`crate::metrics::streaming::Streamed`]) keep only their running
/// sums, so that a run that asks for no trace holds memory constant in its duration.
pub trait Record {
    /// Called once, before the first row, with the run's columns and the number of rows
    /// the run expects (a hint: a run may stop early, an angle-triggered one may record
    /// more).
    fn begin(&mut self, specs: Vec<ColumnSpec>, rows: usize);
    /// One row, one value per column of [`Record::begin`].
    fn push(&mut self, row: &[f64]);
    /// Whether the record keeps every row (its memory grows with the run), as a trace
    /// does and running sums do not.
    fn keeps_rows(&self) -> bool {
        true
    }
    /// Whether the record has reached its budget: the run stops there
    /// ([`crate::simulate::StopReason::TraceBudget`]).
    fn full(&self) -> bool {
        false
    }
}

/// A record with a budget of rows, for runs whose number of rows is not known before
/// they run (an angle-triggered compensator samples at a rate set by the speed): once
/// `limit` rows are kept, [`Record::full`] tells the simulator to stop, with its reason,
/// instead of growing until the memory runs out. A record that keeps no rows is never
/// full.
#[derive(Debug, Clone, PartialEq)]
pub struct Budgeted<R> {
    inner: R,
    limit: usize,
    rows: usize,
}

impl<R: Record> Budgeted<R> {
    /// `inner`, stopped after `limit` rows.
    pub fn new(inner: R, limit: usize) -> Self {
        Self {
            inner,
            limit,
            rows: 0,
        }
    }

    /// The record itself.
    pub fn into_inner(self) -> R {
        self.inner
    }
}

impl<R: Record> Record for Budgeted<R> {
    fn begin(&mut self, specs: Vec<ColumnSpec>, rows: usize) {
        self.rows = 0;
        self.inner.begin(specs, rows.min(self.limit));
    }
    fn push(&mut self, row: &[f64]) {
        self.rows += 1;
        self.inner.push(row);
    }
    fn keeps_rows(&self) -> bool {
        self.inner.keeps_rows()
    }
    fn full(&self) -> bool {
        self.rows >= self.limit && self.inner.keeps_rows()
    }
}

/// A record that reports how far its run has come: the simulated time of its rows (the
/// first column), added to a counter shared by every run of a scenario (in microseconds),
/// so that a command can draw one progress bar over runs in parallel. The counter is
/// advanced every [`Progress::EVERY`] rows, not at each (an atomic addition a row would
/// be a few per cent of a fast run), and by the remainder in [`Progress::into_inner`].
#[derive(Debug)]
pub struct Progress<'a, R> {
    inner: R,
    clock: &'a AtomicU64,
    /// The time of the last row reported (s).
    reported: f64,
    last: f64,
    rows: u32,
}

impl<'a, R: Record> Progress<'a, R> {
    /// Rows between two reports.
    pub const EVERY: u32 = 256;

    /// `inner`, reporting into `clock`.
    pub fn new(inner: R, clock: &'a AtomicU64) -> Self {
        Self {
            inner,
            clock,
            reported: 0.0,
            last: 0.0,
            rows: 0,
        }
    }

    /// The record itself (the time not yet reported is reported now).
    pub fn into_inner(mut self) -> R {
        self.flush();
        self.inner
    }

    fn flush(&mut self) {
        let step = ((self.last - self.reported) * 1e6).max(0.0);
        if step >= 1.0 {
            self.clock.fetch_add(step as u64, Ordering::Relaxed);
            self.reported = self.last;
        }
    }
}

impl Record for TimeResponse {
    fn begin(&mut self, specs: Vec<ColumnSpec>, rows: usize) {
        *self = TimeResponse::new(specs, rows);
    }
    fn push(&mut self, row: &[f64]) {
        TimeResponse::push(self, row);
    }
}

/// Both records see every row: the trace and its streaming metrics from one run.
impl<A: Record, B: Record> Record for (A, B) {
    fn begin(&mut self, specs: Vec<ColumnSpec>, rows: usize) {
        self.0.begin(specs.clone(), rows);
        self.1.begin(specs, rows);
    }
    fn push(&mut self, row: &[f64]) {
        self.0.push(row);
        self.1.push(row);
    }
    fn keeps_rows(&self) -> bool {
        self.0.keeps_rows() || self.1.keeps_rows()
    }
    fn full(&self) -> bool {
        self.0.full() || self.1.full()
    }
}

impl<R: Record> Record for Progress<'_, R> {
    fn begin(&mut self, specs: Vec<ColumnSpec>, rows: usize) {
        self.inner.begin(specs, rows);
    }
    fn push(&mut self, row: &[f64]) {
        self.inner.push(row);
        if let Some(&t) = row.first().filter(|t| t.is_finite()) {
            self.last = t;
        }
        self.rows += 1;
        if self.rows >= Self::EVERY {
            self.rows = 0;
            self.flush();
        }
    }
    fn keeps_rows(&self) -> bool {
        self.inner.keeps_rows()
    }
    fn full(&self) -> bool {
        self.inner.full()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The progress a record reports adds up to its run's simulated time (to a microsecond
    /// a report), whether or not the rows end on a report, and the rows reach the trace.
    #[test]
    fn progress_reports_the_simulated_time_of_its_rows() {
        for rows in [10usize, 256, 1000, 10_001] {
            let clock = AtomicU64::new(0);
            let mut p = Progress::new(TimeResponse::default(), &clock);
            p.begin(vec![ColumnSpec::new("t", "s", "time")], rows);
            for k in 0..rows {
                p.push(&[k as f64 * 1e-3]);
            }
            let trace = p.into_inner();
            assert_eq!(trace.len(), rows);
            let reported = clock.load(Ordering::Relaxed) as f64;
            let truth = (rows - 1) as f64 * 1e3;
            let reports = (rows / 256 + 1) as f64;
            assert!(
                reported <= truth && reported >= truth - reports,
                "{rows} rows: {reported} µs against {truth}"
            );
        }
    }

    #[test]
    fn csv_round_trips_bit_for_bit() {
        let mut r = TimeResponse::new(
            vec![
                ColumnSpec::new("t", "s", "time"),
                ColumnSpec::new("y", "-", "output"),
            ],
            3,
        );
        let values = [0.1 + 0.2, 1.0 / 3.0, -7.25e-300];
        for (k, v) in values.iter().enumerate() {
            r.push(&[k as f64 * 1e-3, *v]);
        }
        let mut out = Vec::new();
        r.write_csv(&mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("t,y"));
        for (line, v) in lines.zip(values) {
            let y: f64 = line.split(',').nth(1).unwrap().parse().unwrap();
            assert_eq!(y.to_bits(), v.to_bits());
        }
        assert_eq!(r.column("y").unwrap().len(), 3);
        assert!(r.column("z").is_none());
    }

    /// The rows are what the `csv` crate writes for the same records, byte for byte,
    /// special values included.
    #[test]
    fn csv_rows_are_those_of_the_csv_writer() {
        let mut r = TimeResponse::new(
            vec![
                ColumnSpec::new("t", "s", "time"),
                ColumnSpec::new("a,b", "-", "a name that needs quoting"),
                ColumnSpec::new("y", "-", "output"),
            ],
            4,
        );
        let rows = [
            [0.0, -0.0, 1e-300],
            [f64::NAN, f64::INFINITY, f64::NEG_INFINITY],
            [1.5e21, -7.25e-5, 123456.789],
            [f64::MIN_POSITIVE, f64::MAX, 0.1 + 0.2],
        ];
        for row in &rows {
            r.push(row);
        }
        let mut ours = Vec::new();
        r.write_csv(&mut ours).unwrap();
        assert_eq!(ours, csv_writer_text(&["t", "a,b", "y"], &rows));
    }

    /// What the `csv` crate writes for a header and rows of `zmij`'s numbers.
    fn csv_writer_text(header: &[&str], rows: &[[f64; 3]]) -> Vec<u8> {
        let mut theirs = csv::Writer::from_writer(Vec::new());
        theirs.write_record(header).unwrap();
        let mut buf = zmij::Buffer::new();
        for row in rows {
            theirs
                .write_record(row.iter().map(|v| buf.format(*v).to_owned()))
                .unwrap();
        }
        theirs.into_inner().unwrap()
    }

    /// Rows that span several of the 64 KiB blocks in which the text goes out, with
    /// repeated and special values (`−0.0`, `0.0`, NaN), are the `csv` writer's bytes.
    #[test]
    fn rows_across_blocks_are_the_csv_writer_s_text() {
        let specs = vec![
            ColumnSpec::new("t", "s", "time"),
            ColumnSpec::new("held", "-", "a held value"),
            ColumnSpec::new("flag", "-", "a flag that flips"),
        ];
        let n = 20_000;
        let mut r = TimeResponse::new(specs, n);
        let special = [-0.0, 0.0, f64::NAN, f64::NAN, 1.0 / 3.0, 1.0 / 3.0];
        let rows: Vec<[f64; 3]> = (0..n)
            .map(|k| {
                [
                    k as f64 * 1e-3,
                    if k % 1000 < 700 { 20.0 } else { k as f64 / 7.0 },
                    special[(k / 3) % special.len()],
                ]
            })
            .collect();
        for row in &rows {
            r.push(row);
        }
        let mut ours = Vec::new();
        r.write_csv(&mut ours).unwrap();
        assert!(ours.len() > 4 << 16, "the rows span several blocks");
        assert!(ours == csv_writer_text(&["t", "held", "flag"], &rows));
    }

    /// Issue 11: the 5·10⁷-sample cap reserved 400 MB a column up front (5.2 GB a
    /// controller), which aborted under a memory limit before the first sample.
    #[test]
    fn reserves_a_bounded_capacity_and_grows_as_rows_come() {
        let specs = vec![ColumnSpec::new("t", "s", "time")];
        let mut r = TimeResponse::new(specs, 50_000_001);
        assert_eq!(r.reserved_rows(), MAX_RESERVED_ROWS);
        for k in 0..MAX_RESERVED_ROWS + 10 {
            r.push(&[k as f64]);
        }
        assert_eq!(r.len(), MAX_RESERVED_ROWS + 10);
        let small = TimeResponse::new(vec![ColumnSpec::new("t", "s", "time")], 100);
        assert_eq!(small.reserved_rows(), 100);
    }

    #[test]
    fn all_finite_finds_every_non_finite_value() {
        let mut v: Vec<f64> = (0..1000).map(|k| f64::from(k) * 1e300 - 3e302).collect();
        assert!(all_finite(&v));
        assert!(all_finite(&[]));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -f64::NAN] {
            for at in [0, 255, 256, 999] {
                let keep = v[at];
                v[at] = bad;
                assert!(!all_finite(&v), "{bad} at {at}");
                v[at] = keep;
            }
        }
        assert!(all_finite(&[
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
            -0.0
        ]));
    }

    #[test]
    fn finite_rows_leaves_out_every_row_with_a_non_finite_value() {
        let mut r = TimeResponse::new(
            vec![
                ColumnSpec::new("t", "s", "time"),
                ColumnSpec::new("u", "N m", "command"),
            ],
            4,
        );
        for row in [
            [0.0, 1.0],
            [1.0, f64::NAN],
            [2.0, 3.0],
            [3.0, f64::INFINITY],
        ] {
            r.push(&row);
        }
        let (kept, left_out) = r.finite_rows();
        assert_eq!(left_out, 2);
        assert_eq!(kept.t(), [0.0, 2.0]);
        assert_eq!(kept.column("u").unwrap(), [1.0, 3.0]);
        let (same, none) = kept.finite_rows();
        assert!(matches!(same, Cow::Borrowed(_)) && none == 0);
    }
}
