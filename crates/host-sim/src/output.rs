//! Writing a run: `<name>.csv`, `<name>.png`, `metrics.json`.

use std::fs;
use std::io::{BufWriter, Write};
use std::path::Path;

use crate::metrics::Metrics;
use crate::plot::{PALETTE, Panel, render, series};
use crate::scenario::ReferenceKind;
use crate::sim::{COLUMNS, DOL_COLUMNS, DriveRun, Row};

/// Writes the CSV of a drive run.
pub fn write_csv(path: &Path, rows: &[Row]) -> Result<(), String> {
    let file = fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut w = BufWriter::new(file);
    let io = |e: std::io::Error| format!("{}: {e}", path.display());
    writeln!(w, "{}", COLUMNS.join(",")).map_err(io)?;
    for r in rows {
        let v = r.values();
        let mut line = String::with_capacity(400);
        for (k, x) in v.iter().enumerate() {
            if k > 0 {
                line.push(',');
            }
            if matches!(COLUMNS[k], "mode" | "r_r_gate") {
                line.push_str(&format!("{}", *x as u8));
            } else {
                line.push_str(&format!("{x:.7e}"));
            }
        }
        writeln!(w, "{line}").map_err(io)?;
    }
    w.flush().map_err(io)
}

/// Writes the CSV of the `dol` run.
pub fn write_dol_csv(path: &Path, rows: &[[f64; 13]]) -> Result<(), String> {
    let file = fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut w = BufWriter::new(file);
    let io = |e: std::io::Error| format!("{}: {e}", path.display());
    writeln!(w, "{}", DOL_COLUMNS.join(",")).map_err(io)?;
    for r in rows {
        let line: Vec<String> = r.iter().map(|x| format!("{x:.7e}")).collect();
        writeln!(w, "{}", line.join(",")).map_err(io)?;
    }
    w.flush().map_err(io)
}

/// Writes `metrics.json`.
pub fn write_metrics(path: &Path, m: &Metrics) -> Result<(), String> {
    let text = serde_json::to_string_pretty(m).map_err(|e| e.to_string())?;
    fs::write(path, text + "\n").map_err(|e| format!("{}: {e}", path.display()))
}

/// The figure of a drive run, like the paper's: speed or position with its
/// reference, torque and load, d/q currents, rotor flux, phase currents and
/// the sliding variables.
pub fn drive_figure(path: &Path, title: &str, run: &DriveRun) -> Result<(), String> {
    let rows = &run.rows;
    let [c0, c1, c2, c3, c4, ..] = PALETTE;
    let first = match run.kind {
        ReferenceKind::Speed => Panel {
            title: "Speed".into(),
            y_label: "Ω [rad/s]".into(),
            series: vec![
                series(rows, "Ω* reference", c1, |r| (r.t, r.speed_ref)),
                series(rows, "Ω", c0, |r| (r.t, r.speed)),
            ],
        },
        ReferenceKind::Position => Panel {
            title: "Position".into(),
            y_label: "θ [deg]".into(),
            series: vec![
                series(rows, "θ* reference", c1, |r| (r.t, r.pos_ref.to_degrees())),
                series(rows, "θ", c0, |r| (r.t, r.pos.to_degrees())),
            ],
        },
    };
    let panels = vec![
        first,
        Panel {
            title: "Torque".into(),
            y_label: "T [N·m]".into(),
            series: vec![
                series(rows, "T_e", c0, |r| (r.t, r.torque)),
                series(rows, "T_L load", c1, |r| (r.t, r.load_torque)),
            ],
        },
        Panel {
            title: "Stator current in the controller's frame".into(),
            y_label: "i [A]".into(),
            series: vec![
                series(rows, "i_sd", c0, |r| (r.t, r.i_sd)),
                series(rows, "i_sd*", c1, |r| (r.t, r.i_sd_ref)),
                series(rows, "i_sq", c2, |r| (r.t, r.i_sq)),
                series(rows, "i_sq*", c3, |r| (r.t, r.i_sq_ref)),
            ],
        },
        Panel {
            title: "Rotor flux: plant ψ_rd in the controller's frame, and the estimate".into(),
            y_label: "ψ [Wb]".into(),
            series: vec![
                series(rows, "ψ_rd", c0, |r| (r.t, r.flux_rd)),
                series(rows, "ψ̂_rd estimate", c1, |r| (r.t, r.flux_est)),
            ],
        },
        Panel {
            title: "Orientation error: plant ψ_rq in the controller's frame".into(),
            y_label: "ψ_rq [Wb]".into(),
            series: vec![series(rows, "ψ_rq", c2, |r| (r.t, r.flux_rq))],
        },
        Panel {
            title: "Phase currents".into(),
            y_label: "i [A]".into(),
            series: vec![
                series(rows, "i_a", c0, |r| (r.t, r.i_abc[0])),
                series(rows, "i_b", c1, |r| (r.t, r.i_abc[1])),
                series(rows, "i_c", c2, |r| (r.t, r.i_abc[2])),
            ],
        },
        Panel {
            title: "Sliding variables".into(),
            y_label: "S".into(),
            series: vec![
                match run.kind {
                    ReferenceKind::Speed => series(rows, "S_Ω [rad/s]", c0, |r| (r.t, r.s_speed)),
                    ReferenceKind::Position => series(rows, "S_θ [rad/s]", c0, |r| (r.t, r.s_pos)),
                },
                series(rows, "S_d [A]", c1, |r| (r.t, r.s_d)),
                series(rows, "S_q [A]", c4, |r| (r.t, r.s_q)),
            ],
        },
    ];
    render(path, title, "t [s]", &panels)
}

/// The figure of the `dol` run.
pub fn dol_figure(path: &Path, title: &str, rows: &[[f64; 13]]) -> Result<(), String> {
    let [c0, c1, c2, ..] = PALETTE;
    let panels = vec![
        Panel {
            title: "Speed".into(),
            y_label: "Ω [rad/s]".into(),
            series: vec![series(rows, "Ω", c0, |r| (r[0], r[9]))],
        },
        Panel {
            title: "Torque".into(),
            y_label: "T [N·m]".into(),
            series: vec![
                series(rows, "T_e", c0, |r| (r[0], r[11])),
                series(rows, "T_L load", c1, |r| (r[0], r[12])),
            ],
        },
        Panel {
            title: "Phase currents".into(),
            y_label: "i [A]".into(),
            series: vec![
                series(rows, "i_a", c0, |r| (r[0], r[4])),
                series(rows, "i_b", c1, |r| (r[0], r[5])),
                series(rows, "i_c", c2, |r| (r[0], r[6])),
            ],
        },
        Panel {
            title: "Rotor flux, stationary frame".into(),
            y_label: "ψ_r [Wb]".into(),
            series: vec![
                series(rows, "ψ_rα", c0, |r| (r[0], r[7])),
                series(rows, "ψ_rβ", c1, |r| (r[0], r[8])),
            ],
        },
    ];
    render(path, title, "t [s]", &panels)
}
