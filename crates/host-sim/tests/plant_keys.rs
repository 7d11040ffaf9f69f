//! The plant's saturation keys and the nameplate table: accepted when
//! valid, refused with the key named when not (never a panic), and the
//! nameplate exposed in the parsed scenario while `run` ignores it.

use host_sim::scenario::Scenario;

fn load(name: &str, extra: &str) -> Result<Scenario, host_sim::scenario::ScenarioError> {
    let dir = std::env::temp_dir().join(format!("host-sim-plant-keys-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(
        &path,
        format!(
            "name = \"t\"\nextends = \"speed-steps\"\nduration = 0.1\n\
             [reference]\nsteps = [[0.0, 0.0], [0.01, 50.0]]\n[load]\nsteps = [[0.0, 0.0]]\n{extra}"
        ),
    )
    .unwrap();
    Scenario::load(path.to_str().unwrap(), &[])
}

const SAT: &str = "[plant.machine]\nl_s = 0.23144\nl_r = 0.23144\nl_m = 0.22144\n\
                   [plant.machine.saturation]\nbeta = 0.938895\ns = 7.0\n";

const PLATE: &str = "[nameplate]\npower = 3000.0\nvoltage = 380.0\ncurrent = 6.9\nfrequency = 50.0\nspeed = 1415.0\n";

#[test]
fn saturation_keys_reach_the_plant() {
    let sc = load("sat", SAT).unwrap();
    let s = sc.case.plant.machine.saturation.expect("saturated");
    assert_eq!((s.beta, s.s), (0.938895, 7.0));
    // Without the table the machine is linear.
    let sc = load("lin", "").unwrap();
    assert!(sc.case.plant.machine.saturation.is_none());
    // An R_r event keeps the curve.
    let sc = load(
        "sat-event",
        &format!("{SAT}[[events]]\nat = 0.05\nmachine_scale = {{ r_r = 1.7 }}\n"),
    )
    .unwrap();
    assert!(sc.case.events[0].machine.saturation.is_some());
}

#[test]
fn bad_saturation_keys_are_refused_by_name() {
    for (name, extra, key) in [
        (
            "beta",
            "[plant.machine.saturation]\nbeta = -1.0\ns = 7.0\n",
            "plant.machine.saturation.beta",
        ),
        (
            "s",
            "[plant.machine.saturation]\nbeta = 1.0\ns = 0.2\n",
            "plant.machine.saturation.s",
        ),
        (
            "missing",
            "[plant.machine.saturation]\nbeta = 1.0\n",
            "plant.machine.saturation",
        ),
        (
            "unknown",
            "[plant.machine.saturation]\nbeta = 1.0\ns = 7.0\nknee = 2.0\n",
            "plant.machine.saturation.knee",
        ),
        (
            // A negative rotor leakage has no meaning once L_m saturates.
            "leakage",
            "[plant.machine]\nl_r = 0.15\n[plant.machine.saturation]\nbeta = 1.0\ns = 7.0\n",
            "plant.machine.l_m",
        ),
    ] {
        let e = load(name, extra).unwrap_err();
        assert_eq!(e.key, key, "{name}: {e}");
    }
}

#[test]
fn the_nameplate_is_validated_and_exposed() {
    let sc = load("plate", PLATE).unwrap();
    let n = sc.meta.nameplate.expect("nameplate");
    assert_eq!(n.pole_pairs, 2);
    assert!((n.slip - (1.0 - 1415.0 / 1500.0)).abs() < 1e-12);
    assert!(load("none", "").unwrap().meta.nameplate.is_none());
    for (name, edit, key) in [
        (
            "speed",
            ("speed = 1415.0", "speed = 1500.0"),
            "nameplate.speed",
        ),
        (
            "slow",
            ("speed = 1415.0", "speed = 1100.0"),
            "nameplate.speed",
        ),
        (
            "power",
            ("power = 3000.0", "power = 5000.0"),
            "nameplate.power",
        ),
        (
            "nan",
            ("current = 6.9", "current = nan"),
            "nameplate.current",
        ),
        (
            "zero",
            ("voltage = 380.0", "voltage = 0.0"),
            "nameplate.voltage",
        ),
        (
            "unknown",
            ("speed = 1415.0", "speed = 1415.0\npoles = 4"),
            "nameplate.poles",
        ),
        ("missing", ("frequency = 50.0\n", ""), "nameplate"),
    ] {
        let e = load(name, &PLATE.replace(edit.0, edit.1)).unwrap_err();
        assert!(e.key.starts_with(key), "{name}: {e}");
        if key != "nameplate" {
            assert_eq!(e.key, key, "{name}: {e}");
        }
    }
}
