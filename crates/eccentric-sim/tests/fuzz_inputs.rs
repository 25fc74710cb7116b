//! Issue 11 item 6: the scenario parser and the identify CSV reader against arbitrary
//! bytes, in the normal test suite: a fixed seed and a fixed number of cases, so every run
//! checks the same inputs (the open-ended search is `fuzz/`, run by `fuzz/run.sh`).
//!
//! Each input must come back as `Ok` or as an error, never a panic, and quickly (a hang
//! found here would show as a case over its time limit).

use eccentric_sim::identify::log::Columns;
use eccentric_sim::identify::{Options, identify_file};
use eccentric_sim::scenario::Scenario;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use std::path::Path;
use std::time::{Duration, Instant};

fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x11_ecce_0011),
        failure_persistence: None,
        ..Config::default()
    }
}

const VALID: &str = include_str!("../../../scenarios/aec-simulation.toml");

/// Parses `bytes` as a scenario: no panic, within a second.
fn parse(bytes: &[u8]) -> Result<(), TestCaseError> {
    let text = String::from_utf8_lossy(bytes);
    let start = Instant::now();
    let _ = Scenario::from_toml(&text, Path::new("fuzz.toml"));
    prop_assert!(
        start.elapsed() < Duration::from_secs(2),
        "{:?}",
        start.elapsed()
    );
    Ok(())
}

/// An edit of a valid scenario: at `at` (a fraction of the length), delete `delete`
/// bytes and insert `insert`.
fn mutated(at: f64, delete: usize, insert: &[u8]) -> Vec<u8> {
    let mut b = VALID.as_bytes().to_vec();
    let i = ((b.len() as f64) * at) as usize;
    let j = (i + delete).min(b.len());
    b.splice(i..j, insert.iter().copied());
    b
}

/// Bytes TOML gives meaning to, and numbers at the edges, so that the edits reach the
/// validation rather than stop at the syntax.
fn token() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        proptest::collection::vec(any::<u8>(), 0..8),
        proptest::sample::select(vec![
            "=",
            "[",
            "]",
            "[[",
            "]]",
            "{",
            "}",
            ",",
            "\"",
            "'",
            "\n",
            "#",
            ".",
            "-",
            "e308",
            "nan",
            "inf",
            "-inf",
            "1e-300",
            "0",
            "-1",
            "1e308",
            "true",
            "[]",
            "{}",
            "\"comparison\"",
            "type = \"pi\"",
            "integrator = \"dopri5\"",
            "max_step = 1e-300",
            "[[controller]]\nname = \"x\"\ntype = \"aec\"\n",
            "harmonics = []",
        ])
        .prop_map(|s| s.as_bytes().to_vec()),
    ]
}

proptest! {
    #![proptest_config(config(400))]
    #[test]
    fn scenario_parser_survives_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        parse(&bytes)?;
    }

    #[test]
    fn scenario_parser_survives_edits_of_a_valid_scenario(
        edits in proptest::collection::vec((0.0f64..1.0, 0usize..16, token()), 1..6),
    ) {
        let mut b = VALID.as_bytes().to_vec();
        for (at, delete, insert) in edits {
            let i = ((b.len() as f64) * at) as usize;
            let j = (i + delete).min(b.len());
            b.splice(i..j, insert);
        }
        parse(&b)?;
    }
}

fn identify(bytes: &[u8]) -> Result<(), TestCaseError> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("log.csv");
    std::fs::write(&path, bytes).unwrap();
    let mut o = Options::new(Columns {
        position: "Position".into(),
        velocity: Some("Velocity".into()),
        torque: "Iq".into(),
        time: Some("Time".into()),
    });
    o.aec = false;
    let start = Instant::now();
    let _ = identify_file(&path, &o, &mut |_| {});
    prop_assert!(
        start.elapsed() < Duration::from_secs(5),
        "{:?}",
        start.elapsed()
    );
    Ok(())
}

/// A CSV field: numbers of every kind, and junk.
fn field() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|v| v.to_string()),
        (-10.0f64..10.0).prop_map(|v| v.to_string()),
        proptest::sample::select(vec![
            "", "nan", "inf", "-inf", "1e309", "\"", "#", "x", " 1 "
        ])
        .prop_map(str::to_owned),
    ]
}

proptest! {
    #![proptest_config(config(120))]
    #[test]
    fn identify_reader_survives_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        identify(&bytes)?;
    }

    /// A header the reader accepts, then rows of arbitrary fields (any count per row).
    #[test]
    fn identify_reader_survives_arbitrary_rows(
        rows in proptest::collection::vec(proptest::collection::vec(field(), 0..6), 0..300),
    ) {
        let mut text = String::from("Time,Position,Velocity,Iq\n");
        for r in rows {
            text.push_str(&r.join(","));
            text.push('\n');
        }
        identify(text.as_bytes())?;
    }
}

#[test]
fn the_valid_scenario_parses_and_a_mutation_helper_edits_it() {
    assert!(Scenario::from_toml(VALID, Path::new("aec-simulation.toml")).is_ok());
    assert_eq!(mutated(0.0, 0, b"").len(), VALID.len());
}
