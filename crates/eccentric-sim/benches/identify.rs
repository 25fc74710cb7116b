//! Time to identify a long drive log: CSV parsing, the one-pass statistics and the fit
//! at 60 orders (automatic selection: the full 125-column fit, then the refit), for
//! 1 and 10 million rows; and the same without the CSV (rows from memory).

use criterion::{Criterion, criterion_group, criterion_main};
use eccentric_sim::identify::log::Columns;
use eccentric_sim::identify::samples::Row;
use eccentric_sim::identify::{Options, Orders, identify_file, identify_rows};
use std::hint::black_box;
use std::io::Write;
use std::path::Path;

/// A 10 kHz log at about 20 rad/s with three orders, friction, inertia and noise.
fn row(i: usize) -> Row {
    let t = i as f64 * 1e-4;
    let x = 20.0 * t + 0.5 * (1.3 * t).sin();
    let v = 20.0 + 0.65 * (1.3 * t).cos();
    let a = -0.845 * (1.3 * t).sin();
    // A deterministic, decorrelated pseudo-noise (no generator state to carry).
    let noise =
        0.01 * (((i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40) as f64 / 16_777_216.0 - 0.5);
    let torque = 0.2
        + 0.003 * v
        + 0.01 * a
        + 0.04 * (18.0 * x - 1.4).cos()
        + 0.03 * (12.0 * x - 1.7).cos()
        + 0.01 * (36.0 * x).cos()
        + noise;
    Row {
        t,
        x,
        v: Some(v),
        torque,
    }
}

fn write_log(path: &Path, rows: usize) {
    let mut w = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(path).unwrap());
    writeln!(w, "Time, Position, Velocity, Iq").unwrap();
    let mut b = [
        ryu::Buffer::new(),
        ryu::Buffer::new(),
        ryu::Buffer::new(),
        ryu::Buffer::new(),
    ];
    for i in 0..rows {
        let r = row(i);
        let [b0, b1, b2, b3] = &mut b;
        writeln!(
            w,
            "{}, {}, {}, {}",
            b0.format(r.t),
            b1.format(r.x),
            b2.format(r.v.unwrap_or(0.0)),
            b3.format(r.torque)
        )
        .unwrap();
    }
    w.flush().unwrap();
}

fn options() -> Options {
    let mut o = Options::new(Columns {
        position: "Position".into(),
        velocity: Some("Velocity".into()),
        torque: "Iq".into(),
        time: Some("Time".into()),
    });
    o.orders = Orders::Auto {
        max_order: 60,
        alpha: 0.01,
    };
    o.aec = false;
    o
}

fn identify(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let o = options();
    let mut g = c.benchmark_group("identify");
    g.sample_size(10);
    for (name, rows) in [
        ("csv_1M_rows_60_orders", 1_000_000),
        ("csv_10M_rows_60_orders", 10_000_000),
    ] {
        let path = dir.path().join(format!("{rows}.csv"));
        write_log(&path, rows);
        g.bench_function(name, |b| {
            b.iter(|| black_box(identify_file(black_box(&path), &o, &mut |_| {}).unwrap()))
        });
        std::fs::remove_file(&path).unwrap();
    }
    // The rows made beforehand, so that only the identification is timed.
    let rows: Vec<Row> = (0..1_000_000).map(row).collect();
    g.bench_function("memory_1M_rows_60_orders", |b| {
        b.iter(|| black_box(identify_rows(rows.iter().copied(), &o, Path::new("memory")).unwrap()))
    });
    let mut with_aec = options();
    with_aec.inertia = Some(0.01);
    with_aec.aec = true;
    g.bench_function("memory_1M_rows_60_orders_with_aec", |b| {
        b.iter(|| {
            black_box(identify_rows(rows.iter().copied(), &with_aec, Path::new("memory")).unwrap())
        })
    });
    g.finish();
}

criterion_group!(benches, identify);
criterion_main!(benches);
