//! Recordings as CSV, in host-sim's column names where a column means the
//! same thing, and back into host-sim's rows for its figure and metrics.
//!
//! The columns a board can measure are written; the plant's internal
//! values that only a simulation knows (its rotor flux in the controller's
//! frame, its torque, the sliding variables) are not. On the board,
//! `speed` and `pos` are the drive's measured Ω and θ (host-sim writes the
//! plant's, which the sensors measure), and `load_torque_est` is the
//! observer's T̂_L (host-sim's `load_torque` is the plant's true load).

use std::fs;
use std::io::{BufWriter, Write};
use std::path::Path;

use closed_loop::row::{COLUMNS, Row};
use host_sim::scenario::ReferenceKind;
use host_sim::sim::DriveRun;

use crate::client::Sample;

/// The columns of a recording, in order.
pub const RECORD_COLUMNS: [&str; 20] = [
    "t",
    "speed_ref",
    "speed",
    "pos_ref",
    "pos",
    "i_sd_ref",
    "i_sd",
    "i_sq_ref",
    "i_sq",
    "i_a",
    "i_b",
    "i_c",
    "flux_est",
    "u_sd",
    "u_sq",
    "u_dc",
    "mode",
    "load_torque_est",
    "r_r_est",
    "r_r_gate",
];

fn values(s: &Sample) -> [f64; 20] {
    [
        s.t,
        s.omega_ref,
        s.omega,
        s.theta_ref,
        s.theta,
        s.i_sd_ref,
        s.i_sd,
        s.i_sq_ref,
        s.i_sq,
        s.i_abc[0],
        s.i_abc[1],
        s.i_abc[2],
        s.flux_est,
        s.u_sd,
        s.u_sq,
        s.u_dc,
        s.mode as f64,
        s.t_l_est,
        s.r_r_est,
        s.r_r_gate,
    ]
}

/// Writes `samples` to `path`.
pub fn write(path: &Path, samples: &[Sample]) -> Result<(), String> {
    let io = |e: std::io::Error| format!("{}: {e}", path.display());
    let mut w = BufWriter::new(fs::File::create(path).map_err(io)?);
    writeln!(w, "{}", RECORD_COLUMNS.join(",")).map_err(io)?;
    for s in samples {
        let mut line = String::with_capacity(300);
        for (k, x) in values(s).iter().enumerate() {
            if k > 0 {
                line.push(',');
            }
            if matches!(RECORD_COLUMNS[k], "mode" | "r_r_gate") && x.is_finite() {
                line.push_str(&format!("{}", *x as u8));
            } else {
                line.push_str(&format!("{x:.7e}"));
            }
        }
        writeln!(w, "{line}").map_err(io)?;
    }
    w.flush().map_err(io)
}

/// A CSV as host-sim's rows: the columns it has by name, the others NaN
/// (mode 0). Reads host-sim's own CSVs as well as recordings.
pub fn read_rows(path: &Path) -> Result<Vec<Row>, String> {
    let text = fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header = lines
        .next()
        .ok_or_else(|| format!("{}: empty file", path.display()))?;
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let index: Vec<Option<usize>> = COLUMNS
        .iter()
        .map(|c| names.iter().position(|n| n == c))
        .collect();
    if index[0].is_none() {
        return Err(format!("{}: no `t` column", path.display()));
    }
    let mut rows = Vec::new();
    for (n, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').collect();
        let mut v = [f64::NAN; COLUMNS.len()];
        for (slot, at) in v.iter_mut().zip(&index) {
            if let Some(i) = at {
                let cell = cells
                    .get(*i)
                    .ok_or_else(|| format!("{}: line {}: too few cells", path.display(), n + 2))?;
                *slot = cell.trim().parse().map_err(|_| {
                    format!(
                        "{}: line {}: column {}: `{cell}` is not a number",
                        path.display(),
                        n + 2,
                        names[*i]
                    )
                })?;
            }
        }
        if v[27].is_nan() {
            v[27] = 0.0;
        }
        // A recording without the adaptation's gate: read as off.
        if v[29].is_nan() {
            v[29] = 1.0;
        }
        rows.push(Row::from_values(&v));
    }
    Ok(rows)
}

/// A CSV as a host-sim run, for its figure: position control if the drive
/// was in position mode for most rows.
pub fn read_run(path: &Path) -> Result<DriveRun, String> {
    let rows = read_rows(path)?;
    let position = rows.iter().filter(|r| r.mode == 4).count();
    let speed = rows.iter().filter(|r| r.mode == 3).count();
    let t_s = match rows.as_slice() {
        [a, b, ..] => b.t - a.t,
        _ => f64::NAN,
    };
    Ok(DriveRun {
        rows,
        fault: None,
        t_s,
        kind: if position > speed {
            ReferenceKind::Position
        } else {
            ReferenceKind::Speed
        },
    })
}

/// `plot`: host-sim's drive figure of the CSV at `csv` into `png`.
pub fn plot(csv: &Path, png: &Path) -> Result<(), String> {
    let run = read_run(csv)?;
    let title = csv
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    host_sim::output::drive_figure(png, &format!("{title}: recorded"), &run)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_recording_columns_are_host_sims_names_but_the_observer_estimate() {
        // host-sim's plotting and metrics find a recorded column by name: a
        // renamed column in either list would read back as NaN.
        for c in RECORD_COLUMNS {
            assert!(
                COLUMNS.contains(&c) || c == "load_torque_est",
                "`{c}` is not one of host-sim's columns"
            );
        }
    }

    #[test]
    fn a_recording_reads_back_as_rows() {
        let dir = std::env::temp_dir().join(format!("drive-tool-csv-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.csv");
        let mut s =
            Sample::from_text("T 0.100 3 50.00 100.00 1.0000 4.000 1.250 1.300 1.1500 300.0 0.50")
                .unwrap();
        let mut samples = vec![s];
        s.t = 0.2;
        s.omega = 99.0;
        samples.push(s);
        write(&path, &samples).unwrap();
        let rows = read_rows(&path).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(
            (rows[1].t, rows[1].speed, rows[1].speed_ref),
            (0.2, 99.0, 100.0)
        );
        assert_eq!(rows[0].mode, 3);
        assert!(rows[0].torque.is_nan(), "not measured on a board");
        let run = read_run(&path).unwrap();
        assert!((run.t_s - 0.1).abs() < 1e-12);
        assert_eq!(run.kind, ReferenceKind::Speed);
        fs::write(&path, "t,speed\n0,abc\n").unwrap();
        let e = read_rows(&path).unwrap_err();
        assert!(e.contains("line 2: column speed: `abc`"), "{e}");
        fs::remove_dir_all(&dir).unwrap();
    }
}
