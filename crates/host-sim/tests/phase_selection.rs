//! Three low-side shunts at high modulation. With a board profile the
//! simulated board rings every shunt reading whose low side conducted less
//! than the board's T_noise + T_rise before the sample (3 A at the edge,
//! decaying to zero: `SimulatedBoard::apply`), and the drive either reads
//! all three phases (the readings ring, the sum check trips) or selects the
//! two with the widest windows and reconstructs the third
//! (`CurrentSensing::Selected`, what the board profiles ship).

use closed_loop::board::HostBoard;
use closed_loop::run::{Hook, run};
use erl_core::{CurrentSensing, Drive, Fault, FaultKind, VoltageLimit};
use host_sim::scenario::Scenario;

/// `name` on the STEVAL-IPM15B at 390 V (the board allows 125–400 V):
/// ringing on, phase selection over its 4.5 % window, full duty range.
fn on_the_ipm15b(name: &str) -> Scenario {
    // At rated flux (field weakening off): 100 rad/s with 10 N·m then needs
    // the whole circle, and the sensing is tested at the hexagon's edge for
    // as long as the scenario gives (the weakener would keep 8 % reserve).
    let set = [
        ("board".to_string(), "steval-ipm15b".to_string()),
        ("plant.dc_link.u_dc".to_string(), "390".to_string()),
        (
            "controller.field_weakening.kind".to_string(),
            "\"off\"".to_string(),
        ),
    ];
    let sc = Scenario::load(name, &set).unwrap_or_else(|e| panic!("{e}"));
    assert!(matches!(
        sc.case.drive.sensing,
        CurrentSensing::Selected { min_window } if (min_window - 0.045).abs() < 1e-6
    ));
    assert_eq!(sc.case.drive.svm.duty_max, 1.0);
    sc
}

/// What the drive measured against what the plant carried, sample by
/// sample, while the inverter switched.
#[derive(Default, Debug)]
struct Watch {
    plant_at_last_sample: Option<[f64; 3]>,
    /// The largest |measured − plant| phase current (A), and when (s).
    max_error: f64,
    at: f64,
    /// Samples with some phase more than 0.05 A off.
    off: usize,
    /// Samples compared (inverter on).
    samples: usize,
    /// The largest duty the drive output.
    max_duty: f64,
    /// Samples in which at least one phase's reading rang.
    rung: usize,
}

impl Hook for Watch {
    fn before_step(&mut self, _k: usize, t: f64, b: &mut HostBoard, d: &mut Drive) {
        // The telemetry is the last step's, measured from the plant as it
        // was at that sample.
        let tel = d.telemetry();
        if let Some(p) = self.plant_at_last_sample
            && d.mode().is_powered()
        {
            let mut worst = 0.0f64;
            for ((&m, &i), &d) in tel.i_abc.iter().zip(&p).zip(&tel.duties) {
                worst = worst.max((m as f64 - i).abs());
                self.max_duty = self.max_duty.max(d as f64);
            }
            if worst > self.max_error {
                self.max_error = worst;
                self.at = t;
            }
            self.off += (worst > 0.05) as usize;
            self.samples += 1;
        }
        if let (Some(r), Some(dl)) = (b.ringing, b.last_period)
            && dl.iter().any(|&x| r.error(x) != 0.0)
        {
            self.rung += 1;
        }
        self.plant_at_last_sample = Some(b.plant.phase_currents());
    }
}

fn watch(sc: &Scenario) -> (Watch, Option<Fault>) {
    let mut w = Watch::default();
    let out = run(&sc.case, &mut w, &mut (), &mut ()).expect("the case runs");
    eprintln!("{w:?} fault {:?}", out.fault);
    (w, out.fault)
}

#[test]
fn at_full_duty_the_selection_never_reads_a_ringing_shunt() {
    let (w, fault) = watch(&on_the_ipm15b("speed-steps"));
    assert_eq!(fault, None);
    // Up to the hexagon's edge (the d-priority circle touches it): a leg
    // at 99.9 % duty, and 700 of the 6499 samples with a ringing phase.
    assert!(w.max_duty > 0.999, "{w:?}");
    assert!(w.rung >= 600, "{w:?}");
    // Within 0.05 A (five codes) of the plant except where a sampled
    // phase's window was short in the period before or after the sample,
    // which only a jump of the voltage vector (the speed steps' reversal
    // of i_sq*) makes: 23 samples held at their last value, 0.31 A off at
    // worst (one period's change of the current), never the ringing's 3 A.
    assert!(w.off <= 40, "{w:?}");
    assert!(w.max_error < 0.5, "{w:?}");
}

#[test]
fn three_fixed_shunts_read_the_ringing_and_trip_the_sum_check() {
    let mut sc = on_the_ipm15b("speed-steps");
    sc.case.drive.sensing = CurrentSensing::ThreePhase;
    let (_, fault) = watch(&sc);
    // 4.4 ms into the 100 rad/s step (at 0.05 s), the leg near full duty
    // reads 3 A off: the phase sum is 2.98 A against the 2 A limit.
    let f = fault.expect("the sum check trips");
    assert_eq!(f.kind, FaultKind::CurrentSum);
    let t = f.t.nanos() as f64 * 1e-9;
    assert!((0.050..0.06).contains(&t), "{f:?}");
    assert!(f.value.abs() > 2.5 && f.value.abs() < 3.01, "{f:?}");
    // Without the sum check the ringing reaches the current loop: 3 A of
    // measurement error, and about 900 of the 6499 samples more than
    // 0.05 A off (23 with the selection, above).
    sc.case.drive.limits.i_sum_max = 100.0;
    let (w, _) = watch(&sc);
    assert!(w.max_error > 2.9, "{w:?}");
    assert!(w.off > 500, "{w:?}");
}

#[test]
fn beyond_the_circle_to_the_hexagon_the_selection_holds_where_no_pair_is_valid() {
    // The hexagon limit only: the voltage reaches the vertices, where two
    // legs are near full duty and no pair has a valid window.
    let mut sc = on_the_ipm15b("speed-steps");
    sc.case.drive.voltage_limit = VoltageLimit::Hexagon;
    let (w, fault) = watch(&sc);
    assert_eq!(fault, None);
    assert_eq!(w.max_duty, 1.0, "{w:?}");
    // 29 samples off by more than 0.05 A (a held phase: up to one period's
    // change, 1.5 A in the full-voltage reversal), the rest within five
    // codes; three fixed shunts trip on the first step as above.
    assert!(w.off <= 40, "{w:?}");
    assert!(w.max_error < 1.6, "{w:?}");
    sc.case.drive.sensing = CurrentSensing::ThreePhase;
    let (_, fault) = watch(&sc);
    assert_eq!(fault.map(|f| f.kind), Some(FaultKind::CurrentSum));
}

#[test]
fn position_square_on_the_board_never_reads_a_ringing_shunt() {
    let (w, fault) = watch(&on_the_ipm15b("position-square"));
    assert_eq!(fault, None);
    assert!(w.max_duty > 0.999, "{w:?}");
    // 39 of 9999 samples held in the reversals (0.32 A at worst), the rest
    // within 0.05 A.
    assert!(w.off <= 50 && w.max_error < 0.35, "{w:?}");
}
