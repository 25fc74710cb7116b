//! Scenario validation: every kind of bad input is refused at its line and field.

use super::*;

/// The minimum scenario of DESIGN.md, verbatim.
pub(crate) const DESIGN_EXAMPLE: &str = r#"name = "aec-simulation"

[simulation]
duration = 10.0          # s
sample_time = 0.001      # s, compensator period

[plant]
type = "rigid"           # J dv/dt = u + d(x)
inertia = 0.0022         # kg m^2

[disturbance]            # d(x) = sum_k amplitude_k cos(k * frequency * x + phase_k)
frequency = 0.2          # rad per rad of shaft angle
harmonics = [{ amplitude = 0.1, phase = 3.0 }]

[reference]              # v_d(t) = offset + amplitude * cos(rate * t + phase)
type = "sinusoid"
offset = 0.0
amplitude = 20.0
rate = 1.5707963267948966
phase = 0.0

[[controller]]
name = "aec"
type = "aec"
kv = 0.088
k0 = 1.0
k1 = 5.0
gamma = 5.0
compensate_after = 5.0   # s; predictor mode (s = 0) before, compensator (s = 1) after
"#;

fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_toml(text, Path::new("test.toml"))
}

/// Replaces the first occurrence of `from` in the design example.
fn variant(from: &str, to: &str) -> String {
    assert!(DESIGN_EXAMPLE.contains(from), "{from}");
    DESIGN_EXAMPLE.replacen(from, to, 1)
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[track_caller]
fn refused(text: &str, field: &str, line: usize, says: &str) {
    let e = parse(text).expect_err("must be refused");
    assert_eq!(e.field(), Some(field), "{e}");
    assert_eq!(e.line(), Some(line), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains(says),
        "message `{msg}` should contain `{says}`"
    );
    assert!(msg.starts_with("test.toml:"), "{msg}");
}

#[test]
fn accepts_the_design_example() {
    let s = parse(DESIGN_EXAMPLE).unwrap();
    assert_eq!(s.name, "aec-simulation");
    assert_eq!(s.controllers.len(), 1);
    assert_eq!(s.simulation.intervals(), 10_000);
    let PlantSpec::Rigid(p) = &s.plant else {
        panic!("a rigid plant")
    };
    assert_eq!(p.inertia, 0.0022);
    // The plant starts at the reference.
    assert_eq!(p.initial_velocity, 20.0);
    let ControllerKind::Aec {
        config,
        compensate_after,
        ..
    } = &s.controllers[0].kind
    else {
        panic!()
    };
    assert_eq!(*compensate_after, 5.0);
    assert_eq!(
        config.params().inertia,
        0.0022,
        "defaults to the plant's inertia"
    );
}

#[test]
fn unknown_fields_are_refused() {
    let t = variant("inertia = 0.0022", "inertia = 0.0022\ninertiaa = 1");
    refused(
        &t,
        "plant.inertiaa",
        line_of(&t, "inertiaa"),
        "unknown field `inertiaa`",
    );
    let t = variant("gamma = 5.0", "gamma = 5.0\nlambda = 2");
    refused(
        &t,
        "controller[0].lambda",
        line_of(&t, "lambda"),
        "unknown field",
    );
    let t = format!("colour = \"red\"\n{DESIGN_EXAMPLE}");
    refused(&t, "colour", 1, "unknown field `colour`");
    let t = variant("phase = 3.0 }", "phase = 3.0, width = 1 }");
    refused(
        &t,
        "disturbance.harmonics[0].width",
        line_of(&t, "width"),
        "unknown field `width`",
    );
}

#[test]
fn wrong_types_are_refused() {
    let t = variant("inertia = 0.0022", "inertia = \"heavy\"");
    refused(&t, "plant.inertia", line_of(&t, "heavy"), "invalid type");
    let t = variant("kv = 0.088", "kv = [1, 2]");
    refused(
        &t,
        "controller[0].kv",
        line_of(&t, "kv = ["),
        "invalid type",
    );
    let t = variant("name = \"aec\"", "name = 3");
    refused(
        &t,
        "controller[0].name",
        line_of(&t, "name = 3"),
        "invalid type",
    );
    let t = variant("type = \"rigid\"", "type = \"flexible\"");
    refused(
        &t,
        "plant.type",
        line_of(&t, "flexible"),
        "unknown plant type",
    );
}

#[test]
fn missing_required_fields_are_refused() {
    let t = variant("inertia = 0.0022         # kg m^2\n", "");
    refused(
        &t,
        "plant.inertia",
        line_of(&t, "[plant]"),
        "missing field `inertia`",
    );
    let t = variant("gamma = 5.0\n", "");
    refused(
        &t,
        "controller[0].gamma",
        line_of(&t, "[[controller]]"),
        "missing field `gamma`",
    );
    let t = variant("duration = 10.0          # s\n", "");
    refused(
        &t,
        "simulation.duration",
        line_of(&t, "[simulation]"),
        "missing field `duration`",
    );
    let t = DESIGN_EXAMPLE.replace("name = \"aec-simulation\"\n", "");
    refused(&t, "name", 1, "missing");
}

#[test]
fn invalid_values_are_refused() {
    let t = variant("inertia = 0.0022", "inertia = -0.0022");
    refused(
        &t,
        "plant.inertia",
        line_of(&t, "-0.0022"),
        "must be positive",
    );
    let t = variant("sample_time = 0.001", "sample_time = 0.0");
    refused(
        &t,
        "simulation.sample_time",
        line_of(&t, "sample_time = 0.0"),
        "must be positive",
    );
    let t = variant("amplitude = 20.0", "amplitude = nan");
    refused(&t, "reference.amplitude", line_of(&t, "nan"), "finite");
    let t = variant("duration = 10.0", "duration = inf");
    refused(&t, "simulation.duration", line_of(&t, "inf"), "finite");
    let t = variant("k1 = 5.0", "k1 = -5.0");
    refused(&t, "controller[0].k1", line_of(&t, "k1 = -5.0"), "positive");
    let t = variant("frequency = 0.2", "frequency = 0");
    refused(
        &t,
        "disturbance.frequency",
        line_of(&t, "frequency = 0"),
        "positive",
    );
    let t = variant("compensate_after = 5.0", "compensate_after = -1");
    refused(
        &t,
        "controller[0].compensate_after",
        line_of(&t, "compensate_after"),
        "negative",
    );
}

#[test]
fn syntax_errors_are_located() {
    let t = variant("k0 = 1.0", "k0 = = 1.0");
    let e = parse(&t).unwrap_err();
    assert_eq!(e.line(), Some(line_of(&t, "k0 = =")), "{e}");
}

#[test]
fn duplicate_controller_names_are_refused() {
    let t = format!("{DESIGN_EXAMPLE}\n[[controller]]\nname = \"aec\"\ntype = \"open_loop\"\n");
    let lines: Vec<_> = t.lines().collect();
    let second = lines
        .iter()
        .rposition(|l| l.contains("name = \"aec\""))
        .unwrap()
        + 1;
    refused(&t, "controller[1].name", second, "duplicate");
}

#[test]
fn compensator_validation_reaches_the_field() {
    // k0 = 100 makes the observer's fast root 45 000 1/s: RK4 at 1 ms is unstable.
    let t = variant("k0 = 1.0", "k0 = 100.0");
    refused(
        &t,
        "controller[0].k0",
        line_of(&t, "k0 = 100.0"),
        "stability",
    );
    let t = variant("k0 = 1.0", "k0 = 100.0\nsubsteps = 0");
    refused(
        &t,
        "controller[0].substeps",
        line_of(&t, "substeps"),
        "between 1 and 1000",
    );
}

#[test]
fn references_of_every_kind_parse() {
    let make = |r: &str| {
        DESIGN_EXAMPLE.replace(
            "type = \"sinusoid\"\noffset = 0.0\namplitude = 20.0\nrate = 1.5707963267948966\nphase = 0.0\n",
            r,
        )
    };
    let s = parse(&make("type = \"constant\"\nvalue = 30\n")).unwrap();
    assert_eq!(s.reference, Reference::Constant { value: 30.0 });
    let s = parse(&make(
        "type = \"sum\"\ncomponents = [{ type = \"constant\", value = 30 }, { type = \"sine\", amplitude = 10, rate = 1.5707963267948966 }]\n",
    ))
    .unwrap();
    assert!((s.reference.at(1.0).velocity - 40.0).abs() < 1e-12);
    let s = parse(&make("type = \"steps\"\ninitial = 20\nsteps = [{ time = 2, value = 30 }, { time = 4, value = 40 }]\n")).unwrap();
    assert_eq!(s.reference.at(3.0).velocity, 30.0);
    let s = parse(&make("type = \"ramp\"\nslope = 10\nstop = 2\n")).unwrap();
    assert_eq!(s.reference.at(5.0).velocity, 20.0);
    let t =
        make("type = \"steps\"\nsteps = [{ time = 2, value = 30 }, { time = 1, value = 40 }]\n");
    refused(
        &t,
        "reference.steps[1].time",
        line_of(&t, "steps = ["),
        "increasing",
    );
    let t = make("type = \"sum\"\ncomponents = [{ type = \"constant\", valu = 3 }]\n");
    refused(
        &t,
        "reference.components[0].valu",
        line_of(&t, "components"),
        "unknown field",
    );
}

#[test]
fn panels_must_name_existing_columns() {
    let t = format!(
        "{DESIGN_EXAMPLE}\n[[panel]]\ntitle = \"x\"\ncolumns = [\"velocity\", \"speed\"]\n"
    );
    refused(
        &t,
        "panel[0].columns[1]",
        line_of(&t, "\"speed\""),
        "unknown column `speed`",
    );
    let ok = format!(
        "{DESIGN_EXAMPLE}\n[[panel]]\ntitle = \"x\"\ncolumns = [\"velocity\", \"theta_hat\"]\n"
    );
    assert_eq!(parse(&ok).unwrap().panels.unwrap()[0].columns.len(), 2);
}

#[test]
fn windows_are_validated() {
    let t = format!(
        "{DESIGN_EXAMPLE}\n[metrics]\nwindows = [{{ name = \"late\", start = 9, end = 11 }}]\n"
    );
    refused(&t, "metrics.windows[0].end", line_of(&t, "late"), "beyond");
    let ok = format!(
        "{DESIGN_EXAMPLE}\n[metrics]\nwindows = [{{ name = \"late\", start = 9, end = 10 }}]\n"
    );
    assert_eq!(parse(&ok).unwrap().windows[0].name, "late");
}

/// The design example's compensator with `plausibility = {fields}` in its table.
fn with_plausibility(fields: &str) -> String {
    variant(
        "compensate_after = 5.0",
        &format!("plausibility = {{ {fields} }}\ncompensate_after = 5.0"),
    )
}

#[test]
fn a_plausibility_table_checks_the_speed_the_compensator_reads() {
    let s = parse(&with_plausibility(
        "min = -15.0, max = 15.0, max_rate = 1e4",
    ))
    .unwrap();
    let ControllerKind::Aec { config, .. } = &s.controllers[0].kind else {
        panic!("an AEC")
    };
    let p = config.plausibility().params();
    assert_eq!((p.min, p.max, p.max_rate), (-15.0, 15.0, 1e4));
    // An absent bound is none.
    let s = parse(&with_plausibility("max = 15.0")).unwrap();
    let ControllerKind::Aec { config, .. } = &s.controllers[0].kind else {
        panic!("an AEC")
    };
    let p = config.plausibility().params();
    assert_eq!(
        (p.min, p.max, p.max_rate),
        (f64::NEG_INFINITY, 15.0, f64::INFINITY)
    );
    // The reference swings to ±20 rad/s, so a ±15 rad/s range refuses the samples
    // above it, which the unbounded default never does: the check reaches the loop.
    let faults = |s: &Scenario| {
        let run = s.run_one(&s.controllers[0]);
        *run.trace
            .column("faults")
            .expect("the fault count")
            .last()
            .unwrap()
    };
    assert!(faults(&s) > 100.0, "{}", faults(&s));
    assert_eq!(faults(&parse(DESIGN_EXAMPLE).unwrap()), 0.0);
}

#[test]
fn a_bad_plausibility_table_is_refused_at_its_field() {
    for (fields, field, says) in [
        ("min = 5.0, max = 1.0", "max", "below the upper bound"),
        ("min = nan, max = 1.0", "min", "finite"),
        ("max_rate = 0.0", "max_rate", "positive"),
    ] {
        let t = with_plausibility(fields);
        refused(
            &t,
            &format!("controller[0].plausibility.{field}"),
            line_of(&t, "plausibility"),
            says,
        );
    }
    // The message names the file's field, not the core's `plausible_range`.
    for (fields, field) in [("min = 5.0, max = 1.0", "max"), ("min = nan", "min")] {
        let e = parse(&with_plausibility(fields)).expect_err("a bad range");
        let text = e.to_string();
        assert!(!text.contains("plausible_range"), "{text}");
        assert!(text.contains(&format!("`{field}`")), "{text}");
    }
    let t = with_plausibility("maximum = 1.0");
    let e = parse(&t).expect_err("an unknown field");
    assert!(e.to_string().contains("maximum"), "{e}");
    let t = format!(
        "{DESIGN_EXAMPLE}\n[[controller]]\nname = \"off\"\ntype = \"open_loop\"\nplausibility = {{ max = 1.0 }}\n"
    );
    refused(
        &t,
        "controller[1].plausibility",
        line_of(&t, "plausibility"),
        "reads no measurement",
    );
}

/// Every compensator type of the shipped scenarios takes a `plausibility` table (a
/// type whose own field list forgot it would refuse it as unknown), except the open
/// loop, which refuses it by name.
#[test]
fn every_shipped_compensator_type_takes_a_plausibility_table() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    let mut types = std::collections::BTreeSet::new();
    for dir in [root.clone(), root.join("suite")] {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_none_or(|x| x != "toml") {
                continue;
            }
            let text = std::fs::read_to_string(&path).unwrap();
            let checked = text.replace(
                "[[controller]]\n",
                "[[controller]]\nplausibility = { min = -1e6, max = 1e6 }\n",
            );
            let scenario = Scenario::from_toml(&checked, &path);
            let original = Scenario::from_toml(&text, &path).unwrap();
            let table: toml::Table = text.parse().unwrap();
            let kinds: Vec<String> = table["controller"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c["type"].as_str().unwrap().to_owned())
                .collect();
            if kinds.iter().any(|k| k == "open_loop") {
                let e = scenario.expect_err("the open loop refuses the field");
                assert!(e.to_string().contains("reads no measurement"), "{e}");
            } else {
                let s = scenario.unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                assert_eq!(s.controllers.len(), original.controllers.len());
            }
            types.extend(kinds);
        }
    }
    for t in [
        "aec",
        "pi",
        "afc",
        "repetitive",
        "lookup_table",
        "harmonic_afc",
    ] {
        assert!(
            types.contains(t),
            "no shipped scenario has a `{t}`: {types:?}"
        );
    }
}

