//! Scenario validation for LTI plants, time-domain disturbances and the AFC.

use super::*;
use crate::disturbance::{Disturbance, FrequencyProfile};
use crate::plant::{Mass, TwoMassOutput};
use eccentric::afc::Algorithm;
use eccentric_design::afc::{AfcForm, Discretization};

const BASE: &str = r#"name = "afc-test"

[simulation]
duration = 2.0
sample_time = 0.001

[plant]
type = "two_mass"
m1 = 1.0
m2 = 1.0
k1 = 100.0
k2 = 100.0
c1 = 1.0
c2 = 1.0

[disturbance]
domain = "time"
harmonics = [{ amplitude = 1.0, phase = -1.0 }]

[disturbance.frequency]
type = "sinusoid"
offset = 18.0
amplitude = -15.0
rate = 1.2566370614359172

[[controller]]
name = "open_loop"
type = "open_loop"

[[controller]]
name = "ae"
type = "afc"
gain = 100.0
"#;

fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_toml(text, Path::new("t.toml"))
}

fn with(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "{from}");
    BASE.replacen(from, to, 1)
}

fn appended(extra: &str) -> String {
    format!("{BASE}{extra}\n")
}

#[track_caller]
fn refused(text: &str, field: &str, says: &str) {
    let e = parse(text).expect_err("must be refused");
    assert_eq!(e.field(), Some(field), "{e}");
    let msg = e.to_string();
    assert!(msg.contains(says), "`{msg}` should contain `{says}`");
    assert!(msg.starts_with("t.toml:"), "{msg}");
    let line = e.line().unwrap();
    assert!(line >= 1 && line <= text.lines().count(), "{msg}");
}

fn afc(s: &Scenario, name: &str) -> AfcSpec {
    match &s.controller(name).unwrap().kind {
        ControllerKind::Afc { spec, .. } => spec.clone(),
        _ => panic!("{name} is not an AFC"),
    }
}

