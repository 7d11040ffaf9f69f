//! `watch`: a live dashboard in the terminal — speed and reference,
//! currents, flux, mode, fault, loop load, with plots scrolling in time.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use ratatui::Frame;
use ratatui::layout::{Constraint, Direction, Layout};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Block, Borders, Chart, Dataset, GraphType, Paragraph};

use crate::client::{Client, ClientError, Sample, mode_name};
use crate::feed::{self, Feed};

/// What the dashboard shows.
pub struct Dashboard {
    /// The board's `i` reply.
    pub info: String,
    /// The time span of the plots (s).
    pub window: f64,
    /// Samples within the window, oldest first.
    pub samples: VecDeque<Sample>,
    /// The latched fault (`f` reply body), `None` when clear.
    pub fault: Option<String>,
    /// The `l` reply body.
    pub load: String,
    /// Where samples come from.
    pub feed: Option<Feed>,
    /// Stream records lost and frames rejected.
    pub lost: u64,
    /// Frames that failed their checks.
    pub bad_frames: u64,
    /// The last message (a refused key command, for instance).
    pub message: String,
}

impl Dashboard {
    /// An empty dashboard over `window` seconds.
    pub fn new(info: String, window: f64) -> Self {
        Self {
            info,
            window,
            samples: VecDeque::new(),
            fault: None,
            load: String::new(),
            feed: None,
            lost: 0,
            bad_frames: 0,
            message: String::new(),
        }
    }

    /// Adds samples and drops those older than the window.
    pub fn push(&mut self, new: impl IntoIterator<Item = Sample>) {
        self.samples.extend(new);
        if let Some(last) = self.samples.back().map(|s| s.t) {
            while self
                .samples
                .front()
                .is_some_and(|s| s.t < last - self.window)
            {
                self.samples.pop_front();
            }
        }
    }
}

/// The adaptation gate's name of a sample's code (`None` when the feed
/// does not carry it).
fn gate_name(code: f64) -> Option<&'static str> {
    if !code.is_finite() {
        return None;
    }
    erl_core::adapt::MrasGate::from_code(code as u8).map(erl_core::adapt::MrasGate::name)
}

/// At most this many points per plotted series (the terminal has fewer
/// cells than that anyway).
const MAX_POINTS: usize = 600;

fn points(samples: &VecDeque<Sample>, f: impl Fn(&Sample) -> f64) -> Vec<(f64, f64)> {
    let step = samples.len().div_ceil(MAX_POINTS).max(1);
    samples
        .iter()
        .step_by(step)
        .map(|s| (s.t, f(s)))
        .filter(|p| p.1.is_finite())
        .collect()
}

fn bounds(series: &[&[(f64, f64)]]) -> [f64; 2] {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in series.iter().flat_map(|s| s.iter()) {
        lo = lo.min(p.1);
        hi = hi.max(p.1);
    }
    if !lo.is_finite() {
        return [-1.0, 1.0];
    }
    let pad = ((hi - lo) * 0.1).max(0.05 * hi.abs().max(lo.abs()).max(1e-3));
    [lo - pad, hi + pad]
}

/// A plotted series: its name, colour and points.
type Trace<'a> = (&'a str, Color, &'a [(f64, f64)]);

fn chart<'a>(title: &'a str, x: [f64; 2], series: Vec<Trace<'a>>) -> Chart<'a> {
    let y = bounds(&series.iter().map(|s| s.2).collect::<Vec<_>>());
    let data = series
        .into_iter()
        .map(|(name, color, pts)| {
            Dataset::default()
                .name(name)
                .marker(Marker::Braille)
                .graph_type(GraphType::Line)
                .style(Style::default().fg(color))
                .data(pts)
        })
        .collect();
    Chart::new(data)
        .block(Block::default().borders(Borders::ALL).title(title))
        .x_axis(
            Axis::default()
                .bounds(x)
                .labels(vec![format!("{:.1}", x[0]), format!("{:.1} s", x[1])]),
        )
        .y_axis(
            Axis::default()
                .bounds(y)
                .labels(vec![format!("{:.2}", y[0]), format!("{:.2}", y[1])]),
        )
}

fn value(v: Option<f64>, unit: &str) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:>8.2} {unit}"),
        _ => format!("{:>8} {unit}", "—"),
    }
}

