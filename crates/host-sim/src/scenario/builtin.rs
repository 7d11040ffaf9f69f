//! The scenarios that ship with host-sim.

/// The scenarios that ship with host-sim, by name.
pub const BUILTIN: &[(&str, &str)] = &[
    ("dol", include_str!("../../scenarios/dol.toml")),
    (
        "speed-steps",
        include_str!("../../scenarios/speed-steps.toml"),
    ),
    (
        "position-square",
        include_str!("../../scenarios/position-square.toml"),
    ),
    ("robust-rr", include_str!("../../scenarios/robust-rr.toml")),
    (
        "robust-rr-position",
        include_str!("../../scenarios/robust-rr-position.toml"),
    ),
    (
        "thermal-drift",
        include_str!("../../scenarios/thermal-drift.toml"),
    ),
    (
        "cold-start",
        include_str!("../../scenarios/cold-start.toml"),
    ),
    (
        "robust-inertia",
        include_str!("../../scenarios/robust-inertia.toml"),
    ),
    (
        "robust-inertia-position",
        include_str!("../../scenarios/robust-inertia-position.toml"),
    ),
    (
        "compare-smc",
        include_str!("../../scenarios/compare-smc.toml"),
    ),
    ("startup", include_str!("../../scenarios/startup.toml")),
    (
        "speed-steps-ideal",
        include_str!("../../scenarios/speed-steps-ideal.toml"),
    ),
    (
        "position-square-ideal",
        include_str!("../../scenarios/position-square-ideal.toml"),
    ),
    (
        "speed-steps-paper-digital",
        include_str!("../../scenarios/speed-steps-paper-digital.toml"),
    ),
    ("fw-325v", include_str!("../../scenarios/fw-325v.toml")),
    ("fw-540v", include_str!("../../scenarios/fw-540v.toml")),
    (
        "fw-reversal",
        include_str!("../../scenarios/fw-reversal.toml"),
    ),
    (
        "fw-bus-sag",
        include_str!("../../scenarios/fw-bus-sag.toml"),
    ),
];

/// The first line of each built-in scenario's `description`.
pub fn list() -> Vec<(String, String)> {
    BUILTIN
        .iter()
        .map(|(name, text)| {
            let desc = toml::from_str::<toml::Table>(text)
                .ok()
                .and_then(|t| {
                    t.get("description")
                        .and_then(|d| d.as_str().map(str::to_string))
                })
                .unwrap_or_default();
            (
                name.to_string(),
                desc.lines().next().unwrap_or("").to_string(),
            )
        })
        .collect()
}
