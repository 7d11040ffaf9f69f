//! Input that reaches host-sim from a file or the command line: refused
//! with `error: <file>: <key path>: <reason>` and exit status 2, or run —
//! never a panic. Events are checked as the run applies them (cumulatively,
//! in time order), and the host holds any number of events and steps.

use std::path::PathBuf;
use std::process::Command;

use host_sim::scenario::Scenario;
use host_sim::sim::run_drive;

/// A scenario file in the test's own temporary folder.
fn write(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("host-sim-input-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// `host-sim` with `args`: (exit status, stderr).
fn host_sim(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A short speed-steps run with `extra` appended.
fn short(extra: &str) -> String {
    format!(
        "name = \"t\"\nextends = \"speed-steps\"\nduration = 0.1\n\
         [reference]\nsteps = [[0.0, 0.0], [0.01, 50.0]]\n[load]\nsteps = [[0.0, 0.0]]\n{extra}"
    )
}

const TWO_EVENTS: &str = "[[events]]\nat = 0.02\nmachine_scale = { l_m = 1.05 }\n\
                          [[events]]\nat = 0.04\nmachine_scale = { l_m = 1.05 }\n";

#[test]
fn two_events_valid_alone_are_refused_together_naming_the_second() {
    // L_m = 0.16 H on L_s = L_r = 0.17 H: ×1.05 gives 0.168 H (valid),
    // ×1.05² gives 0.1764 H > √(L_s·L_r).
    let path = write("two-events.toml", &short(TWO_EVENTS));
    let e = Scenario::load(path.to_str().unwrap(), &[]).unwrap_err();
    assert_eq!(e.key, "events[1].machine_scale.l_m", "{e}");
    assert!(e.reason.contains("cumulatively"), "{e}");
    assert!(e.reason.contains("0.1764"), "{e}");
    let (code, stderr) = host_sim(&["run", path.to_str().unwrap(), "--out", "/dev/null/x"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.starts_with(&format!(
            "error: {}: events[1].machine_scale.l_m: ",
            path.display()
        )),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");

    // One of them alone runs.
    let one = "[[events]]\nat = 0.02\nmachine_scale = { l_m = 1.05 }\n";
    let sc = Scenario::load(write("one-event.toml", &short(one)).to_str().unwrap(), &[]).unwrap();
    assert!((sc.case.events[0].machine.l_m - 0.168).abs() < 1e-12);
}

#[test]
fn events_apply_in_time_order_whatever_the_file_order() {
    // Written late first: the patch at 0.02 s sets R_r, the scale at
    // 0.04 s multiplies that value.
    let text = short(
        "[[events]]\nat = 0.04\nmachine_scale = { r_r = 2.0 }\n\
         [[events]]\nat = 0.02\nmachine = { r_r = 1.0 }\n",
    );
    let sc = Scenario::load(write("order.toml", &text).to_str().unwrap(), &[]).unwrap();
    let ev = &sc.case.events;
    assert_eq!((ev[0].at, ev[1].at), (0.02, 0.04));
    assert_eq!((ev[0].machine.r_r, ev[1].machine.r_r), (1.0, 2.0));
}

#[test]
fn three_hundred_events_run_on_the_host() {
    // A slow thermal drift of R_r: +0.1 % every 0.3 ms.
    let mut text = short("");
    for k in 0..300 {
        text.push_str(&format!(
            "[[events]]\nat = {}\nmachine_scale = {{ r_r = 1.001 }}\n",
            0.0003 * k as f64
        ));
    }
    let path = write("drift.toml", &text);
    let sc = Scenario::load(path.to_str().unwrap(), &[]).unwrap();
    assert_eq!(sc.case.events.len(), 300);
    let r_r = sc.case.events[299].machine.r_r;
    let expected = 1.84 * 1.001f64.powi(300);
    assert!((r_r / expected - 1.0).abs() < 1e-12, "{r_r} vs {expected}");
    let run = run_drive(&sc).unwrap();
    assert_eq!(run.rows.len(), 500);
    assert!(run.fault.is_none(), "{:?}", run.fault);
    // Tracking the 50 rad/s step through the drift.
    let last = run.rows.last().unwrap();
    assert!((last.speed - 50.0).abs() < 1.0, "{}", last.speed);
    // The QEMU image's fixed-capacity case refuses it, naming the limit.
    let e = sc.case.to_fixed().unwrap_err();
    assert_eq!(
        e.to_string(),
        "events: 300 entries, this target holds at most 16"
    );
}

#[test]
fn four_hundred_reference_steps_run_on_the_host() {
    let steps: Vec<String> = (0..400)
        .map(|k| {
            format!(
                "[{}, {}]",
                0.00025 * k as f64,
                if k % 2 == 0 { 20.0 } else { 30.0 }
            )
        })
        .collect();
    let text = format!(
        "name = \"t\"\nextends = \"speed-steps\"\nduration = 0.1\n\
         [reference]\nsteps = [{}]\n[load]\nsteps = [[0.0, 0.0]]\n",
        steps.join(", ")
    );
    let path = write("steps.toml", &text);
    let sc = Scenario::load(path.to_str().unwrap(), &[]).unwrap();
    assert_eq!(sc.case.reference.len(), 400);
    let run = run_drive(&sc).unwrap();
    assert!(run.fault.is_none());
    // The reference the drive saw follows the file's steps.
    assert_eq!(run.rows[1].speed_ref, 20.0);
    assert_eq!(run.rows[2].speed_ref, 30.0);
    let (code, stderr) = host_sim(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        path.with_extension("out").to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
}

#[test]
fn bad_files_exit_with_status_2_naming_file_key_and_reason() {
    let cases: [(&str, String, &str); 5] = [
        (
            "unknown.toml",
            short("[controller.speed]\nk_omgea = -1000.0\n"),
            "controller.speed.k_omgea: unknown field `k_omgea`",
        ),
        (
            "nan.toml",
            short("[controller.speed.reaching]\nlaw = \"erl\"\nk = nan\n"),
            "controller.speed.reaching.k: NaN must be",
        ),
        (
            "type.toml",
            short("[plant.machine]\nr_s = \"low\"\n"),
            "plant.machine.r_s: invalid type",
        ),
        (
            "ideal.toml",
            short(
                "[sampling]\nmode = \"ideal\"\nt_s = 2e-5\n[controller]\nencoder_counts_per_rev = 4096\n",
            ),
            "controller.encoder_counts_per_rev: the ideal sampling mode fixes it",
        ),
        (
            "event-at.toml",
            short("[[events]]\nat = 5.0\nmachine = { r_r = 2.0 }\n"),
            "events[0].at: 5: must be in [0, duration]",
        ),
    ];
    for (name, text, expected) in cases {
        let path = write(name, &text);
        let (code, stderr) = host_sim(&["run", path.to_str().unwrap()]);
        assert_eq!(code, 2, "{name}: {stderr}");
        let want = format!("error: {}: {expected}", path.display());
        assert!(stderr.starts_with(&want), "{name}: {stderr}\nwanted {want}");
    }
    // Syntax errors and missing files name the file.
    let path = write("syntax.toml", "name = \n");
    let (code, stderr) = host_sim(&["run", path.to_str().unwrap()]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.starts_with(&format!("error: {}: ", path.display())),
        "{stderr}"
    );
    let (code, stderr) = host_sim(&["run", "no-such-scenario.toml"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.starts_with("error: no-such-scenario.toml: not a built-in"),
        "{stderr}"
    );
    // A bad --set names its key, as the bad-value test's mutations do.
    let (code, stderr) = host_sim(&[
        "run",
        "speed-steps",
        "--set",
        "controller.limits.omega_max=-1",
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.starts_with("error: speed-steps: controller.limits.omega_max: "),
        "{stderr}"
    );
    // A run that would not fit in memory is refused before it starts.
    let e = Scenario::load(
        "speed-steps",
        &[
            ("duration".into(), "1e4".into()),
            ("sampling.t_s".into(), "1e-6".into()),
        ],
    )
    .unwrap_err();
    assert_eq!(e.key, "duration", "{e}");
    assert!(e.reason.contains("at most 1e7"), "{e}");
    let (code, stderr) = host_sim(&["compare", "speed-steps", "--variants", "smc-typo"]);
    assert_eq!(code, 2, "{stderr}");
}
