//! The table formats on the real motor: `eccentric identify`'s exports of the shipped
//! ODRI logs (`data/odri-cogging/`, BSD 3-Clause) written through
//! `table_format::write_file`, recognised and read back by `table_format::read_file`,
//! and each one checked against the identified `d(x)` to the format's quantisation.

use eccentric_sim::identify::export;
use eccentric_sim::identify::log::Columns;
use eccentric_sim::identify::{Options, identify_file};
use eccentric_sim::table_format::{self, Format, MOTEUS_ENTRIES, ODRIVE_ENTRIES};
use std::f64::consts::TAU;
use std::path::PathBuf;

fn data(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/odri-cogging")
        .join(file)
}

#[test]
fn the_real_motors_exports_read_back_in_every_format() {
    let mut o = Options::new(Columns {
        position: "Position".into(),
        velocity: Some("Velocity".into()),
        torque: "Iq".into(),
        time: Some("Time".into()),
    });
    o.aec = false;
    let id = identify_file(&data("stopped_data.csv"), &o, &mut |_| {}).unwrap();
    let fit = &id.fit;
    let peak = (0..3600)
        .map(|i| fit.disturbance(TAU * i as f64 / 3600.0).abs())
        .fold(0.0, f64::max);
    assert!(peak > 0.05, "the map's cogging is tens of mA: {peak}");
    let dir = tempfile::tempdir().unwrap();
    let files = [
        ("table.csv", export::table_csv(fit, 3600), Format::Csv, 3600),
        (
            "odrive-cogging-map.json",
            export::odrive_json(fit, "A"),
            Format::Odrive,
            ODRIVE_ENTRIES,
        ),
        (
            "moteus-cogging.cfg",
            export::moteus_cfg(fit, 1.0),
            Format::Moteus,
            MOTEUS_ENTRIES,
        ),
    ];
    for (name, text, format, n) in files {
        let path = dir.path().join(name);
        table_format::write_file(&path, &text).unwrap();
        let file = table_format::read_file(&path).unwrap();
        assert_eq!(file.format, format, "{name}");
        let grid = table_format::grid(&file.samples).unwrap();
        assert_eq!(grid.entries.len(), n, "{name}");
        // Each sample is d(x) at its angle, to the format's quantisation: exact for the
        // CSV, f32 for ODrive, half a code (max|d|/127 per code) for moteus, whose codes
        // truncate toward zero (one code at most).
        let tolerance = match format {
            Format::Csv => 1e-15 * peak,
            Format::Odrive => 1e-7 * peak,
            Format::Moteus => 1.0001 * peak / 127.0,
        };
        for (x, v) in &file.samples {
            let want = fit.disturbance(*x);
            assert!(
                (v - want).abs() <= tolerance,
                "{name} at {x}: {v} vs {want}"
            );
        }
        // The identify module's readers are the same functions.
        let again = match format {
            Format::Csv => export::read_table_csv(&text),
            Format::Odrive => export::read_odrive_json(&text),
            Format::Moteus => export::read_moteus_cfg(&text),
        }
        .unwrap();
        assert_eq!(again, file.samples, "{name}");
    }
    // The `disturbance.toml` export is the plant's disturbance, −d(x).
    let toml = export::disturbance_toml(fit, "A", "data/odri-cogging/stopped_data.csv");
    for (x, v) in export::read_disturbance_toml(&toml, 360).unwrap() {
        assert!((v - fit.disturbance(x)).abs() < 1e-12 * peak.max(1.0));
    }
}
