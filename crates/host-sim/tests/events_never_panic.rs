//! No generated event list makes loading or running a scenario panic:
//! every list is either refused with a key path or runs to its end.

use host_sim::scenario::Scenario;
use host_sim::sim::run_drive;
use proptest::prelude::*;

/// One `[[events]]` table.
fn event() -> impl Strategy<Value = String> {
    let value = prop_oneof![
        16 => 0.8f64..1.25,
        1 => -1.0f64..0.1,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(1e30),
    ];
    let field = prop_oneof![
        Just("r_s"),
        Just("r_r"),
        Just("l_s"),
        Just("l_r"),
        Just("l_m")
    ];
    let table = prop_oneof![
        Just("machine"),
        Just("machine_scale"),
        Just("mechanics"),
        Just("u_dc")
    ];
    (
        -0.001f64..0.05,
        table,
        field,
        value.clone(),
        prop_oneof![Just("j"), Just("f_v")],
        value,
    )
        .prop_map(|(at, table, field, v, mech, mv)| {
            let toml = |x: f64| {
                if x.is_nan() {
                    "nan".to_string()
                } else if x.is_infinite() {
                    "inf".to_string()
                } else {
                    format!("{x:e}")
                }
            };
            let body = match table {
                "mechanics" => format!("mechanics = {{ {mech} = {} }}", toml(mv)),
                "u_dc" => format!("u_dc = {}", toml(540.0 * v)),
                t => format!("{t} = {{ {field} = {} }}", toml(v)),
            };
            format!("[[events]]\nat = {}\n{body}\n", toml(at))
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn loading_and_running_generated_events_never_panics(
        events in proptest::collection::vec(event(), 0..40)
    ) {
        let mut tree: toml::Table = toml::from_str(
            "name = \"p\"\nextends = \"speed-steps\"\nduration = 0.04\n\
             [reference]\nsteps = [[0.0, 0.0], [0.005, 50.0]]\n\
             [load]\nsteps = [[0.0, 0.0]]\n[plant.inverter]\nmodel = \"averaged\"\n",
        ).unwrap();
        let events: toml::Table = toml::from_str(&events.concat()).unwrap();
        if let Some(ev) = events.get("events") {
            tree.insert("events".into(), ev.clone());
        }
        let text = toml::to_string(&tree).unwrap();
        let dir = std::env::temp_dir().join(format!("host-sim-prop-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.toml");
        std::fs::write(&path, text).unwrap();
        match Scenario::load(path.to_str().unwrap(), &[]) {
            Err(e) => prop_assert!(
                e.key.starts_with("events[") || e.key.is_empty(),
                "refused by a key outside the events: {e}"
            ),
            Ok(sc) => {
                let run = run_drive(&sc);
                prop_assert!(run.is_ok(), "a loaded scenario failed to run: {:?}", run.err());
                prop_assert_eq!(run.unwrap().rows.len(), 200);
            }
        }
    }
}
