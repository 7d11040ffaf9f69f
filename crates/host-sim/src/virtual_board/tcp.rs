//! The virtual board behind a TCP listener: one client at a time; a second
//! one is told so and closed.

use std::io::{self, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Sender, sync_channel};
use std::thread::JoinHandle;
use std::time::Duration;

use super::{Core, Event, Stats, serve};

/// The line a second client gets before it is closed.
pub const BUSY: &str = "err busy: another client is connected\r\n";

/// Output chunks queued for a client (one chunk per board tick, about
/// 0.5 ms); beyond this a slow client loses output, as a UART drops lines
/// it cannot send.
const QUEUE: usize = 4096;

/// A board running on its threads.
pub struct Running {
    /// The listener's address (a port 0 request gets its real port here).
    pub addr: SocketAddr,
    /// Counters.
    pub stats: Arc<Stats>,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
}

impl Running {
    /// Stops the board and its listener and waits for them.
    pub fn stop(mut self) {
        self.halt();
    }

    fn halt(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }

    /// Waits until the board stops (never, unless stopped from elsewhere).
    pub fn wait(mut self) {
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        self.halt();
    }
}

/// Starts `core` at `speed_up` × real time behind a listener on `addr`.
pub fn start(core: Core, addr: &str, speed_up: f64) -> io::Result<Running> {
    let listener = TcpListener::bind(addr)?;
    let addr = listener.local_addr()?;
    listener.set_nonblocking(true)?;
    let stop = Arc::new(AtomicBool::new(false));
    let stats = Arc::new(Stats::default());
    let (tx, rx) = std::sync::mpsc::channel();
    let board = {
        let (stop, stats) = (stop.clone(), stats.clone());
        std::thread::Builder::new()
            .name("virtual-board".into())
            .spawn(move || serve(core, speed_up, rx, stop, stats))?
    };
    let accept = {
        let stop = stop.clone();
        std::thread::Builder::new()
            .name("virtual-board-accept".into())
            .spawn(move || accept_loop(listener, tx, stop))?
    };
    Ok(Running {
        addr,
        stats,
        stop,
        threads: vec![board, accept],
    })
}

fn accept_loop(listener: TcpListener, events: Sender<Event>, stop: Arc<AtomicBool>) {
    let busy = Arc::new(AtomicBool::new(false));
    while !stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, _)) => {
                if busy.swap(true, Ordering::SeqCst) && !freed_soon(&busy) {
                    refuse(stream);
                } else if let Err(e) = connect(stream, &events, &busy, &stop) {
                    eprintln!("virtual board: client setup failed: {e}");
                    busy.store(false, Ordering::SeqCst);
                }
            }
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(5));
            }
            Err(e) => {
                eprintln!("virtual board: accept failed: {e}");
                std::thread::sleep(Duration::from_millis(50));
            }
        }
    }
}

/// A client that has just closed its end is seen going within
/// milliseconds; a reconnecting client (the tool runs once per command)
/// waits that long rather than being refused. Takes the slot if it frees.
fn freed_soon(busy: &AtomicBool) -> bool {
    for _ in 0..60 {
        std::thread::sleep(Duration::from_millis(5));
        if !busy.swap(true, Ordering::SeqCst) {
            return true;
        }
    }
    false
}

fn refuse(mut stream: TcpStream) {
    let _ = stream.set_nonblocking(false);
    let _ = stream.set_write_timeout(Some(Duration::from_secs(1)));
    let _ = stream.write_all(BUSY.as_bytes());
    let _ = stream.shutdown(std::net::Shutdown::Both);
}

fn connect(
    stream: TcpStream,
    events: &Sender<Event>,
    busy: &Arc<AtomicBool>,
    stop: &Arc<AtomicBool>,
) -> io::Result<()> {
    stream.set_nonblocking(false)?;
    stream.set_nodelay(true)?;
    stream.set_read_timeout(Some(Duration::from_millis(50)))?;
    let mut writer = stream.try_clone()?;
    let (out_tx, out_rx) = sync_channel::<Vec<u8>>(QUEUE);
    std::thread::Builder::new()
        .name("virtual-board-writer".into())
        .spawn(move || {
            for chunk in out_rx {
                if writer.write_all(&chunk).is_err() {
                    break;
                }
            }
        })?;
    let _ = events.send(Event::Connected(out_tx));
    let (events, busy, stop) = (events.clone(), busy.clone(), stop.clone());
    let mut reader = stream;
    std::thread::Builder::new()
        .name("virtual-board-reader".into())
        .spawn(move || {
            let mut buf = [0u8; 1024];
            while !stop.load(Ordering::Relaxed) {
                match reader.read(&mut buf) {
                    Ok(0) => break,
                    Ok(n) => {
                        if events.send(Event::Bytes(buf[..n].to_vec())).is_err() {
                            break;
                        }
                    }
                    Err(e)
                        if matches!(
                            e.kind(),
                            io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                        ) => {}
                    Err(_) => break,
                }
            }
            let _ = events.send(Event::Disconnected);
            let _ = reader.shutdown(std::net::Shutdown::Both);
            busy.store(false, Ordering::SeqCst);
        })?;
    Ok(())
}
