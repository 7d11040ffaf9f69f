//! The mechanical stage with the shipped drive in speed mode against the
//! plant (the paper's motor; J and f_v of the plant unknown to the stage).

use closed_loop::board::HostBoard;
use closed_loop::run::{Hook, run};
use erl_core::Drive;
use erl_core::commission::IdError;
use erl_core::commission::mechanics::{
    Mechanics, MechanicsOutput, MechanicsResult, MechanicsSettings,
};
use host_sim::scenario::Scenario;

struct Stage {
    mech: Mechanics,
    out: Option<Result<MechanicsResult, IdError>>,
}

impl Hook for Stage {
    fn before_step(&mut self, _k: usize, _t: f64, _b: &mut HostBoard, drive: &mut Drive) {
        if self.out.is_some() {
            let _ = drive.set_speed_reference(Default::default());
            return;
        }
        let tel = drive.telemetry();
        match self.mech.step(tel.omega, tel.t_e_est) {
            Ok(MechanicsOutput::Reference(r)) => drive.set_speed_reference(r).unwrap(),
            Ok(MechanicsOutput::Done(r)) => self.out = Some(Ok(r)),
            Err(e) => self.out = Some(Err(e)),
        }
    }
}

fn identify(j: f64, f_v: f64) -> MechanicsResult {
    let set: Vec<(String, String)> = [
        ("duration", "40"),
        ("load.steps", "[[0.0, 0.0]]"),
        ("plant.mechanics.j", &j.to_string()),
        ("plant.mechanics.f_v", &f_v.to_string()),
    ]
    .iter()
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .collect();
    let sc = Scenario::load("speed-steps", &set).unwrap_or_else(|e| panic!("{e}"));
    let plan = MechanicsSettings {
        t_s: sc.case.t_s as f32,
        omega: [37.0, 74.0],
        t_max: 20.0,
        accel: 50.0,
        pairs: 3,
        timeout: 40.0,
    }
    .try_build()
    .unwrap();
    let mut stage = Stage {
        mech: Mechanics::new(plan),
        out: None,
    };
    let outcome = run(&sc.case, &mut stage, &mut (), &mut ()).unwrap();
    assert!(outcome.fault.is_none(), "{:?}", outcome.fault);
    stage
        .out
        .expect("the stage did not finish")
        .unwrap_or_else(|e| panic!("{e} ({})", e.value))
}

#[test]
fn inertia_and_friction_of_the_paper_motor() {
    let r = identify(0.0154, 0.002);
    eprintln!("{r:?}");
    assert!((r.j / 0.0154 - 1.0).abs() < 0.05, "{r:?}");
    assert!((r.f_v - 0.002).abs() < 0.001, "{r:?}");
}

#[test]
fn five_times_the_inertia_and_more_friction() {
    let r = identify(0.077, 0.01);
    eprintln!("{r:?}");
    assert!((r.j / 0.077 - 1.0).abs() < 0.05, "{r:?}");
    assert!((r.f_v / 0.01 - 1.0).abs() < 0.2, "{r:?}");
}
