//! Scenario files for the eccentric-wheel rig: defaults, the friction feedforward and the
//! reversal options, and every bad value refused at its line and field.

use eccentric_sim::plant::EccentricRig;
use eccentric_sim::scenario::{ControllerKind, PlantSpec, Scenario, ScenarioError};
use std::path::{Path, PathBuf};

const RIG: &str = r#"name = "rig"

[simulation]
duration = 1.0
sample_time = 0.001
integrator = "dopri5"

[plant]
type = "rig"

[reference]
type = "constant"
value = 30.0

[[controller]]
name = "aec"
type = "aec"
inertia = 0.0022
kv = 0.088
k0 = 1.0
k1 = 5.0
gamma = 2.0
friction_feedforward = true

[[controller]]
name = "pi"
type = "pi"
kp = 0.11
ki = 0.88
"#;

fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_toml(text, Path::new("rig.toml"))
}

fn variant(from: &str, to: &str) -> String {
    assert!(RIG.contains(from), "{from}");
    RIG.replacen(from, to, 1)
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[track_caller]
fn refused(text: &str, field: &str, line: usize, says: &str) {
    let e = parse(text).expect_err("must be refused");
    assert_eq!(e.field(), Some(field), "{e}");
    assert_eq!(e.line(), Some(line), "{e}");
    assert!(e.to_string().contains(says), "`{e}` should say `{says}`");
}

fn rig_of(s: &Scenario) -> &EccentricRig {
    match &s.plant {
        PlantSpec::Rig(r) => r,
        _ => panic!("a rig"),
    }
}

#[test]
fn defaults_are_table_i() {
    let s = parse(RIG).unwrap();
    let r = rig_of(&s);
    let t = EccentricRig::table_i();
    assert_eq!(r.motor_inertia, 0.00196);
    assert_eq!(r.load_inertia, 0.0125);
    assert_eq!(r.gear_ratio, 15.5);
    assert_eq!(
        (r.cylinder_radius, r.wheel_radius_max, r.wheel_radius_min),
        (0.06, 0.021, 0.019)
    );
    assert_eq!(r.friction, t.friction);
    let p = r.friction.params();
    assert_eq!(
        (p.sigma0, p.sigma1, p.sigma2, p.coulomb),
        (260.0, 0.6, 0.011, 0.38)
    );
    let st = p.stribeck.unwrap();
    assert_eq!((st.static_friction, st.velocity), (0.42, 0.01));
    assert!((r.modulation() - 0.1).abs() < 1e-15);
    // Starts at the reference, in steady sliding.
    assert_eq!(r.initial_velocity, 30.0);
    // The AEC has the feedforward, with the plant's friction without Stribeck (44).
    let ControllerKind::WithFrictionFeedforward {
        inner, feedforward, ..
    } = &s.controllers[0].kind
    else {
        panic!("the AEC should be wrapped")
    };
    assert!(matches!(**inner, ControllerKind::Aec { .. }));
    let m = feedforward.model().params();
    assert_eq!(
        (m.sigma0, m.sigma1, m.sigma2, m.coulomb),
        (260.0, 0.6, 0.011, 0.38)
    );
    assert!(m.stribeck.is_none());
    assert_eq!(feedforward.sample_time(), 0.001);
    // The PI has none by default, and its feedforward inertia defaults to the plant's J.
    let ControllerKind::Pi { config } = &s.controllers[1].kind else {
        panic!("a bare PI")
    };
    assert!((config.params().inertia - r.inertia()).abs() < 1e-18);
    // Trace columns: the rigid plant's, then the AEC's, then F̂.
    let columns = s.columns(&s.controllers[0]);
    let cols: Vec<&str> = columns.iter().map(|c| &*c.name).collect();
    assert_eq!(
        &cols[..8],
        &[
            "t",
            "position",
            "velocity",
            "reference",
            "error",
            "u",
            "disturbance",
            "velocity_measured"
        ]
    );
    // The feedforward's estimate, then its fault record (issue 11) close the row.
    let n = cols.len();
    assert_eq!(
        &cols[n - 3..],
        &[
            "friction_feedforward",
            "feedforward_fault",
            "feedforward_faults"
        ]
    );
    assert!(cols.contains(&"theta_hat"));
}

#[test]
fn every_rig_field_can_be_set() {
    let t = variant(
        "type = \"rig\"",
        "type = \"rig\"\nmotor_inertia = 0.002\nload_inertia = 0.01\ngear_ratio = 10.0\n\
         cylinder_radius = 0.05\nwheel_radius_max = 0.022\nwheel_radius_min = 0.018\n\
         k_s = 100.0\nwheel_normal_force = 100.0\nbearing_normal_force = 5.0\nphase = 1.0\n\
         coulomb_friction = 0.3\nsigma0 = 200.0\nsigma1 = 0.5\nsigma2 = 0.01\n\
         static_friction = 0.35\nstribeck_velocity = 0.02\ninitial_velocity = 5.0\n\
         initial_position = 2.0",
    );
    let s = parse(&t).unwrap();
    let r = rig_of(&s);
    assert_eq!(r.gear_ratio, 10.0);
    assert!((r.frequency() - 0.1 / (10.0 * 0.04)).abs() < 1e-15);
    assert!((r.modulation() - 100.0 * 0.002 * 10.0 / 15.0).abs() < 1e-15);
    assert_eq!(
        (r.phase, r.initial_velocity, r.initial_position),
        (1.0, 5.0, 2.0)
    );
    let p = r.friction.params();
    assert_eq!(
        (p.sigma0, p.sigma1, p.sigma2, p.coulomb),
        (200.0, 0.5, 0.01, 0.3)
    );
    assert_eq!(p.stribeck.unwrap().static_friction, 0.35);
    let t = variant("type = \"rig\"", "type = \"rig\"\nstribeck = false");
    assert!(
        rig_of(&parse(&t).unwrap())
            .friction
            .params()
            .stribeck
            .is_none()
    );
}

#[test]
fn bad_rig_values_are_refused_at_their_field() {
    let plant = |extra: &str| variant("type = \"rig\"", &format!("type = \"rig\"\n{extra}"));
    for (extra, field, says) in [
        ("motor_inertia = 0.0", "plant.motor_inertia", "positive"),
        ("load_inertia = -1.0", "plant.load_inertia", "negative"),
        ("gear_ratio = nan", "plant.gear_ratio", "finite"),
        (
            "wheel_radius_min = 0.03",
            "plant.wheel_radius_min",
            "wheel_radius_max",
        ),
        ("sigma0 = -260.0", "plant.sigma0", "positive"),
        (
            "coulomb_friction = 0.0",
            "plant.coulomb_friction",
            "positive",
        ),
        ("static_friction = 0.1", "plant.static_friction", "Coulomb"),
        (
            "stribeck_velocity = 0.0",
            "plant.stribeck_velocity",
            "positive",
        ),
        ("k_s = 2000.0", "plant.k_s", "negative"),
        ("phase = inf", "plant.phase", "finite"),
        ("stiffness = 1.0", "plant.stiffness", "unknown field"),
    ] {
        let t = plant(extra);
        let key = extra.split(' ').next().unwrap();
        refused(&t, field, line_of(&t, key), says);
    }
    let t = plant("stribeck = false\nstatic_friction = 0.42");
    refused(
        &t,
        "plant.static_friction",
        line_of(&t, "static_friction"),
        "stribeck = true",
    );
    let t = plant("wheel_normal_force = 0.0\nbearing_normal_force = 0.0");
    refused(
        &t,
        "plant.bearing_normal_force",
        line_of(&t, "bearing_normal_force"),
        "positive",
    );
    // The rig makes its own disturbance.
    let t = format!("{RIG}\n[disturbance]\nfrequency = 0.2\nharmonics = [{{ amplitude = 0.1 }}]\n");
    refused(
        &t,
        "disturbance",
        line_of(&t, "[disturbance]"),
        "remove `[disturbance]`",
    );
}

#[test]
fn friction_feedforward_fields_are_checked() {
    // Overrides, field by field.
    let t = variant(
        "friction_feedforward = true",
        "friction_feedforward = true\nfriction_model = { sigma2 = 0.0059, stribeck = true }",
    );
    let s = parse(&t).unwrap();
    let ControllerKind::WithFrictionFeedforward { feedforward, .. } = &s.controllers[0].kind else {
        panic!()
    };
    let m = feedforward.model().params();
    assert_eq!((m.sigma2, m.sigma0), (0.0059, 260.0));
    assert_eq!(m.stribeck.unwrap().velocity, 0.01);
    // A model without the feedforward is a mistake.
    let t = variant(
        "friction_feedforward = true",
        "friction_model = { sigma2 = 0.0059 }",
    );
    refused(
        &t,
        "controller[0].friction_model",
        line_of(&t, "friction_model"),
        "unused",
    );
    // Bad values, at their field inside the inline table.
    let t = variant(
        "friction_feedforward = true",
        "friction_feedforward = true\nfriction_model = { coulomb_friction = -0.38 }",
    );
    refused(
        &t,
        "controller[0].friction_model.coulomb_friction",
        line_of(&t, "coulomb_friction"),
        "positive",
    );
    let t = variant(
        "friction_feedforward = true",
        "friction_feedforward = true\nfriction_model = { static_friction = 0.5 }",
    );
    refused(
        &t,
        "controller[0].friction_model.static_friction",
        line_of(&t, "static_friction"),
        "stribeck = true",
    );
    let t = variant(
        "friction_feedforward = true",
        "friction_feedforward = true\nfriction_model = { sigma3 = 1.0 }",
    );
    refused(
        &t,
        "controller[0].friction_model.sigma3",
        line_of(&t, "sigma3"),
        "unknown field",
    );
    // The PI takes it too.
    let t = variant("ki = 0.88", "ki = 0.88\nfriction_feedforward = true");
    let s = parse(&t).unwrap();
    let ControllerKind::WithFrictionFeedforward { inner, .. } = &s.controllers[1].kind else {
        panic!()
    };
    assert!(matches!(**inner, ControllerKind::Pi { .. }));
    // On a rigid plant nothing can be defaulted: each missing parameter is named.
    let rigid = RIG
        .replace(
            "type = \"rig\"",
            "type = \"rigid\"\ninertia = 0.0022",
        )
        .replace(
            "friction_feedforward = true",
            "friction_feedforward = true\nfriction_model = { coulomb_friction = 0.38, sigma0 = 260.0, sigma1 = 0.6 }",
        );
    refused(
        &rigid,
        "controller[0].friction_model.sigma2",
        line_of(&rigid, "friction_model"),
        "no friction model to default to",
    );
    let complete = rigid.replace("sigma1 = 0.6 }", "sigma1 = 0.6, sigma2 = 0.011 }");
    assert!(parse(&complete).is_ok());
}

#[test]
fn reversal_options_are_checked() {
    let t = variant(
        "friction_feedforward = true",
        "friction_feedforward = true\nreversal_speed = 1.0\nflip_on_reversal = true\nfreeze_adaptation = true",
    );
    let s = parse(&t).unwrap();
    let ControllerKind::WithFrictionFeedforward { inner, .. } = &s.controllers[0].kind else {
        panic!()
    };
    let ControllerKind::Aec { config, .. } = &**inner else {
        panic!()
    };
    let r = config.reversal_handling().unwrap();
    assert_eq!((r.speed, r.freeze, r.flip), (1.0, true, true));
    let t = variant("gamma = 2.0", "gamma = 2.0\nreversal_speed = 1.0");
    refused(
        &t,
        "controller[0].reversal_speed",
        line_of(&t, "reversal_speed"),
        "unused",
    );
    let t = variant("gamma = 2.0", "gamma = 2.0\nflip_on_reversal = true");
    refused(
        &t,
        "controller[0].flip_on_reversal",
        line_of(&t, "flip_on_reversal"),
        "needs `reversal_speed`",
    );
    let t = variant(
        "gamma = 2.0",
        "gamma = 2.0\nreversal_speed = -1.0\nfreeze_adaptation = true",
    );
    refused(
        &t,
        "controller[0].reversal_speed",
        line_of(&t, "reversal_speed"),
        "positive",
    );
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(p)
}

/// The files the report relies on exist, are valid, and have the controllers it reads.
#[test]
fn the_section_iv_scenarios_are_valid() {
    for name in [
        "aec-rig-fig5",
        "aec-rig-fig6",
        "aec-rig-no-ff",
        "aec-rig-reversal",
    ] {
        let s = Scenario::from_file(&repo(&format!("scenarios/{name}.toml"))).unwrap();
        assert_eq!(s.name, name);
        assert!(matches!(s.plant, PlantSpec::Rig(_)));
    }
    for k in 1..=4 {
        let name = format!("aec-rig-table2-vd{k}");
        let s = Scenario::from_file(&repo(&format!("scenarios/{name}.toml"))).unwrap();
        assert_eq!(s.name, name);
        for c in ["aec", "pi"] {
            let kind = &s.controller(c).unwrap().kind;
            assert!(
                matches!(kind, ControllerKind::WithFrictionFeedforward { .. }),
                "{name}/{c} has the friction feedforward"
            );
        }
        assert!(s.windows.iter().any(|w| w.name == "table2"));
    }
}

/// The adaptive integrators and their options: the tolerances apply to both, the RK4
/// substeps to neither, and the reverse.
#[test]
fn adaptive_integrators_and_their_options() {
    use eccentric_sim::ode::Integrator;
    let adaptive = |name: &str| {
        variant(
            "integrator = \"dopri5\"",
            &format!("integrator = \"{name}\"\nrtol = 1e-9"),
        )
    };
    let s = parse(&adaptive("etdrk4")).unwrap();
    assert_eq!(
        s.simulation.integrator,
        Integrator::ExponentialRk4 {
            rtol: 1e-9,
            atol: 1e-10,
            max_step: 0.001
        }
    );
    let s = parse(&adaptive("dopri5")).unwrap();
    assert!(matches!(
        s.simulation.integrator,
        Integrator::DormandPrince { rtol, .. } if rtol == 1e-9
    ));
    let t = variant(
        "integrator = \"dopri5\"",
        "integrator = \"etdrk4\"\nsubsteps = 4",
    );
    refused(&t, "simulation.substeps", line_of(&t, "substeps"), "rk4");
    let t = variant("integrator = \"dopri5\"", "rtol = 1e-9");
    refused(&t, "simulation.rtol", line_of(&t, "rtol"), "etdrk4");
    let t = variant("integrator = \"dopri5\"", "integrator = \"radau\"");
    assert!(parse(&t).is_err());
}