/// Draws the dashboard into `f`.
pub fn draw(f: &mut Frame, d: &Dashboard) {
    let rows = Layout::default()
        .direction(Direction::Vertical)
        .constraints([
            Constraint::Length(5),
            Constraint::Min(6),
            Constraint::Min(6),
            Constraint::Length(1),
        ])
        .split(f.area());
    let last = d.samples.back();
    let mode = last.map_or("—", |s| mode_name(s.mode));
    let fault_style = if d.fault.is_some() {
        Style::default().fg(Color::Red).add_modifier(Modifier::BOLD)
    } else {
        Style::default().fg(Color::Green)
    };
    let feed = match d.feed {
        Some(Feed::Stream { t_s, every }) => format!(
            "stream {:.0} records/s, lost {}, bad frames {}",
            1.0 / (t_s * every as f64),
            d.lost,
            d.bad_frames
        ),
        Some(Feed::Text { hz }) => format!("text telemetry {hz} Hz"),
        None => "no feed".into(),
    };
    let status = vec![
        Line::from(vec![
            Span::styled("mode ", Style::default().add_modifier(Modifier::BOLD)),
            Span::raw(format!("{mode:<12}")),
            Span::styled("fault ", Style::default().add_modifier(Modifier::BOLD)),
            Span::styled(
                format!("{:<16}", d.fault.clone().unwrap_or_else(|| "none".into())),
                fault_style,
            ),
            Span::raw(format!(
                "R̂_r {}{}",
                value(last.map(|s| s.r_r_est), "Ω"),
                last.and_then(|s| gate_name(s.r_r_gate))
                    .map_or(String::new(), |g| format!(" ({g})")),
            )),
        ]),
        Line::from(format!(
            "Ω {}  Ω* {}  i_sd {}  i_sq {}",
            value(last.map(|s| s.omega), "rad/s"),
            value(last.map(|s| s.omega_ref), "rad/s"),
            value(last.map(|s| s.i_sd), "A"),
            value(last.map(|s| s.i_sq), "A"),
        )),
        Line::from(format!(
            "ψ̂ {}  u_dc {}  T̂_L {}  load {}",
            value(last.map(|s| s.flux_est), "Wb"),
            value(last.map(|s| s.u_dc), "V"),
            value(last.map(|s| s.t_l_est), "N·m"),
            if d.load.is_empty() { "—" } else { &d.load },
        )),
    ];
    f.render_widget(
        Paragraph::new(status).block(
            Block::default()
                .borders(Borders::ALL)
                .title(format!(" {} · {feed} ", d.info)),
        ),
        rows[0],
    );
    let t1 = last.map_or(d.window, |s| s.t.max(d.window));
    let x = [t1 - d.window, t1];
    let speed = points(&d.samples, |s| s.omega);
    let speed_ref = points(&d.samples, |s| s.omega_ref);
    f.render_widget(
        chart(
            "Speed [rad/s]",
            x,
            vec![
                ("Ω", Color::Cyan, &speed),
                ("Ω*", Color::Yellow, &speed_ref),
            ],
        ),
        rows[1],
    );
    let lower = Layout::default()
        .direction(Direction::Horizontal)
        .constraints([Constraint::Percentage(60), Constraint::Percentage(40)])
        .split(rows[2]);
    let i_sd = points(&d.samples, |s| s.i_sd);
    let i_sq = points(&d.samples, |s| s.i_sq);
    let i_sq_ref = points(&d.samples, |s| s.i_sq_ref);
    f.render_widget(
        chart(
            "Currents [A]",
            x,
            vec![
                ("i_sd", Color::Cyan, &i_sd),
                ("i_sq", Color::Magenta, &i_sq),
                ("i_sq*", Color::Yellow, &i_sq_ref),
            ],
        ),
        lower[0],
    );
    let flux = points(&d.samples, |s| s.flux_est);
    f.render_widget(
        chart("Flux ψ̂_rd [Wb]", x, vec![("ψ̂", Color::Green, &flux)]),
        lower[1],
    );
    let help = format!(
        " q quit · x stop · c clear fault · s start speed · +/- Ω* ±10 rad/s   {}",
        d.message
    );
    f.render_widget(Paragraph::new(help), rows[3]);
}

/// A key's request, if the key means one.
fn key_request(c: char, d: &Dashboard) -> Option<String> {
    let omega_ref = d.samples.back().map_or(0.0, |s| s.omega_ref);
    match c {
        'x' => Some("x".into()),
        'c' => Some("f clear".into()),
        's' => Some("m speed".into()),
        '+' => Some(format!("r s {}", omega_ref + 10.0)),
        '-' => Some(format!("r s {}", omega_ref - 10.0)),
        _ => None,
    }
}

fn refresh_status(client: &mut Client, d: &mut Dashboard) -> Result<(), ClientError> {
    let f = client.request("f")?;
    d.fault = match f.strip_prefix("ok ").unwrap_or(&f) {
        "none" => None,
        other => Some(other.to_string()),
    };
    d.load = match client.request("l") {
        Ok(l) => l.strip_prefix("ok ").unwrap_or(&l).to_string(),
        Err(ClientError::Refused { reason, .. }) => format!("({reason})"),
        Err(e) => return Err(e),
    };
    Ok(())
}

