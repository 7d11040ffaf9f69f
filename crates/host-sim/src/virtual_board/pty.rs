//! The virtual board behind a pseudo-terminal: picocom, screen or the host
//! tool open its path as they would open `/dev/ttyACM0`.

use std::fs::File;
use std::io::{self, Read, Write};
use std::os::fd::AsFd;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::sync::mpsc::sync_channel;
use std::time::Duration;

use nix::pty::openpty;
use nix::sys::termios::{SetArg, cfmakeraw, tcgetattr, tcsetattr};

use super::{Core, Event, Stats, serve};

/// Runs `core` at `speed_up` × real time on a new pseudo-terminal; calls
/// `ready` with the terminal's path once it is open, then never returns
/// (unless the terminal fails).
pub fn run(core: Core, speed_up: f64, ready: impl FnOnce(&PathBuf)) -> io::Result<()> {
    let pty = openpty(None, None).map_err(io::Error::from)?;
    // Raw: no echo, no line editing, no CR/LF translation — a UART.
    let mut t = tcgetattr(pty.slave.as_fd()).map_err(io::Error::from)?;
    cfmakeraw(&mut t);
    tcsetattr(pty.slave.as_fd(), SetArg::TCSANOW, &t).map_err(io::Error::from)?;
    let path = nix::unistd::ttyname(pty.slave.as_fd()).map_err(io::Error::from)?;
    // The board keeps the slave side open, so the master never reads EIO
    // between two clients.
    let _slave = pty.slave;
    let master = File::from(pty.master);
    let mut writer = master.try_clone()?;
    let mut reader = master;
    let (tx, rx) = std::sync::mpsc::channel();
    let (out_tx, out_rx) = sync_channel::<Vec<u8>>(4096);
    let _ = tx.send(Event::Connected(out_tx));
    std::thread::Builder::new()
        .name("virtual-board-pty-writer".into())
        .spawn(move || {
            for chunk in out_rx {
                if writer.write_all(&chunk).is_err() {
                    break;
                }
            }
        })?;
    let stop = Arc::new(AtomicBool::new(false));
    let stats = Arc::new(Stats::default());
    std::thread::Builder::new()
        .name("virtual-board".into())
        .spawn(move || serve(core, speed_up, rx, stop, stats))?;
    ready(&path);
    let mut buf = [0u8; 1024];
    loop {
        match reader.read(&mut buf) {
            Ok(0) => std::thread::sleep(Duration::from_millis(10)),
            Ok(n) => {
                if tx.send(Event::Bytes(buf[..n].to_vec())).is_err() {
                    return Ok(());
                }
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
}