#[test]
fn the_repository_scenarios_parse() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    let names = |f: &str| {
        let s = Scenario::from_file(&dir.join(f)).unwrap();
        assert_eq!(s.plant_kind(), PlantKind::Output);
        s.controllers
            .iter()
            .map(|c| c.name.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(
        names("afc-fig11.toml"),
        ["open_loop", "gradient", "augmented_error"]
    );
    assert_eq!(
        names("afc-fig12.toml"),
        ["sigma_1000", "sigma_100", "sigma_10", "sigma_1"]
    );
    assert_eq!(names("afc-fig14.toml"), ["open_loop", "augmented_error"]);
    // Fig. 12's estimate is the product σ/(s + σ) · P.
    let s = Scenario::from_file(&dir.join("afc-fig12.toml")).unwrap();
    let PlantSpec::Lti { plant, .. } = &s.plant else {
        panic!()
    };
    let p = plant.command_path().unwrap();
    let e = afc(&s, "sigma_100").plant_estimate;
    for w in [3.0, 10.0, 33.0] {
        let want = p.frequency_response(w) * (100.0 / nalgebra::Complex::new(100.0, w));
        assert!((e.frequency_response(w) - want).norm() < 1e-10);
    }
    // Fig. 14: control on the first mass, P̂ the disturbance path, a Tustin prefilter.
    let s = Scenario::from_file(&dir.join("afc-fig14.toml")).unwrap();
    let PlantSpec::Lti {
        plant,
        model: LtiModel::TwoMass(m),
    } = &s.plant
    else {
        panic!()
    };
    assert_eq!(m.control, Mass::First);
    let a = afc(&s, "augmented_error");
    let pd = plant.disturbance_path().unwrap();
    assert!((a.plant_estimate.frequency_response(7.0) - pd.frequency_response(7.0)).norm() < 1e-12);
    let (pre, how) = a.prefilter.unwrap();
    assert_eq!(how, Discretization::Tustin);
    assert_eq!(pre.relative_degree(), 0);
}

#[test]
fn defaults_are_the_documented_ones() {
    let s = parse(BASE).unwrap();
    // No [reference]: an output plant tracks zero.
    assert_eq!(s.reference, Reference::Constant { value: 0.0 });
    let PlantSpec::Lti {
        plant,
        model: LtiModel::TwoMass(m),
    } = &s.plant
    else {
        panic!()
    };
    assert_eq!(m.control, Mass::Second);
    assert_eq!(m.output, TwoMassOutput::Acceleration);
    let Disturbance::Time { profile, series } = plant.disturbance() else {
        panic!()
    };
    assert!(matches!(profile, FrequencyProfile::Sinusoid { phase, .. } if *phase == 0.0));
    assert_eq!(series.frequency, 1.0);
    let a = afc(&s, "ae");
    assert_eq!(a.algorithm, Algorithm::AugmentedError);
    assert_eq!(a.form, AfcForm::Adaptive);
    assert_eq!(a.regressor_discretization, Discretization::Foh);
    assert_eq!(a.command_lead, 0.0005);
    assert_eq!(a.theta0, [0.0, 0.0]);
    assert!(a.prefilter.is_none());
    // The estimate defaults to the plant's command path.
    let p = plant.command_path().unwrap();
    assert!((a.plant_estimate.frequency_response(5.0) - p.frequency_response(5.0)).norm() < 1e-12);
    // The trace columns: t, y, u, disturbance, then θ.
    let columns = s.columns(s.controller("ae").unwrap());
    let cols: Vec<&str> = columns.iter().map(|c| &*c.name).collect();
    assert_eq!(
        &cols[..6],
        ["t", "y", "u", "disturbance", "theta_c", "theta_s"]
    );
}

#[test]
fn other_plants_profiles_and_fields_parse() {
    let t = BASE
        .replacen(
            "type = \"two_mass\"\nm1 = 1.0\nm2 = 1.0\nk1 = 100.0\nk2 = 100.0\nc1 = 1.0\nc2 = 1.0",
            "type = \"transfer_function\"\nnum = [2.0]\nden = [1.0, 3.0, 2.0]\ninitial_state = [0.1, 0.0]",
            1,
        )
        .replacen(
            "type = \"sinusoid\"\noffset = 18.0\namplitude = -15.0\nrate = 1.2566370614359172",
            "type = \"linear\"\nstart = 5.0\nslope = 1.0",
            1,
        )
        + "algorithm = \"gradient\"\nform = \"ltv\"\nregressor_discretization = \"zoh\"\ncommand_lead = 0.0\ntheta0 = [0.5, -0.5]\nprefilter = { num = [10.0], den = [1.0, 10.0] }\nprefilter_discretization = \"foh\"\n";
    let s = parse(&t).unwrap();
    let a = afc(&s, "ae");
    assert_eq!(a.algorithm, Algorithm::Gradient);
    assert_eq!(a.form, AfcForm::Ltv);
    assert_eq!(a.regressor_discretization, Discretization::Zoh);
    assert_eq!(a.command_lead, 0.0);
    assert_eq!(a.theta0, [0.5, -0.5]);
    assert_eq!(a.prefilter.unwrap().1, Discretization::Foh);
    assert!((a.plant_estimate.dc_gain() - 1.0).abs() < 1e-12);
    let PlantSpec::Lti { plant, .. } = &s.plant else {
        panic!()
    };
    let mut x = [0.0; 2];
    plant.initial_state(&mut x);
    assert_eq!(x, [0.1, 0.0]);
    let t = with(
        "type = \"sinusoid\"\noffset = 18.0\namplitude = -15.0\nrate = 1.2566370614359172",
        "type = \"constant\"\nvalue = 12.0",
    );
    assert!(parse(&t).is_ok());
}

#[test]
fn bad_plants_are_refused_at_their_field() {
    refused(&with("m1 = 1.0", "m1 = -1.0"), "plant.m1", "positive");
    refused(&with("k2 = 100.0", "k2 = -1.0"), "plant.k2", "negative");
    refused(
        &with("c1 = 1.0", "c1 = 1.0\ncontrol = \"mass3\""),
        "plant.control",
        "unknown variant",
    );
    refused(
        &with("c1 = 1.0", "c1 = 1.0\nmass = 2"),
        "plant.mass",
        "unknown field",
    );
    refused(
        &with("c1 = 1.0", "c1 = 1.0\ninitial_state = [0.0, 1.0]"),
        "plant",
        "initial states",
    );
    refused(
        &with("c1 = 1.0", "c1 = 1.0\ninitial_state = [0.0, nan, 0.0, 0.0]"),
        "plant.initial_state[1]",
        "finite",
    );
    // (An unknown type is not known to be an output plant: it needs its reference.)
    let unknown = with("type = \"two_mass\"", "type = \"three_mass\"")
        + "\n[reference]\ntype = \"constant\"\nvalue = 0.0\n";
    refused(&unknown, "plant.type", "two_mass");
    let tf = BASE.replacen(
        "type = \"two_mass\"\nm1 = 1.0\nm2 = 1.0\nk1 = 100.0\nk2 = 100.0\nc1 = 1.0\nc2 = 1.0",
        "type = \"transfer_function\"\nnum = [1.0, 0.0, 0.0]\nden = [1.0, 1.0]",
        1,
    );
    refused(&tf, "plant.num", "improper");
    refused(
        &tf.replacen("num = [1.0, 0.0, 0.0]", "num = [inf]", 1),
        "plant.num[0]",
        "finite",
    );
    refused(
        &tf.replacen("den = [1.0, 1.0]", "den = [0.0]", 1),
        "plant.den",
        "zero",
    );
    refused(
        &tf.replacen("den = [1.0, 1.0]", "den = []", 1),
        "plant.den",
        "at least one",
    );
}

#[test]
fn bad_disturbances_are_refused_at_their_field() {
    refused(
        &with("domain = \"time\"", "domain = \"space\""),
        "disturbance.domain",
        "position` or `time",
    );
    refused(
        &with(
            "[disturbance.frequency]\ntype = \"sinusoid\"",
            "[disturbance.frequency]\ntype = \"square\"",
        ),
        "disturbance.frequency.type",
        "unknown frequency profile",
    );
    refused(
        &with("offset = 18.0", "offset = nan"),
        "disturbance.frequency.offset",
        "finite",
    );
    refused(
        &with("offset = 18.0", "offset = 18.0\nwidth = 1"),
        "disturbance.frequency.width",
        "unknown field",
    );
    refused(
        &with(
            "harmonics = [{ amplitude = 1.0, phase = -1.0 }]",
            "harmonics = []",
        ),
        "disturbance.harmonics",
        "at least one",
    );
    let number = BASE.replacen(
        "[disturbance.frequency]\ntype = \"sinusoid\"\noffset = 18.0\namplitude = -15.0\nrate = 1.2566370614359172\n",
        "",
        1,
    )
    .replacen("domain = \"time\"", "domain = \"time\"\nfrequency = 3.0", 1);
    refused(&number, "disturbance.frequency", "profile");
    // A position-domain disturbance has no angle to act on in an LTI plant.
    let pos = BASE.replacen(
        "[disturbance]\ndomain = \"time\"\nharmonics = [{ amplitude = 1.0, phase = -1.0 }]\n\n[disturbance.frequency]\ntype = \"sinusoid\"\noffset = 18.0\namplitude = -15.0\nrate = 1.2566370614359172\n",
        "[disturbance]\nfrequency = 0.2\nharmonics = [{ amplitude = 1.0 }]\n",
        1,
    );
    refused(&pos, "disturbance.domain", "no shaft angle");
}

#[test]
fn bad_afc_controllers_are_refused_at_their_field() {
    let c = "controller[1]";
    refused(
        &with("gain = 100.0", "gain = 0.0"),
        &format!("{c}.gain"),
        "positive",
    );
    refused(
        &appended("gamma = 1.0"),
        &format!("{c}.gamma"),
        "unknown field",
    );
    refused(
        &appended("algorithm = \"lms\""),
        &format!("{c}.algorithm"),
        "unknown variant",
    );
    refused(
        &appended("form = \"state\""),
        &format!("{c}.form"),
        "unknown variant",
    );
    refused(
        &appended("plant_estimate = \"plan\""),
        &format!("{c}.plant_estimate"),
        "disturbance_path",
    );
    refused(
        &appended("plant_estimate = 3"),
        &format!("{c}.plant_estimate"),
        "expected `plant`",
    );
    refused(
        &appended("plant_estimate = []"),
        &format!("{c}.plant_estimate"),
        "at least one factor",
    );
    refused(
        &appended("plant_estimate = { num = [1.0], den = [1.0, -1.0] }"),
        &format!("{c}.plant_estimate"),
        "not stable",
    );
    refused(
        &appended("plant_estimate = { num = [1.0, 0.0, 0.0], den = [1.0, 1.0] }"),
        &format!("{c}.plant_estimate"),
        "improper",
    );
    refused(
        &appended("plant_estimate = [\"plant\", { num = [nan], den = [1.0, 1.0] }]"),
        &format!("{c}.plant_estimate[1].num[0]"),
        "finite",
    );
    refused(
        &appended("plant_estimate = { num = [1.0], den = [1.0, 1.0], gain = 2 }"),
        &format!("{c}.plant_estimate.gain"),
        "unknown field",
    );
    refused(
        &appended(
            "plant_estimate = { num = [1.0], den = [1.0, 11.0, 55.0, 165.0, 330.0, 462.0, 462.0, 330.0, 165.0, 55.0, 11.0, 1.0] }",
        ),
        &format!("{c}.plant_estimate"),
        "exceeds",
    );
    refused(
        &appended("prefilter_discretization = \"tustin\""),
        &format!("{c}.prefilter_discretization"),
        "only applies",
    );
    refused(
        &appended("prefilter = { num = [1.0], den = [1.0, 0.0] }"),
        &format!("{c}.prefilter"),
        "not stable",
    );
    refused(
        &appended("theta0 = [1.0]"),
        &format!("{c}.theta0"),
        "two values",
    );
    refused(
        &appended("theta0 = [1.0, inf]"),
        &format!("{c}.theta0[1]"),
        "finite",
    );
    refused(
        &appended("command_lead = -0.001"),
        &format!("{c}.command_lead"),
        "negative",
    );
    refused(
        &appended("regressor_discretization = \"cubic\""),
        &format!("{c}.regressor_discretization"),
        "unknown variant",
    );
    // An AFC needs an output plant.
    let rigid = format!(
        "{}[[controller]]\nname = \"a\"\ntype = \"afc\"\ngain = 1.0\n",
        super::tests::DESIGN_EXAMPLE
            .split("[[controller]]")
            .next()
            .unwrap()
    );
    refused(&rigid, "controller[0].type", "LTI plant");
}
