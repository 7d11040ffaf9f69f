//! Every shipped scenario with one bad value is refused, naming the key:
//! for every scalar key each file sets, a wrong type and a
//! non-finite number; for every table, an unknown key; for every number, an
//! absurd magnitude (±1e30), which must be refused unless the key is one of
//! the few where any finite value means something (listed below, each with
//! its reason).

use std::collections::BTreeSet;

use erl_drive::sim::scenario::{BUILTIN, Scenario};
use toml::{Table, Value};

/// Keys where ±1e30 would be a legitimate (if silly) value, with the
/// reason; everything else must refuse it. None today: every number a
/// shipped file sets has a range. (The load polynomial's k1, k2 accept any
/// finite value, but no shipped file sets them.)
const ANY_FINITE: &[(&str, &str)] = &[];

/// A cross-field check may name the partner of the changed key.
const PARTNERS: &[(&str, &str)] = &[
    ("controller.limits.u_dc_max", "controller.limits.u_dc_min"),
    (
        "controller.limits.i_phase_max",
        "controller.limits.i_sense_full_scale",
    ),
    (
        "controller.limits.i_phase_max",
        "controller.limits.phase_open_current",
    ),
    ("controller.motor.l_s", "controller.motor.l_m"),
    ("controller.motor.l_r", "controller.motor.l_m"),
    ("plant.machine.l_s", "plant.machine.l_m"),
    ("plant.machine.l_r", "plant.machine.l_m"),
    ("sampling.t_s", "controller.observer.bandwidth"),
    ("sampling.t_s", "controller.encoder_counts_per_rev"),
    (
        "controller.limits.omega_max",
        "controller.encoder_counts_per_rev",
    ),
    ("duration", "reference.steps[1][0]"),
    ("plant.current_sensor.v_ref", "plant.current_sensor.bias"),
];

fn scalars(t: &Table, prefix: &str, out: &mut Vec<(String, Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            Value::Table(sub) => scalars(sub, &key, out),
            Value::Array(_) => {}
            other => out.push((key, other.clone())),
        }
    }
}

fn tables(t: &Table, prefix: &str, out: &mut Vec<String>) {
    out.push(prefix.to_string());
    for (k, v) in t {
        if let Value::Table(sub) = v {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            tables(sub, &key, out);
        }
    }
}

/// The key an override is refused with, or `None` if it was accepted.
fn refused(name: &str, key: &str, value: &str) -> Option<String> {
    Scenario::load(name, &[(key.to_string(), value.to_string())])
        .err()
        .map(|e| e.key)
}

fn named_right(changed: &str, named: &str) -> bool {
    named == changed
        || named.starts_with(&format!("{changed}["))
        || PARTNERS
            .iter()
            .any(|(a, b)| (*a == changed && named.starts_with(b)) || (*b == changed && named == *a))
}

#[test]
fn one_bad_value_in_any_shipped_scenario_is_refused_by_name() {
    let mut checked = 0;
    let mut accepted_extremes = BTreeSet::new();
    let mut wrong = Vec::new();
    for (name, _) in BUILTIN {
        let sc = Scenario::load(name, &[]).unwrap_or_else(|e| panic!("{e}"));
        let mut keys = Vec::new();
        scalars(&sc.tree, "", &mut keys);
        for (key, v) in &keys {
            if key == "extends" || key == "name" || key == "description" {
                continue;
            }
            let mut bad: Vec<&str> = vec![];
            match v {
                Value::Float(_) | Value::Integer(_) => {
                    bad.extend(["\"text\"", "true", "nan", "inf", "-inf"]);
                    let low = refused(name, key, "-1e30");
                    let high = refused(name, key, "1e30");
                    match (&low, &high) {
                        (None, None) => {
                            accepted_extremes.insert(key.clone());
                        }
                        _ => {
                            for n in [low, high].into_iter().flatten() {
                                if !named_right(key, &n) {
                                    wrong.push(format!("{name}: {key} = ±1e30 named {n}"));
                                }
                            }
                        }
                    }
                }
                Value::String(_) => bad.extend(["1.5", "\"no-such-choice\""]),
                Value::Boolean(_) => bad.extend(["\"yes\"", "1"]),
                _ => {}
            }
            for b in bad {
                checked += 1;
                match refused(name, key, b) {
                    None => wrong.push(format!("{name}: {key} = {b} was accepted")),
                    Some(n) if !named_right(key, &n) => {
                        wrong.push(format!("{name}: {key} = {b} named {n}"))
                    }
                    Some(_) => {}
                }
            }
        }
        let mut ts = Vec::new();
        tables(&sc.tree, "", &mut ts);
        for t in ts {
            let key = if t.is_empty() {
                "no_such_key".to_string()
            } else {
                format!("{t}.no_such_key")
            };
            checked += 1;
            match refused(name, &key, "1.0") {
                None => wrong.push(format!("{name}: unknown {key} was accepted")),
                Some(n) if n != key => wrong.push(format!("{name}: unknown {key} named {n}")),
                Some(_) => {}
            }
        }
    }
    eprintln!("{checked} bad values checked");
    assert!(checked > 1000, "{checked}");
    assert!(
        wrong.is_empty(),
        "{} problems:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
    let allowed: BTreeSet<String> = ANY_FINITE.iter().map(|(k, _)| k.to_string()).collect();
    // The allow-list is exact: each entry was set by some file and accepted.
    for k in &allowed {
        assert!(
            accepted_extremes.contains(k),
            "{k} is allowed but was refused or never set"
        );
    }
    let surprising: Vec<_> = accepted_extremes.difference(&allowed).collect();
    assert!(
        surprising.is_empty(),
        "these keys accept both -1e30 and 1e30: {surprising:?}"
    );
}
