//! What `commission` writes: `commission.json` always; on success
//! `motor.toml`, `drive.toml` and a figure per stage. A stopped sequence
//! writes its error and the signals' figure, and no file a run could use.

use std::path::Path;

use erl_core::commission::Stage;
use erl_core::commission::sequence::Commissioned;
use erl_core::drive::InverterCompensation;

use super::report::Report;
use super::{Run, Sample};
use crate::plot::{Panel, Series, render};
use crate::scenario::Scenario;

fn write(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Writes the files of `run` into `dir` (created).
pub fn write_all(sc: &Scenario, run: &Run, rep: &Report, dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for stale in ["motor.toml", "drive.toml"] {
        let p = dir.join(stale);
        if p.exists() {
            std::fs::remove_file(&p).map_err(|e| format!("{}: {e}", p.display()))?;
        }
    }
    let json = serde_json::to_string_pretty(rep).map_err(|e| e.to_string())?;
    write(&dir.join("commission.json"), &json)?;
    figures(sc, run, dir)?;
    if let Ok(c) = &run.outcome {
        write(&dir.join("motor.toml"), &motor_toml(sc, run, c)?)?;
        write(&dir.join("drive.toml"), &drive_toml(sc, run, c)?)?;
    }
    Ok(())
}

fn nameplate_table(run: &Run) -> toml::Table {
    let n = &run.nameplate;
    let mut t = toml::Table::new();
    for (k, v) in [
        ("power", n.power),
        ("voltage", n.voltage),
        ("current", n.current),
        ("frequency", n.frequency),
        ("speed", n.speed),
    ] {
        t.insert(k.into(), toml::Value::Float(f64::from(v)));
    }
    t
}

fn motor_table(c: &Commissioned) -> toml::Table {
    let m = &c.motor;
    let mut t = toml::Table::new();
    for (k, v) in [
        ("r_s", m.r_s),
        ("r_r", m.r_r),
        ("l_s", m.l_s),
        ("l_r", m.l_r),
        ("l_m", m.l_m),
        ("j", m.j),
        ("f_v", m.f_v),
        ("psi_r_ref", m.psi_r_ref),
    ] {
        t.insert(k.into(), toml::Value::Float(f64::from(v)));
    }
    t.insert("n_p".into(), toml::Value::Integer(i64::from(m.n_p)));
    t
}

/// `motor.toml`: the identified `[controller.motor]` and the nameplate.
fn motor_toml(sc: &Scenario, run: &Run, c: &Commissioned) -> Result<String, String> {
    let mut controller = toml::Table::new();
    controller.insert("motor".into(), toml::Value::Table(motor_table(c)));
    let mut top = toml::Table::new();
    top.insert("nameplate".into(), toml::Value::Table(nameplate_table(run)));
    top.insert("controller".into(), toml::Value::Table(controller));
    Ok(format!(
        "# The motor identified by `host-sim commission {}`, in the inverse-Γ form the\n\
         # controller uses (l_m = l_r = L_M, l_s = L_σ + L_M, r_r = R_R); psi_r_ref is\n\
         # the designed rotor-flux reference.\n{}",
        sc.source,
        toml::to_string(&top).map_err(|e| e.to_string())?
    ))
}

/// `drive.toml`: the input with its `[controller]` motor and gains
/// replaced: the identified motor, `gains = "designed"` with the nameplate
/// and the board's current limit, and the identified inverter error fed
/// forward. The board keys of the input's `[controller]` (limits, encoder
/// counts, voltage circle) and its laws stay.
fn drive_toml(sc: &Scenario, run: &Run, c: &Commissioned) -> Result<String, String> {
    let tree = drive_tree(sc, run, c);
    let s = &c.design.settings;
    let header = format!(
        "# Written by `host-sim commission {src}`: the input scenario with its controller's\n\
         # motor and gains replaced by the identified motor and gains = \"designed\"\n\
         # (erl_core::design from that motor, the nameplate and this board). Run it with\n\
         # `host-sim run <this file>`; a file that `extends` it and sets [reference] and\n\
         # [load] runs other references on the same plant and drive.\n\
         # The designed gains: k_omega = {ko:.4} 1/s, beta = {be:.4}, lambda = {la:.4} 1/s,\n\
         # i_sq_max = {iq:.4} A, current k_d = {kd:.4} V, observer {ob:.1} rad/s.\n",
        src = sc.source,
        ko = s.speed.k_omega,
        be = s.speed.reaching.k,
        la = s.position.lambda,
        iq = s.speed.i_sq_max,
        kd = s.current_speed.reaching_d.k,
        ob = s.observer.bandwidth,
    );
    Ok(header + &toml::to_string(&tree).map_err(|e| e.to_string())?)
}

/// The value tree of `drive.toml` (see [`write_all`]): the input's tree with
/// its controller's motor and gains replaced.
pub fn drive_tree(sc: &Scenario, run: &Run, c: &Commissioned) -> toml::Table {
    let mut tree = sc.tree.clone();
    tree.remove("extends");
    tree.remove("commission");
    let name = format!("{}-commissioned", sc.meta.name);
    tree.insert("name".into(), toml::Value::String(name));
    let mut ctl = match tree.remove("controller") {
        Some(toml::Value::Table(t)) => t,
        _ => toml::Table::new(),
    };
    for k in [
        "motor",
        "speed",
        "position",
        "current_speed",
        "current_position",
        "observer",
        "gains",
        "design",
        "inverter_compensation",
    ] {
        ctl.remove(k);
    }
    ctl.insert("gains".into(), toml::Value::String("designed".into()));
    // The nameplate is the file's [nameplate]; the design adds the board's
    // continuous current limit.
    tree.insert("nameplate".into(), toml::Value::Table(nameplate_table(run)));
    let mut design = toml::Table::new();
    design.insert(
        "i_max".into(),
        toml::Value::Float(f64::from(run.board.i_max)),
    );
    ctl.insert("design".into(), toml::Value::Table(design));
    ctl.insert("motor".into(), toml::Value::Table(motor_table(c)));
    if let InverterCompensation::PhaseError { volts, i_0 } = c.design.settings.inverter_compensation
    {
        let mut comp = toml::Table::new();
        comp.insert("volts".into(), toml::Value::Float(f64::from(volts)));
        comp.insert("i_0".into(), toml::Value::Float(f64::from(i_0)));
        ctl.insert("inverter_compensation".into(), toml::Value::Table(comp));
    }
    // The measured magnetizing curve, which the flux model and the
    // weakener run on.
    let curve = &c.design.settings.flux.curve;
    if curve.points > 0 {
        let list = |v: &mut dyn Iterator<Item = f32>| {
            toml::Value::Array(v.map(|x| toml::Value::Float(f64::from(x))).collect())
        };
        let mut t = toml::Table::new();
        t.insert("i".into(), list(&mut curve.pairs().map(|p| p.0)));
        t.insert("psi".into(), list(&mut curve.pairs().map(|p| p.1)));
        let flux = ctl
            .entry("flux")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let Some(f) = flux.as_table_mut() {
            f.insert("curve".into(), toml::Value::Table(t));
        }
    }
    tree.insert("controller".into(), toml::Value::Table(ctl));
    tree
}

fn stage_rows(run: &Run, stages: &[Stage]) -> Vec<Sample> {
    run.samples
        .iter()
        .filter(|s| stages.contains(&s.stage))
        .copied()
        .collect()
}

fn line(label: &str, k: usize, points: Vec<(f64, f64)>) -> Series {
    Series::line(label, k, points)
}

fn panel(title: &str, y: &str, series: Vec<Series>) -> Panel {
    Panel::new(title, y, series)
}

fn figures(sc: &Scenario, run: &Run, dir: &Path) -> Result<(), String> {
    let name = &sc.meta.name;
    let st = stage_rows(run, &[Stage::DcLevels, Stage::Inductance]);
    if !st.is_empty() {
        let i =
            |k: usize, l: &str| line(l, k, st.iter().map(|s| (s.t, s.i_abc[k].into())).collect());
        render(
            &dir.join("standstill.png"),
            &format!("{name}: standstill, DC levels along phase a and the injection"),
            "t (s)",
            &[
                panel(
                    "measured phase currents",
                    "A",
                    vec![i(0, "i_a"), i(1, "i_b"), i(2, "i_c")],
                ),
                panel(
                    "phase a voltage (from the duties)",
                    "V",
                    vec![line(
                        "v_a",
                        0,
                        st.iter().map(|s| (s.t, s.v_a.into())).collect(),
                    )],
                ),
            ],
        )?;
    }
    if let Ok(c) = &run.outcome {
        curve_figure(sc, c, &dir.join("magnetizing-curve.png"))?;
    }
    let en = stage_rows(run, &[Stage::Encoder]);
    if !en.is_empty() {
        render(
            &dir.join("encoder.png"),
            &format!("{name}: encoder check, the field turned at a tenth of rated frequency"),
            "t (s)",
            &[
                panel(
                    "speed",
                    "rad/s",
                    vec![
                        line("plant", 0, en.iter().map(|s| (s.t, s.speed)).collect()),
                        line(
                            "from the encoder",
                            1,
                            en.iter().map(|s| (s.t, s.omega_est.into())).collect(),
                        ),
                    ],
                ),
                panel(
                    "measured phase currents",
                    "A",
                    (0..3)
                        .map(|k| {
                            line(
                                ["i_a", "i_b", "i_c"][k],
                                k,
                                en.iter().map(|s| (s.t, s.i_abc[k].into())).collect(),
                            )
                        })
                        .collect(),
                ),
            ],
        )?;
    }
    let me = stage_rows(run, &[Stage::Mechanics]);
    if !me.is_empty() {
        render(
            &dir.join("mechanics.png"),
            &format!("{name}: mechanics, speed-controlled holds and ramps"),
            "t (s)",
            &[
                panel(
                    "speed",
                    "rad/s",
                    vec![
                        line(
                            "reference",
                            6,
                            me.iter().map(|s| (s.t, s.speed_ref.into())).collect(),
                        ),
                        line("plant", 0, me.iter().map(|s| (s.t, s.speed)).collect()),
                    ],
                ),
                panel(
                    "torque estimate",
                    "N·m",
                    vec![line(
                        "T_e",
                        1,
                        me.iter().map(|s| (s.t, s.t_e_est.into())).collect(),
                    )],
                ),
            ],
        )?;
    }
    Ok(())
}

/// The identified magnetizing curve ψ_M(i), its rated point and secant,
/// and the plant's DC curve in the same inverse-Γ terms (L_m²/L_r·i with
/// the saturated L_m).
fn curve_figure(sc: &Scenario, c: &Commissioned, path: &Path) -> Result<(), String> {
    let s = &c.standstill;
    let id: Vec<(f64, f64)> = std::iter::once((0.0, 0.0))
        .chain((0..s.points).map(|k| (s.curve_i[k].into(), s.curve_psi[k].into())))
        .collect();
    let i_top = id.last().map_or(1.0, |p| p.0);
    let rf = &c.rated_flux;
    let secant = vec![(0.0, 0.0), (i_top, f64::from(rf.l_m) * i_top)];
    let m = sc.case.plant.machine;
    let l_lr = m.l_r - m.l_m;
    let truth: Vec<(f64, f64)> = (0..=100)
        .filter_map(|k| {
            let psi_m = 2.0 * f64::from(rf.psi_m) * k as f64 / 100.0;
            let l = match m.saturation {
                Some(sat) => sat.secant(m.l_m, psi_m),
                None => m.l_m,
            };
            let i = psi_m / l;
            (i <= i_top).then_some((i, l * l / (l + l_lr) * i))
        })
        .collect();
    render(
        path,
        &format!(
            "{}: magnetizing curve; rated point ψ_M = {:.4} Wb at {:.3} A, L_M = {:.2} mH",
            sc.meta.name,
            rf.psi_m,
            rf.i_m,
            1e3 * rf.l_m
        ),
        "i (A)",
        &[panel(
            "main flux ψ_M against the magnetizing current",
            "Wb",
            vec![
                line("identified", 0, id),
                line("plant", 7, truth),
                line("secant at the rated point", 1, secant),
            ],
        )],
    )
}