/// `integrator = "exact"` is refused for a plant that is not LTI (the design example's
/// rigid rotor, whose disturbance depends on the angle), takes `substeps` and no
/// tolerances, and is accepted on the AFC paper's two-mass plant.
#[test]
fn the_exact_integrator_is_for_lti_plants_only() {
    let rigid = variant(
        "sample_time = 0.001      # s, compensator period",
        "sample_time = 0.001\nintegrator = \"exact\"",
    );
    refused(
        &rigid,
        "simulation.integrator",
        line_of(&rigid, "integrator"),
        "linear time-invariant",
    );
    let two_mass = "type = \"two_mass\"\nm1 = 1.0\nm2 = 1.0\nk1 = 100.0\nk2 = 100.0\n\
                    c1 = 1.0\nc2 = 1.0\ncontrol = \"mass2\"\noutput = \"acceleration\"";
    let lti = |simulation: &str| lti_text(&format!("sample_time = 0.001\n{simulation}"), two_mass);
    let tolerances = lti("integrator = \"exact\"\nrtol = 1e-9");
    refused(
        &tolerances,
        "simulation.rtol",
        line_of(&tolerances, "rtol"),
        "only applies",
    );
    let s = parse(&lti("integrator = \"exact\"")).unwrap();
    assert_eq!(
        s.simulation.integrator,
        crate::ode::Integrator::LinearExact { substeps: 1 }
    );
    let s = parse(&lti("integrator = \"exact\"\nsubsteps = 4")).unwrap();
    assert_eq!(
        s.simulation.integrator,
        crate::ode::Integrator::LinearExact { substeps: 4 }
    );
}