/// Runs the dashboard in the terminal until `q` or Ctrl-C (which stops the
/// drive first).
pub fn run(
    client: &mut Client,
    every: Option<u16>,
    baud: Option<u32>,
    window: f64,
) -> Result<(), String> {
    use crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
    let info = client.request("i").map_err(|e| e.to_string())?;
    let info = info.strip_prefix("ok ").unwrap_or(&info).to_string();
    let mut d = Dashboard::new(info, window);
    let feed = feed::open(client, every, baud).map_err(|e| e.to_string())?;
    d.feed = Some(feed);
    let mut terminal = ratatui::init();
    let result = (|| -> Result<(), String> {
        let (mut last_k, mut lost) = (None, 0);
        let mut last_status = Instant::now() - Duration::from_secs(10);
        let mut new = Vec::new();
        loop {
            let frame_start = Instant::now();
            while frame_start.elapsed() < Duration::from_millis(50) {
                client.pump().map_err(|e| e.to_string())?;
            }
            if last_status.elapsed() > Duration::from_millis(500) {
                refresh_status(client, &mut d).map_err(|e| e.to_string())?;
                last_status = Instant::now();
            }
            new.clear();
            feed::drain(client, feed, &mut last_k, &mut lost, &mut new);
            d.push(new.drain(..));
            d.lost = lost;
            d.bad_frames = client.counters().bad_frames;
            client.faults.clear();
            terminal.draw(|f| draw(f, &d)).map_err(|e| e.to_string())?;
            while event::poll(Duration::ZERO).map_err(|e| e.to_string())? {
                if let Event::Key(k) = event::read().map_err(|e| e.to_string())? {
                    if k.kind != KeyEventKind::Press {
                        continue;
                    }
                    let ctrl_c =
                        k.modifiers.contains(KeyModifiers::CONTROL) && k.code == KeyCode::Char('c');
                    if ctrl_c {
                        client.request("x").map_err(|e| e.to_string())?;
                        return Ok(());
                    }
                    match k.code {
                        KeyCode::Char('q') | KeyCode::Esc => return Ok(()),
                        KeyCode::Char(c) => {
                            if let Some(req) = key_request(c, &d) {
                                d.message = match client.request(&req) {
                                    Ok(r) => format!("{req}: {r}"),
                                    Err(e) => e.to_string(),
                                };
                            }
                        }
                        _ => {}
                    }
                }
            }
        }
    })();
    ratatui::restore();
    let _ = feed::close(client, feed);
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::Terminal;
    use ratatui::backend::TestBackend;

    fn sample(t: f64) -> Sample {
        let mut s = Sample::from_text("T 0 3 0 100 0 4 1 1 1.2 300 0").unwrap();
        s.t = t;
        s.omega = 100.0 * (1.0 - (-t / 0.1).exp());
        s
    }

    fn screen(d: &Dashboard) -> String {
        let mut term = Terminal::new(TestBackend::new(100, 30)).unwrap();
        term.draw(|f| draw(f, d)).unwrap();
        let buf = term.backend().buffer();
        (0..buf.area.height)
            .map(|y| {
                (0..buf.area.width)
                    .map(|x| buf[(x, y)].symbol().to_string())
                    .collect::<String>()
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    #[test]
    fn the_panels_render_with_their_values() {
        let mut d = Dashboard::new("erl-drive 0.1.0 board=\"virtual\"".into(), 2.0);
        d.feed = Some(Feed::Stream {
            t_s: 2e-4,
            every: 5,
        });
        d.load = "last=2100 max=2600 budget=30600 cycles".into();
        d.push((0..3000).map(|k| {
            let mut s = sample(k as f64 * 1e-3);
            (s.r_r_est, s.r_r_gate) = (1.84, 6.0);
            s
        }));
        assert!(
            (2000..=2001).contains(&d.samples.len()),
            "the window keeps 2 s"
        );
        let s = screen(&d);
        for want in [
            "Speed [rad/s]",
            "Currents [A]",
            "Flux ψ̂_rd [Wb]",
            "mode speed",
            "fault none",
            "stream 1000 records/s, lost 0, bad frames 0",
            "Ω*   100.00 rad/s",
            "u_dc   300.00 V",
            "R̂_r     1.84 Ω (low-current)",
            "load last=2100 max=2600",
            "q quit",
            "3.0 s",
        ] {
            assert!(s.contains(want), "missing {want:?} in\n{s}");
        }
        // The speed trace is drawn: braille cells inside the speed panel.
        let speed_rows: String = s.lines().skip(5).take(8).collect();
        assert!(
            speed_rows
                .chars()
                .any(|c| ('\u{2801}'..='\u{28ff}').contains(&c))
        );
        d.fault = Some("HardwareOvercurrent t=0.1000 value=1e0 limit=0e0 active=0".into());
        assert!(screen(&d).contains("fault HardwareOvercurrent"));
    }

    #[test]
    fn keys_map_to_requests() {
        let mut d = Dashboard::new(String::new(), 1.0);
        d.push([sample(0.5)]);
        assert_eq!(key_request('+', &d).as_deref(), Some("r s 110"));
        assert_eq!(key_request('x', &d).as_deref(), Some("x"));
        assert_eq!(key_request('z', &d), None);
    }
}
