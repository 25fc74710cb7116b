//! The identify CSV reader on arbitrary bytes, through the file path `eccentric identify`
//! takes: any log must be identified or refused with an error, never panic or hang.
#![no_main]

use eccentric_sim::identify::log::Columns;
use eccentric_sim::identify::{Options, identify_file};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = dir.path().join("log.csv");
    std::fs::write(&path, data).expect("the log is written");
    let mut o = Options::new(Columns {
        position: "Position".into(),
        velocity: Some("Velocity".into()),
        torque: "Iq".into(),
        time: Some("Time".into()),
    });
    o.aec = false;
    let _ = identify_file(&path, &o, &mut |_| {});
});