/// An exact step whose matrix exponential is out of range is refused at `integrator`
/// before anything runs, not stopped at t = 0.
#[test]
fn an_exact_step_too_long_for_the_plant_is_refused() {
    let text = &lti_text(
        "sample_time = 0.5\nintegrator = \"exact\"",
        "type = \"transfer_function\"\nnum = [1.0]\nden = [1.0, 1e30]",
    );
    refused(
        text,
        "simulation.integrator",
        line_of(text, "integrator"),
        "beyond the supported",
    );
}

/// A one-second scenario of an LTI plant (`plant`: the `[plant]` table's lines) under a
/// time-domain disturbance, open loop; `simulation`: the `[simulation]` lines after
/// `duration`.
fn lti_text(simulation: &str, plant: &str) -> String {
    format!(
        "name = \"x\"\n[simulation]\nduration = 1.0\n{simulation}\n[plant]\n{plant}\n\
         [disturbance]\ndomain = \"time\"\nharmonics = [{{ amplitude = 1.0, phase = 0.0 }}]\n\
         [disturbance.frequency]\ntype = \"constant\"\nvalue = 10.0\n\
         [[controller]]\nname = \"open_loop\"\ntype = \"open_loop\"\n"
    )
}

/// A lookup table without gains of its own rides on the scenario's PI (the issue's
/// example block, which names none); with neither, `kp` is refused with what to give.
#[test]
fn a_lookup_table_without_gains_takes_the_scenario_s_pi() {
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("table.csv");
    std::fs::write(
        &table,
        "angle,value\n0,0.01\n1.5707963267948966,0\n3.141592653589793,-0.01\n4.71238898038469,0\n",
    )
    .unwrap();
    let pi = "[[controller]]\nname = \"pi\"\ntype = \"pi\"\nkp = 0.11\nki = 0.88\n";
    let lookup = format!(
        "[[controller]]\nname = \"table\"\ntype = \"lookup_table\"\ncalibration = \"file\"\n\
         table = \"{}\"\ninterpolation = \"nearest\"\n",
        table.display()
    );
    let head = DESIGN_EXAMPLE.split("[[controller]]").next().unwrap();
    let gains = |text: &str| -> Vec<(f64, f64)> {
        parse(text)
            .unwrap()
            .controllers
            .iter()
            .filter_map(|c| match &c.kind {
                ControllerKind::LookupTable { pi, .. } => Some((pi.params().kp, pi.params().ki)),
                _ => None,
            })
            .collect()
    };
    // After the PI or before it: the same loop.
    assert_eq!(gains(&format!("{head}{pi}\n{lookup}")), [(0.11, 0.88)]);
    assert_eq!(gains(&format!("{head}{lookup}\n{pi}")), [(0.11, 0.88)]);
    // Its own gains win.
    let own = lookup.replace(
        "type = \"lookup_table\"\n",
        "type = \"lookup_table\"\nkp = 0.2\n",
    );
    assert_eq!(gains(&format!("{head}{pi}\n{own}")), [(0.2, 0.0)]);
    let alone = format!("{head}{lookup}");
    refused(
        &alone,
        "controller[0].kp",
        line_of(&alone, "[[controller]]"),
        "whose gains the table rides on",
    );
}

/// `command_lead` reaches the configuration, and a negative lead is refused by name.
#[test]
fn the_aec_command_lead_is_a_field() {
    let led = variant("gamma = 5.0", "gamma = 5.0\ncommand_lead = 0.0005");
    let s = parse(&led).unwrap();
    let ControllerKind::Aec { config, .. } = &s.controllers[0].kind else {
        panic!("an AEC");
    };
    assert_eq!(config.command_lead(), 0.0005);
    let bad = variant("gamma = 5.0", "gamma = 5.0\ncommand_lead = -0.001");
    refused(
        &bad,
        "controller[0].command_lead",
        line_of(&bad, "command_lead"),
        "command_lead",
    );
}
