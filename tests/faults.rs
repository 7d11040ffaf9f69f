//! The fault table of `host-sim faults` (docs/design.md §7), run as a test: every
//! injected fault is detected within its bound, the inverter goes off, the
//! fault latches, a restart is refused, clearing is refused while a visible
//! cause is present, and the drive clears and restarts once the cause is
//! removed. docs/faults.md shows the same table.

#[test]
fn every_injected_fault_is_detected_safe_latched_and_cleared() {
    let rows = erl_drive::sim::faults::run_all().expect("the base scenario loads");
    assert!(rows.len() >= 16, "the whole table runs");
    let mut failed = Vec::new();
    for r in &rows {
        eprintln!(
            "{:<30} {:?} after {:?} s",
            r.fault,
            r.finding.detected.map(|(_, f)| f.kind),
            r.detection
        );
        if !r.failures.is_empty() {
            failed.push(format!(
                "{}: {}",
                r.fault,
                r.failures
                    .iter()
                    .map(ToString::to_string)
                    .collect::<Vec<_>>()
                    .join("; ")
            ));
        }
    }
    assert!(failed.is_empty(), "{failed:#?}");
    // The bounds themselves: overcurrent within 2 PWM periods.
    for r in rows.iter().filter(|r| r.fault.starts_with("overcurrent")) {
        assert!(r.detection.unwrap() <= 2.0 * 2e-4 + 1e-12, "{}", r.fault);
    }
}
